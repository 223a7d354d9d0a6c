"""/api/walk: the walk tuner. Parameter schema, a robot's live parameters and where they came from,
changes (validated; applied at the robot's next step), presets in configs/walk/ (by name only),
diff against the file on disk, A/B between two presets, driving, scripted patterns, pushes, reset
to standing, metrics from ground truth and plot samples. State lives in server/walk_tuner/.
"""
from __future__ import annotations

import os
import threading
from typing import Any, Literal

from fastapi import APIRouter, Depends, HTTPException, Request
from pydantic import BaseModel, ConfigDict, Field

from runtime.config import ConfigError
from server.routers.deps import robot_or_404, session
from server.session import Session
from server.walk_tuner import PATTERNS, PRESETS_DIR, PresetError, Tuner, diff, flat, tuner_schema

router = APIRouter(prefix="/api/walk", tags=["walk"])
_lock = threading.Lock()
NAME = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"


def tuner(request: Request) -> Tuner:
    with _lock:
        t = getattr(request.app.state, "walk_tuner", None)
        if t is None:
            folder = (getattr(request.app.state, "walk_presets_dir", None)
                      or os.environ.get("TOUCHLINE_WALK_PRESETS_DIR") or PRESETS_DIR)
            t = request.app.state.walk_tuner = Tuner(request.app.state.session, folder)
        return t


class Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Changes(Body):
    changes: dict[str, float | bool] = Field(..., description='{"timing.tStep": 0.35, "geometry.stepHeight": 0.025}')


class Revert(Body):
    keys: list[str] | None = Field(None, description="parameters to set back to the file's values (null: all)")


class PresetName(Body):
    name: str = Field(..., pattern=NAME, description="a file in configs/walk/ without .toml")


class SavePreset(Body):
    name: str = Field(..., pattern=NAME, description="a file in configs/walk/ without .toml")
    overwrite: bool = Field(False, description="replace an existing file (the previous version is kept as .bak)")
    base_version: str | None = Field(None, max_length=64, description="the file's `version` when this tab loaded it "
                                     "(GET presets): 409 if it changed since, unless `force`")
    force: bool = Field(False, description="save even if the file changed since `base_version`")


class AB(Body):
    a: str = Field(..., pattern=NAME, description="preset A")
    b: str = Field(..., pattern=NAME, description="preset B")


class ABSwitch(Body):
    to: Literal["a", "b"] | None = Field(None, description="slot to apply; null switches to the other one")


class Drive(Body):
    vx_m_s: float = Field(0.0, ge=-2, le=2, description="forward (m/s); clamped to the walk's limits")
    vy_m_s: float = Field(0.0, ge=-2, le=2, description="left (m/s); clamped to the walk's limits")
    va_rad_s: float = Field(0.0, ge=-10, le=10, description="turn, counter-clockwise (rad/s); clamped to the limits")


class PatternRequest(Body):
    name: Literal[PATTERNS] = Field(..., description="forward, backward, sideways, turn, or random (the walk benchmark's run)")
    seconds: float = Field(10.0, ge=1, le=600, description="duration (s); then the command goes to zero")
    scale: float = Field(1.0, gt=0, le=1, description="fraction of the velocity limits")
    seed: int = Field(2013, ge=0, description="random pattern: seed of the commands")
    force: bool = Field(False, description="run even if the path walks into another robot (else 409 with a warning)")
    start_at: list[float] | None = Field(None, min_length=3, max_length=3,
                                         description="first stand the robot up here: x, y (m), yaw (deg), e.g. the "
                                                     "free_pose of a 409")


class PushRequest(Body):
    impulse_n_s: float = Field(..., ge=0, le=20, description="size of the impulse (N·s)")
    direction_deg: float = Field(0.0, ge=-360, le=360, description="relative to the heading: 0 forward, 90 left, 180 back")


class ResetRequest(Body):
    to_start: bool = Field(False, description="at the scene's start pose instead of where it is")


def _robot(s: Session, rid: str) -> None:
    robot_or_404(s, rid)
    if rid not in s.software:
        raise HTTPException(409, f"robot {rid} runs no software (no walk to tune)")


def _params_view(t: Tuner, w, rid: str) -> dict[str, Any]:
    rt = t.robot(w, rid)
    walk = t.software(rid).walk
    values = flat(t.requested(walk))
    return {"robot": rid, "values": values, "active": flat(walk.p), "source": rt.source,
            "file_values": rt.file_values, "changed": [d["key"] for d in diff(values, rt.file_values)],
            "pending": walk._pending is not None, "version": walk.params_version, "message": walk.params_message,
            "ab": rt.ab}


def _call(s: Session, fn):
    """Run on the sim thread; bad presets and refused values become 422/404/409 with the message."""
    try:
        return s.call(fn)
    except PresetError as err:
        raise HTTPException(err.status, str(err)) from None
    except ConfigError as err:
        raise HTTPException(422, str(err)) from None


@router.get("/schema", summary="Every walk parameter: key, group, unit, range, description")
def schema():
    return {"groups": [{"id": g, "title": r} for g, r in
                       dict.fromkeys((row["group"], row["group_title"]) for row in tuner_schema())],
            "params": tuner_schema()}


@router.get("/presets", summary="The walk parameter files in configs/walk/")
def presets(t: Tuner = Depends(tuner)):
    return {"presets": t.presets.names()}


@router.get("/presets/{name}", summary="One preset's values")
def preset(name: str, t: Tuner = Depends(tuner)):
    try:
        return {"name": name, "values": flat(t.presets.load(name)), "version": t.presets.version(name)}
    except PresetError as err:
        raise HTTPException(err.status, str(err)) from None
    except ConfigError as err:
        raise HTTPException(422, str(err)) from None


@router.get("/{robot_id}/params", summary="A robot's walk parameters (those in effect from its next step) and their file")
def params(robot_id: str, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)
    return _call(s, lambda w: _params_view(t, w, robot_id))


@router.post("/{robot_id}/params", summary="Change parameters; they apply at the robot's next step")
def change(robot_id: str, req: Changes, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        label = ", ".join(f"{k.rpartition('.')[2]}={v:g}" if not isinstance(v, bool) else f"{k.rpartition('.')[2]}={v}"
                          for k, v in req.changes.items())
        return _request(t, w, robot_id, req.changes, label)
    return _call(s, go)


def _request(t: Tuner, w, robot_id: str, changes: dict, label: str) -> dict:
    """Ask the robot's walk for a parameter change (applies at its next step); a refusal is a 422."""
    ok, message = t.request(w, robot_id, changes, label)
    if not ok:
        raise ConfigError(message)
    return {**_params_view(t, w, robot_id), "message": message}


@router.post("/{robot_id}/revert", summary="Set parameters back to the values of the file they came from")
def revert(robot_id: str, req: Revert, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        rt = t.robot(w, robot_id)
        keys = req.keys if req.keys is not None else list(rt.file_values)
        unknown = [k for k in keys if k not in rt.file_values]
        if unknown:
            raise ConfigError(f"revert: unknown walk parameter(s) {', '.join(unknown)}")
        current = flat(t.requested(t.software(robot_id).walk))
        changes = {k: rt.file_values[k] for k in keys if k in current}
        label = f"revert {keys[0].rpartition('.')[2]}" if len(keys) == 1 else f"revert to {rt.source}"
        return _request(t, w, robot_id, changes, label)
    return _call(s, go)


@router.post("/{robot_id}/load", summary="Load a preset onto the robot (applies at its next step)")
def load(robot_id: str, req: PresetName, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        message = t.load_preset(w, robot_id, req.name)
        return {**_params_view(t, w, robot_id), "message": message}
    return _call(s, go)


@router.post("/{robot_id}/save", summary="Save the robot's parameters as a preset (atomic; keeps <file>.bak)")
def save(robot_id: str, req: SavePreset, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        rt = t.robot(w, robot_id)
        params = t.requested(t.software(robot_id).walk)
        path = t.presets.save(req.name, params, req.overwrite, note=f"from {robot_id} at t={w.time_s:.1f} s",
                              base_version=req.base_version, force=req.force)
        rt.source, rt.file_values = req.name, flat(params)
        return {**_params_view(t, w, robot_id), "message": f"saved {path.name}", "file_version": t.presets.version(req.name)}
    return _call(s, go)


@router.get("/{robot_id}/diff", summary="The robot's parameters against a preset file on disk (default: its source)")
def file_diff(robot_id: str, name: str | None = None, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        rt = t.robot(w, robot_id)
        against = name or rt.source
        disk = flat(t.presets.load(against))
        current = flat(t.requested(t.software(robot_id).walk))
        return {"robot": robot_id, "file": against, "differences": diff(current, disk)}
    return _call(s, go)


@router.post("/{robot_id}/ab", summary="Choose presets A and B for the A/B switch")
def ab(robot_id: str, req: AB, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        t.presets.load(req.a), t.presets.load(req.b)  # both must exist and validate
        rt = t.robot(w, robot_id)
        rt.ab = {"a": req.a, "b": req.b, "active": rt.ab.get("active")}
        return rt.ab
    return _call(s, go)


@router.post("/{robot_id}/ab/switch", summary="Apply preset A or B (default: the other one) at the next step")
def ab_switch(robot_id: str, req: ABSwitch, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        rt = t.robot(w, robot_id)
        if not rt.ab.get("a") or not rt.ab.get("b"):
            raise ConfigError("A/B: choose presets A and B first (POST /api/walk/{robot}/ab)")
        slot = req.to or ("b" if rt.ab.get("active") == "a" else "a")
        message = t.load_preset(w, robot_id, rt.ab[slot])
        rt.ab["active"] = slot
        return {**_params_view(t, w, robot_id), "message": f"{slot.upper()}: {message}"}
    return _call(s, go)


@router.post("/{robot_id}/drive", summary="Walk with this velocity command (starts the walk if needed)")
def drive(robot_id: str, req: Drive, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)
    cmd = _call(s, lambda w: t.drive(w, robot_id, (req.vx_m_s, req.vy_m_s, req.va_rad_s)))
    return {"command": cmd}


@router.post("/{robot_id}/stop", summary="Stop: zero velocity, end any pattern, stand in the stance")
def stop(robot_id: str, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)
    _call(s, lambda w: t.stop(w, robot_id))
    return {"stopped": True}


@router.post("/{robot_id}/pattern", summary="Run a scripted velocity pattern on the simulation thread")
def pattern(robot_id: str, req: PatternRequest, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        if req.start_at is not None:
            t.reset_standing(w, robot_id, at=tuple(req.start_at))
        if not req.force:
            warning = t.check_pattern(w, robot_id, req.name, req.seconds, req.scale, req.seed)
            if warning:
                return {"collision": warning}
        t.drive(w, robot_id, (0.0, 0.0, 0.0))
        t.start_pattern(w, robot_id, req.name, req.seconds, req.scale, req.seed)
        s.emit("info", f"{robot_id}: pattern {req.name} for {req.seconds:g} s", robot=robot_id)
        return t.pattern_status(t.robot(w, robot_id), w.time_s)
    r = _call(s, go)
    if r and "collision" in r:  # warn first: the client may run anyway (force) or from free_pose (start_at)
        raise HTTPException(409, r["collision"])
    return r


@router.post("/{robot_id}/push", summary="Push the torso with an impulse, direction relative to the heading")
def push(robot_id: str, req: PushRequest, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)

    def go(w):
        vec = t.push(w, robot_id, req.impulse_n_s, req.direction_deg)
        s.emit("info", f"{robot_id} pushed with {req.impulse_n_s:.1f} N·s at {req.direction_deg:.0f}° "
                       f"(walk tuner)", robot=robot_id)
        return {"impulse_n_s": vec}
    return _call(s, go)


@router.post("/{robot_id}/reset", summary="Stand the robot up again (fresh motion and walk, tuned parameters kept)")
def reset(robot_id: str, req: ResetRequest | None = None, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)
    to_start = req.to_start if req else False
    _call(s, lambda w: (t.reset_standing(w, robot_id, to_start), s._publish_frame()))
    return {"reset": True}


@router.get("/{robot_id}/metrics", summary="Speed from ground truth vs command, falls, step period, odometry drift")
def metrics(robot_id: str, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)
    return _call(s, lambda w: t.metrics(w, robot_id))


@router.post("/{robot_id}/metrics/reset", summary="Start the metrics (falls, odometry drift) afresh from now")
def metrics_reset(robot_id: str, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)
    return _call(s, lambda w: (t.reset_metrics(w, robot_id), t.metrics(w, robot_id))[1])


@router.get("/{robot_id}/samples", summary="Plot samples (one per tick) after since_tick; recorded while fetched")
def samples(robot_id: str, since_tick: int = -1, s: Session = Depends(session), t: Tuner = Depends(tuner)):
    _robot(s, robot_id)
    return _call(s, lambda w: t.samples(w, robot_id, since_tick))


