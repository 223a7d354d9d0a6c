"""/api/timeline: the game's snapshots (server/timeline.py): status, seek, step, branch, switch."""
from __future__ import annotations

from fastapi import APIRouter, Depends, HTTPException
from pydantic import BaseModel, ConfigDict, Field, model_validator

from server.models import MAX_STEP_TICKS
from server.routers.deps import session
from server.session import Session

router = APIRouter(prefix="/api/timeline", tags=["timeline"])
NAME = r"^[A-Za-z0-9][A-Za-z0-9 _-]{0,39}$"  # a branch name: plain words, never a path


class BranchInfo(BaseModel):
    name: str
    start_tick: int = Field(description="tick of its oldest snapshot")
    end_tick: int = Field(description="the last tick simulated on it (where a switch goes)")
    snapshots: int
    fork_tick: int | None = Field(description="the last snapshot tick it shares with the current branch")


class TimelineStatus(BaseModel):
    enabled: bool
    error: str | None = Field(description="why the timeline stopped for this scene (the game cannot be snapshotted)")
    interval_s: float = Field(description="simulation time between two snapshots (s)")
    max_snapshots: int
    max_memory_mb: float
    branch: str = Field(description="name of the current branch")
    keep_future: bool = Field(description="a change in the past keeps the old future as a branch (else discarded)")
    start_tick: int = Field(description="the oldest tick held (its snapshot)")
    start_s: float
    end_tick: int = Field(description="the last tick simulated on the current branch")
    end_s: float
    tick: int = Field(description="where the game is now")
    time_s: float
    in_past: bool = Field(description="the game is before the end of its branch (after a seek)")
    running: bool
    snapshots: int = Field(description="snapshots held on the current branch")
    snapshot_ticks: list[int] = Field(description="their ticks")
    memory_bytes: int = Field(description="bytes held by the snapshots of every branch")
    snapshot_ms: float | None = Field(description="mean wall time of the last snapshots (ms)")
    branches: list[BranchInfo] = Field(description="kept branches, not the current one")


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SeekRequest(_Body):
    time_s: float | None = Field(None, ge=0.0, description="simulation time to go to (s), or give tick")
    tick: int | None = Field(None, ge=0, description="tick to go to, or give time_s")
    exact: bool = Field(True, description="replay to the exact tick; false: stop at the snapshot at or before it "
                                          "(fast, for dragging the scrub bar)")

    @model_validator(mode="after")
    def _one(self):
        if (self.time_s is None) == (self.tick is None):
            raise ValueError("give exactly one of time_s and tick")
        return self


class TimelineStepRequest(_Body):
    ticks: int = Field(1, ge=1, le=MAX_STEP_TICKS, description="10 ms ticks to advance (pauses first)")


class BranchRequest(_Body):
    name: str | None = Field(None, pattern=NAME, description="name of the branch that starts here (default "
                                                             "\"branch N\"): letters, digits, space, _ and -, 1-40")
    keep: bool = Field(False, description="keep the old future as a branch under the current branch's name "
                                          "(false: discard it)")


class SettingsRequest(_Body):
    keep_future: bool = Field(..., description="a change in the past (then play or step) keeps the old future as a "
                                               "branch under the current name; false: discards it")


class SwitchRequest(_Body):
    name: str = Field(..., pattern=NAME, description="a kept branch (GET /api/timeline: branches)")


def _run(s: Session, fn) -> dict:
    from server.timeline import TimelineInvalid, TimelineRefused

    try:
        return s.call(lambda w: fn(s.timeline), timeout_s=600, touches=False)
    except TimelineRefused as err:
        raise HTTPException(409, str(err)) from None
    except TimelineInvalid as err:
        raise HTTPException(err.status, str(err)) from None


@router.get("", response_model=TimelineStatus,
            summary="Held range (start/end tick and time), interval, snapshots, current position, branches")
def status(s: Session = Depends(session)):
    return s.timeline.status()


@router.post("/seek", response_model=TimelineStatus,
             summary="Pause and go to a time or tick: the nearest snapshot at or before, replayed to it")
def seek(req: SeekRequest, s: Session = Depends(session)):
    return _run(s, lambda t: t.seek(tick=req.tick, time_s=req.time_s, exact=req.exact))


@router.post("/step", response_model=TimelineStatus, summary="Forward N ticks from wherever the game is (paused)")
def step(req: TimelineStepRequest | None = None, s: Session = Depends(session)):
    ticks = (req or TimelineStepRequest()).ticks
    return _run(s, lambda t: t.step(ticks))


@router.post("/branch", response_model=TimelineStatus,
             summary="Start a new branch here: the old future is discarded or kept as a named branch")
def branch(req: BranchRequest | None = None, s: Session = Depends(session)):
    req = req or BranchRequest()
    return _run(s, lambda t: t.cut(req.name, req.keep))


@router.post("/switch", response_model=TimelineStatus,
             summary="Go to the end of a kept branch (the current one is kept in its place)")
def switch(req: SwitchRequest, s: Session = Depends(session)):
    return _run(s, lambda t: t.switch(req.name))


@router.post("/settings", response_model=TimelineStatus,
             summary="Whether a change in the past keeps the old future as a branch or discards it")
def settings(req: SettingsRequest, s: Session = Depends(session)):
    return _run(s, lambda t: t.set_keep_future(req.keep_future))
