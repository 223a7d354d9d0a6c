"""/api/ball: where the ball is; place or push it."""
from __future__ import annotations

from fastapi import APIRouter, Depends, HTTPException

from server.limits import OverLimit, limit_push
from server.models import BallInfo, BallPushed, PlaceBall, PushBall
from server.routers.deps import session
from server.session import Session

router = APIRouter(prefix="/api/ball", tags=["ball"])


def _info(w) -> dict:
    (x, y, z), (vx, vy, _) = w.ball_position(), w.ball_velocity()
    return {"x_m": x, "y_m": y, "z_m": z, "vx_m_s": vx, "vy_m_s": vy}


@router.get("", response_model=BallInfo, summary="Ball position and velocity")
def ball(s: Session = Depends(session)):
    return s.call(_info, touches=False)


@router.post("/place", response_model=BallInfo, summary="Put the ball somewhere, optionally rolling")
def place(req: PlaceBall, s: Session = Depends(session)):
    def go(w):
        w.move_ball(req.x_m, req.y_m, req.vx_m_s, req.vy_m_s)
        s._publish_frame()
        s.emit("info", f"ball placed at ({req.x_m:.2f}, {req.y_m:.2f}) m")
        return _info(w)
    return s.call(go)


@router.post("/push", response_model=BallPushed,
             summary="Apply an impulse to the ball (at most push.ball_max_n_s: clamped or refused, see GET /api/limits)")
def push(req: PushBall, s: Session = Depends(session)):
    limits = s.settings.push
    try:
        out = limit_push("ball", req.impulse_n_s, limits.ball_max_n_s, "push.ball_max_n_s",
                         req.over_limit or limits.over_limit)
    except OverLimit as err:
        raise HTTPException(422, str(err)) from None

    def go(w):
        w.push("ball", out.applied_n_s)
        s.emit("warning" if out.clamped else "info",
               f"{out.message}: ({', '.join(f'{v:.2f}' for v in out.applied_n_s)}) N·s")
        return {**_info(w), "push": out.to_dict()}
    return s.call(go)
