"""/api/colortables: the named colortables, the colortable tool's editing session, applying a table to
running robots live, and the quick score. Tables are addressed by name only, never by path
(server/colortable_tool.py: NAME_PATTERN, the table directory).

GET  /api/colortables                          names, which table each robot uses, the editor's state
POST /api/colortables/{name}/apply             use a table on some robots (or all) now
POST /api/colortables/editor/new | load | save  an empty table / a named one / save under a name (.bak kept)
POST /api/colortables/editor/region | rect     mark pixels of a kept frame as a class (server-side training)
POST /api/colortables/editor/undo | redo
GET  /api/colortables/editor/preview/{robot}/{seq}.png   label A of a kept frame through the edited table
POST /api/colortables/score                    ball/post precision and recall of a table on seeded scenes

Refusals say what is wrong and change nothing: an unknown or malformed name 422/404, a pixel outside the
image 422, an empty training set 422, nothing to undo 409, a table file that is not a colortable 422.
"""
from __future__ import annotations

import asyncio
import concurrent.futures
import threading
from pathlib import Path
from typing import Literal

from fastapi import APIRouter, Depends, HTTPException, Request, Response
from pydantic import BaseModel, ConfigDict, Field

from server.colortable_tool import (CLASSES, MAX_THRESHOLD, NAME_PATTERN, ColortableEditor, ColortableStore, ToolError,
                                    check_name, label_a_of, label_png)
from server.routers.deps import session
from server.session import Session
from server.vision_debug import VisionNotFound
from server.vision_score import DEFAULT_SEED, QuickScore

router = APIRouter(prefix="/api/colortables", tags=["colortables"])

SCORE_SCENES = 30


class Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class EditorState(BaseModel):
    version: int = Field(description="increments with every change (previews are cached per version)")
    base: str | None = Field(description="the table the edit started from (null: empty)")
    strokes: int
    undo: int = Field(description="strokes that undo can take back")
    redo: int
    samples: dict[str, int] = Field(description="training pixels per class")
    entries: dict[str, int] = Field(description="table entries per label")
    empty_entries: int = Field(description="entries with no colour")
    classes: list[str]
    last: str | None = Field(description="what the last stroke took")
    saved_as: str | None


class Tables(BaseModel):
    names: list[str] = Field(description="colortables that can be loaded and applied")
    robots: dict[str, str | None] = Field(description="robot -> name of the table its vision uses (null: no vision)")
    editor: EditorState


class NameBody(Body):
    name: str = Field(description=f"a colortable name ({NAME_PATTERN})")


class Region(Body):
    robot: str
    seq: int = Field(description="a kept frame of the robot (GET /api/robots/{id}/vision)")
    x: int = Field(description="image column of the clicked pixel")
    y: int = Field(description="image row")
    threshold: float = Field(12, description=f"Y, U and V may each differ by this much from the clicked pixel (0..{MAX_THRESHOLD})")
    label: str = Field(description=f"class: {', '.join(CLASSES)}")


class Rect(Body):
    robot: str
    seq: int
    box: tuple[int, int, int, int] = Field(description="x0, y0, x1, y1 in image pixels (inclusive)")
    label: str = Field(description=f"class: {', '.join(CLASSES)}")


class Apply(Body):
    robots: list[str] | Literal["all"] = Field("all", description="robots to apply it to, or \"all\" (every robot with vision)")


class Applied(BaseModel):
    name: str
    robots: dict[str, str] = Field(description="robot -> \"ok\" or why it kept its table")


class ScoreRequest(Body):
    table: str = Field("editor", description="\"editor\" (the table being edited) or a colortable name")


class Score(BaseModel):
    table: str
    scenes: int
    frames: int
    seed: int
    ball_recall: float | None
    ball_precision: float | None = Field(description="null: no detections")
    post_recall: float | None
    post_precision: float | None
    counts: dict[str, int]
    score_s: float
    build_s: float = Field(description="time it took to render the scenes (once per server)")


class Tool:
    """The app's colortable tool: store, editor, quick score (on its own thread), one lock."""

    def __init__(self):
        self.store = ColortableStore()
        self.editor = ColortableEditor(self.store)
        self.lock = threading.Lock()
        self.score = QuickScore(SCORE_SCENES, DEFAULT_SEED)
        self.score_pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="touchline-score")


def tool(request: Request) -> Tool:
    t = getattr(request.app.state, "colortable_tool", None)
    if t is None:
        t = request.app.state.colortable_tool = Tool()
    return t


def _refuse(err: ToolError | VisionNotFound) -> HTTPException:
    status = err.status if isinstance(err, ToolError) else 404
    return HTTPException(status_code=status, detail=str(err))


def _frame(s: Session, robot: str, seq: int):
    try:
        return s.vision_debug.get(robot, seq)
    except VisionNotFound as err:
        raise _refuse(err) from None


def _robot_tables(s: Session) -> dict[str, str | None]:
    out = {}
    for rid in (s.world.robot_ids if s.world else []):
        v = s.vision_debug.vision_of(rid)
        out[rid] = Path(v.colortable_name).stem if v is not None else None
    return out


@router.get("", response_model=Tables, summary="Colortables, the robots' tables, the editor")
def tables(s: Session = Depends(session), t: Tool = Depends(tool)):
    with t.lock:
        return {"names": t.store.names(), "robots": _robot_tables(s), "editor": t.editor.state()}


@router.get("/editor", response_model=EditorState, summary="The colortable editor's state")
def editor_state(t: Tool = Depends(tool)):
    with t.lock:
        return t.editor.state()


def _edit(t: Tool, fn) -> dict:
    with t.lock:
        try:
            fn(t.editor)
        except ToolError as err:
            raise _refuse(err) from None
        return t.editor.state()


@router.post("/editor/new", response_model=EditorState, summary="Start from an empty table")
def editor_new(t: Tool = Depends(tool)):
    return _edit(t, lambda e: e.new())


@router.post("/editor/load", response_model=EditorState, summary="Start from a named table")
def editor_load(body: NameBody, t: Tool = Depends(tool)):
    return _edit(t, lambda e: e.load(body.name))


@router.post("/editor/save", response_model=EditorState, summary="Save the edited table under a name (atomic, old one kept as .bak)")
def editor_save(body: NameBody, t: Tool = Depends(tool)):
    def go(e):
        try:
            e.save(body.name)
        except OSError as err:
            raise ToolError(f"cannot write colortable {body.name!r}: {err.strerror}", 500) from None
    return _edit(t, go)


@router.post("/editor/region", response_model=EditorState, summary="Mark the region grown from a pixel as a class")
def editor_region(body: Region, s: Session = Depends(session), t: Tool = Depends(tool)):
    rec = _frame(s, body.robot, body.seq)
    return _edit(t, lambda e: e.add_region(rec, body.x, body.y, body.threshold, body.label))


@router.post("/editor/rect", response_model=EditorState, summary="Mark a rectangle of pixels as a class")
def editor_rect(body: Rect, s: Session = Depends(session), t: Tool = Depends(tool)):
    rec = _frame(s, body.robot, body.seq)
    return _edit(t, lambda e: e.add_rect(rec, tuple(body.box), body.label))


@router.post("/editor/undo", response_model=EditorState, summary="Take back the last stroke")
def editor_undo(t: Tool = Depends(tool)):
    return _edit(t, lambda e: e.undo())


@router.post("/editor/redo", response_model=EditorState, summary="Do the last undone stroke again")
def editor_redo(t: Tool = Depends(tool)):
    return _edit(t, lambda e: e.redo())


@router.get("/editor/preview/{robot_id}/{seq}.png", summary="Label A of a kept frame through the edited table (PNG)",
            response_class=Response, responses={200: {"content": {"image/png": {}}}})
def editor_preview(robot_id: str, seq: int, s: Session = Depends(session), t: Tool = Depends(tool)):
    rec = _frame(s, robot_id, seq)
    with t.lock:
        lut, version = t.editor.lut, t.editor.version
    return Response(label_png(label_a_of(rec.yuyv, lut)), media_type="image/png",
                    headers={"X-Editor-Version": str(version), "Cache-Control": "no-store"})


@router.post("/{name}/apply", response_model=Applied, summary="Use a colortable on running robots now")
def apply(name: str, body: Apply, s: Session = Depends(session), t: Tool = Depends(tool)):
    try:
        check_name(name)
        t.store.read(name)  # refuse a missing or malformed table before any robot sees it
    except ToolError as err:
        raise _refuse(err) from None
    path = t.store.path(name)
    known = s.world.robot_ids if s.world else []
    targets = [r for r in known if s.vision_debug.vision_of(r) is not None] if body.robots == "all" else body.robots
    bad = [r for r in targets if r not in known]
    if bad:
        raise HTTPException(404, f"unknown robot {', '.join(map(repr, bad))}; robots: {', '.join(known)}")
    if not targets:
        raise HTTPException(409, "no robot runs vision in this scene (perception \"vision\"): nothing to apply to")

    def go(world):
        out = {}
        for rid in targets:
            v = s.vision_debug.vision_of(rid)
            if v is None:
                out[rid] = "runs no vision"
                continue
            msg = v.load_colortable(path)
            out[rid] = "ok" if msg is None else msg.replace(str(t.store.dir) + "/", "")
        return out
    result = s.call(go)
    s.emit("info", f"colortable {name!r} applied to {', '.join(r for r, m in result.items() if m == 'ok') or 'no robot'}")
    return {"name": name, "robots": result}


@router.post("/score", response_model=Score, summary="Quick score: the vision bench's ball and post precision/recall")
async def score(body: ScoreRequest, t: Tool = Depends(tool)):
    if body.table == "editor":
        with t.lock:
            lut = t.editor.lut.copy()
    else:
        try:
            lut = t.store.read(body.table).lut
        except ToolError as err:
            raise _refuse(err) from None
    loop = asyncio.get_running_loop()
    result = await loop.run_in_executor(t.score_pool, t.score.score, lut)
    return {"table": body.table, **result}
