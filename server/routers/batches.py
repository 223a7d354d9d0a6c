"""/api/batches: the batch runs and tuning studies in the batches folder (server/batch_view.py; `[batches]
dir` in configs/server/dashboard.toml): the list with progress, one batch's tasks and summary, one study's
trials and report, and a batch's game task opened in the dashboard's game (its seed and parameters)."""
from __future__ import annotations

import asyncio
import time
from typing import Any, Literal

from fastapi import APIRouter, Depends, HTTPException
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field

from runtime.config import ConfigError
from server.batch_view import (BatchError, batch_detail, batches_dir, find_task, game_options, list_entries,
                               load_batch, load_study, report_file, resolve_entry, study_detail, task_detail)
from server.limits import PROJECT_ROOT
from server.routers.deps import session
from server.session import Session

router = APIRouter(prefix="/api/batches", tags=["batches"])
# the report is Optuna's HTML with its scripts: shown as a page of no origin, so its scripts cannot use the API
REPORT_CSP = "sandbox allow-scripts allow-popups allow-downloads"


class Progress(BaseModel):
    total: int = Field(description="tasks (trials: the study's n_trials, or more if it ran more)")
    done: int = Field(description="finished ok (trials: complete or pruned)")
    failed: int = Field(description="failed or timed out, after their retry (trials: fail)")
    running: int
    pending: int


class Figure(BaseModel):
    name: str
    value: float
    unit: str | None = None
    ci95_low: float | None = None
    ci95_high: float | None = None
    n: int | None = None
    trial: int | None = None


class Entry(BaseModel):
    id: str = Field(description="the file name without .json / .study.json: what the other endpoints take")
    type: Literal["batch", "study"]
    kind: str | None = Field(description="batch: games, scenarios or bench; study: its target (walk, behaviour)")
    file: str
    state: str = Field(description="running, done, interrupted, failed, or unreadable (see `unreadable`)")
    stale: bool = Field(description="says running, but its file has not changed for longer than a task takes: "
                                    "its runner may be gone")
    progress: Progress | None
    created: str | None
    updated: str | None
    modified_s: float
    headline: list[Figure] = Field(description="batch: win rate and the first metrics' means; study: the best value")
    unreadable: str | None = Field(description="why the file cannot be read (file, and where in it), else null")

    model_config = {"extra": "allow"}


class Listing(BaseModel):
    folder: str = Field(description="the batches folder ([batches] dir in configs/server/dashboard.toml)")
    exists: bool
    running: bool = Field(description="some batch or study is running (the panel polls while so)")
    entries: list[Entry] = Field(description="newest first")


class OpenResult(BaseModel):
    batch: str
    task: str
    scene: str
    seed: int | None
    options: dict[str, Any] = Field(description="the Game keywords the task's params gave")
    ignored: list[str] = Field(description="params of the task the dashboard's game does not take")
    status: dict[str, Any] = Field(description="the simulation's status (GET /api/sim) after loading")


def folder(s: Session):
    return batches_dir(s.settings.batches.dir, PROJECT_ROOT)


def _answer(fn):
    try:
        return fn()
    except BatchError as err:
        raise HTTPException(err.status, str(err)) from None


@router.get("", response_model=Listing, summary="The batches and tuning studies in the batches folder, newest first")
def listing(s: Session = Depends(session)):
    return list_entries(folder(s))


@router.get("/studies/{study_id}", summary="One tuning study: trials, best parameters, the saved preset, the report")
def study(study_id: str, s: Session = Depends(session)):
    f = folder(s)
    return _answer(lambda: study_detail(f, resolve_entry(f, study_id, study=True), time.time()))


@router.get("/studies/{study_id}/report", summary="The study's HTML report (objective over trials, importances)",
            response_class=FileResponse)
def report(study_id: str, s: Session = Depends(session)):
    f = folder(s)

    def go():
        path = resolve_entry(f, study_id, study=True)
        try:
            st = load_study(path)
        except ValueError as err:
            raise BatchError(f"study file {path.name} is unreadable: {err}", 422) from None
        rep = report_file(f, st)
        if rep is None:
            raise BatchError(f"study {study_id!r} has no report in {f}" + (f" ({st.report!r} is missing)"
                                                                          if st.report else ""))
        media = "image/png" if rep.suffix == ".png" else "text/html"
        return FileResponse(rep, media_type=media, headers={"Content-Security-Policy": REPORT_CSP,
                                                            "X-Content-Type-Options": "nosniff"})
    return _answer(go)


@router.get("/{batch_id}", summary="One batch: every task with its result, the summary (mean ± CI, win rate, failures)")
def batch(batch_id: str, s: Session = Depends(session)):
    f = folder(s)
    return _answer(lambda: batch_detail(resolve_entry(f, batch_id, study=False), time.time()))


@router.get("/{batch_id}/tasks/{task_id}", summary="One task and its full result")
def task(batch_id: str, task_id: str, s: Session = Depends(session)):
    f = folder(s)
    return _answer(lambda: task_detail(resolve_entry(f, batch_id, study=False), task_id))


@router.post("/{batch_id}/tasks/{task_id}/open", response_model=OpenResult,
             summary="Open a game task in the dashboard: its scene as a game with the task's seed and parameters")
async def open_task(batch_id: str, task_id: str, s: Session = Depends(session)):
    f = folder(s)

    def prepare():
        path = resolve_entry(f, batch_id, study=False)
        try:
            b = load_batch(path)
        except ValueError as err:
            raise BatchError(f"batch file {path.name} is unreadable: {err}", 422) from None
        t = find_task(b, task_id)
        return t, game_options(t, PROJECT_ROOT)

    t, (scene, options, ignored) = _answer(prepare)
    origin = {"batch": batch_id, "task": t.id, "kind": t.kind, "name": t.name or None}
    try:
        await asyncio.get_running_loop().run_in_executor(None, s.load_game, scene, options, origin)
    except (ConfigError, ValueError) as err:
        raise HTTPException(422, f"task {t.id} of batch {batch_id}: the game cannot be made: "
                                 f"{str(err).splitlines()[0][:400]}") from None
    s.emit("info", f"batch {batch_id}: task {t.id} opened (scene {scene!r}, seed {t.seed}, opponent "
                   f"{options.get('opponent', 'ours')}); play to watch it")
    return {"batch": batch_id, "task": t.id, "scene": scene, "seed": t.seed, "options": options, "ignored": ignored,
            "status": s.status()}
