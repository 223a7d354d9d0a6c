"""/api/robots: the robots of the scene; place and push them."""
from __future__ import annotations

import numpy as np
from fastapi import APIRouter, Depends, HTTPException

from server.limits import OverLimit, limit_push
from server.models import PlaceRobot, Push, RobotInfo, RobotPushed
from server.routers.deps import robot_or_404, session
from server.session import Session

router = APIRouter(prefix="/api/robots", tags=["robots"])


def _info(world, rid: str) -> dict:
    x, y, yaw = world.torso_pose(rid)
    p = next(p for p in world.placements if p.robot_id == rid)
    return {"id": rid, "team": p.team, "number": p.number, "x_m": float(x), "y_m": float(y),
            "yaw_deg": float(np.rad2deg(yaw)), "upright": world.torso_upright(rid),
            "running_software": rid in world.controllers}


@router.get("", response_model=list[RobotInfo], summary="Every robot with its ground-truth pose")
def robots(s: Session = Depends(session)):
    return s.call(lambda w: [_info(w, rid) for rid in w.robot_ids], touches=False)


@router.get("/{robot_id}", response_model=RobotInfo, summary="One robot")
def robot(robot_id: str, s: Session = Depends(session)):
    robot_or_404(s, robot_id)
    return s.call(lambda w: _info(w, robot_id), touches=False)


@router.post("/{robot_id}/place", response_model=RobotInfo, summary="Put a robot somewhere, standing or lying")
def place(robot_id: str, req: PlaceRobot, s: Session = Depends(session)):
    robot_or_404(s, robot_id)

    def go(w):
        w.place_robot(robot_id, req.x_m, req.y_m, req.yaw_deg, posture=req.posture)
        s._publish_frame()
        s.emit("info", f"{robot_id} placed at ({req.x_m:.2f}, {req.y_m:.2f}) m, {req.yaw_deg:.0f}°, {req.posture}",
               robot=robot_id)
        return _info(w, robot_id)
    return s.call(go)


@router.post("/{robot_id}/push", response_model=RobotPushed,
             summary="Apply an impulse to a robot's body (at most push.robot_max_n_s: clamped or refused, see GET /api/limits)")
def push(robot_id: str, req: Push, s: Session = Depends(session)):
    robot_or_404(s, robot_id)
    body = f"{robot_id}/{req.body}" if req.body else robot_id
    limits = s.settings.push
    try:
        out = limit_push(body, req.impulse_n_s, limits.robot_max_n_s, "push.robot_max_n_s",
                         req.over_limit or limits.over_limit)
    except OverLimit as err:
        raise HTTPException(422, str(err)) from None

    def go(w):
        w.push(body, out.applied_n_s)
        s.emit("warning" if out.clamped else "info",
               f"{out.message}: ({', '.join(f'{v:.1f}' for v in out.applied_n_s)}) N·s", robot=robot_id)
        return {**_info(w, robot_id), "push": out.to_dict()}
    try:
        return s.call(go)
    except KeyError:
        raise HTTPException(404, f"robot {robot_id} has no body {req.body!r}") from None
