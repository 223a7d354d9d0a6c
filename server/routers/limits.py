"""/api/limits: how hard the dashboard may push (configs/server/dashboard.toml) and the masses that
turn an impulse into a speed, for the 3D view's push readout."""
from __future__ import annotations

import numpy as np
from fastapi import APIRouter, Depends

from server.models import Limits
from server.routers.deps import session
from server.session import Session

router = APIRouter(prefix="/api/limits", tags=["simulation"])


@router.get("", response_model=Limits, summary="Push limits (N·s), what a bigger push does, ball and robot masses")
def limits(s: Session = Depends(session)):
    cfg = s.settings

    def go(w):
        m = w.model
        robot = w.robot_ids[0]
        robot_mass = sum(float(m.body_mass[b]) for b in range(m.nbody) if m.body(b).name.startswith(f"{robot}/"))
        f = w.field.field
        return {"ball_max_n_s": cfg.push.ball_max_n_s, "robot_max_n_s": cfg.push.robot_max_n_s,
                "over_limit": cfg.push.over_limit, "ball_mass_kg": float(m.body_mass[w.ball_body]),
                "robot_mass_kg": float(np.round(robot_mass, 4)), "ball_put_back": cfg.ball_out.put_back,
                "carpet_half_extent_m": (f.length_m / 2 + f.border_m, f.width_m / 2 + f.border_m)}
    return s.call(go)
