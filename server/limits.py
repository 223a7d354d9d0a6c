"""The dashboard's hand of god, bounded: push limits and the ball put back on the field.

`configs/server/dashboard.toml` (schema `DashboardConfig`; also the timeline's [timeline]) sets the largest impulse a push may
give the ball and a robot (POST /api/ball/push, /api/robots/{id}/push, Shift+drag in the 3D view)
and what happens to a bigger one (scaled down to the limit, or refused), and whether a ball that
leaves the carpet is put back on the field. `TOUCHLINE_DASHBOARD_CONFIG` points at another file.
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Literal

from pydantic import Field

from runtime.config import Strict, load_config

PROJECT_ROOT = Path(__file__).resolve().parent.parent
DASHBOARD_CONFIG = PROJECT_ROOT / "configs" / "server" / "dashboard.toml"
CONFIG_ENV = "TOUCHLINE_DASHBOARD_CONFIG"


class PushLimits(Strict):
    ball_max_n_s: float = Field(..., gt=0.0, le=5.0, json_schema_extra={"unit": "N·s"},
                                description="largest impulse on the ball (0.45 N·s: the 0.055 kg ball leaves at ~8 m/s)")
    robot_max_n_s: float = Field(..., gt=0.0, le=50.0, json_schema_extra={"unit": "N·s"},
                                 description="largest impulse on a robot's body (6 N·s knocks a standing NAO over)")
    over_limit: Literal["clamp", "refuse"] = Field(..., description=(
        "what a push over the limit does: clamp = scaled down to the limit (same direction), "
        "refuse = rejected with HTTP 422; a request can choose with its own over_limit"))


class BallOut(Strict):
    put_back: bool = Field(..., description="put a ball that leaves the carpet back on the field, at rest")
    inset_m: float = Field(..., ge=0.0, le=1.0, json_schema_extra={"unit": "m"},
                           description="how far inside the field lines the ball is put back (clear of the goal posts)")


class TimelineConfig(Strict):
    enabled: bool = Field(True, description="keep snapshots of the game to jump back to (server/timeline.py)")
    interval_s: float = Field(1.0, ge=0.01, le=60.0, json_schema_extra={"unit": "s"},
                              description="simulation time between two snapshots (a seek replays at most this much)")
    max_snapshots: int = Field(600, ge=1, le=100000, description="most snapshots held (600 at 1 s: 10 minutes of game)")
    max_memory_mb: float = Field(512.0, ge=1.0, le=65536.0, json_schema_extra={"unit": "MiB"},
                                 description="most memory the snapshots may hold (a 10-robot game: ~0.4 MiB each)")
    keep_future: bool = Field(False, description="a change in the past (then play) keeps the old future as a "
                                                 "branch to switch back to; false: it is discarded")


class RecordingsConfig(Strict):
    dir: str = Field("recordings", min_length=1, description="folder of the dashboard's MCAP recordings (the "
                     "record button writes there, replay opens from there); relative to the repository")


class BatchesConfig(Strict):
    dir: str = Field("batches", min_length=1, description="folder of the batch runs and tuning studies (`touchline "
                     "batch` / `touchline tune` write there, the Batches panel lists it); relative to the repository")


class DashboardConfig(Strict):
    push: PushLimits
    ball_out: BallOut
    timeline: TimelineConfig = Field(default_factory=TimelineConfig, description="the timeline's snapshots")
    recordings: RecordingsConfig = Field(default_factory=RecordingsConfig, description="MCAP recordings")
    batches: BatchesConfig = Field(default_factory=BatchesConfig, description="batch runs and tuning studies")


def load_dashboard_config(path: str | os.PathLike[str] | None = None) -> DashboardConfig:
    """The file given, else $TOUCHLINE_DASHBOARD_CONFIG, else configs/server/dashboard.toml."""
    return load_config(path or os.environ.get(CONFIG_ENV) or DASHBOARD_CONFIG, DashboardConfig)


class OverLimit(ValueError):
    """A push over its limit with over_limit = refuse; `str()` says what and where the limit is set."""


@dataclasses.dataclass(frozen=True)
class PushOutcome:
    requested_n_s: tuple[float, float, float]
    applied_n_s: tuple[float, float, float]
    limit_n_s: float
    clamped: bool
    message: str

    @property
    def magnitude_n_s(self) -> float:
        return math.hypot(*self.applied_n_s)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["magnitude_n_s"] = self.magnitude_n_s
        return d


def limit_push(what: str, impulse_n_s: tuple[float, float, float], limit_n_s: float, key: str,
               mode: Literal["clamp", "refuse"]) -> PushOutcome:
    """Check one push against its limit: the impulse to apply (scaled down to the limit in clamp
    mode) and a message; raises OverLimit in refuse mode. `key` names the setting (push.ball_max_n_s)."""
    req = tuple(float(v) for v in impulse_n_s)
    size = math.hypot(*req)
    if not all(math.isfinite(v) for v in req):
        raise OverLimit(f"{what} push: the impulse must be finite numbers, got {list(req)}")
    if size <= limit_n_s * (1 + 1e-9):
        return PushOutcome(req, req, limit_n_s, False, f"{what} pushed with {size:.2f} N·s")
    where = f"{key} in configs/server/dashboard.toml"
    if mode == "refuse":
        raise OverLimit(f"{what} push of {size:.2f} N·s is over the limit of {limit_n_s:g} N·s ({where}); "
                        f"send at most {limit_n_s:g} N·s, or over_limit=\"clamp\" to scale it down")
    k = limit_n_s / size
    applied = tuple(v * k for v in req)
    return PushOutcome(req, applied, limit_n_s, True,
                       f"{what} push of {size:.2f} N·s clamped to the limit of {limit_n_s:g} N·s ({where})")


def put_back_point(x: float, y: float, half_length_m: float, half_width_m: float, border_m: float,
                   inset_m: float) -> tuple[float, float] | None:
    """Where a ball at (x, y) goes back to: None while its centre is on the carpet (field and
    border strip); else the nearest point `inset_m` inside the field lines."""
    if abs(x) <= half_length_m + border_m and abs(y) <= half_width_m + border_m:
        return None
    hx, hy = max(half_length_m - inset_m, 0.0), max(half_width_m - inset_m, 0.0)
    return min(max(x, -hx), hx), min(max(y, -hy), hy)
