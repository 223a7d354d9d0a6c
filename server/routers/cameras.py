"""/api/robots/{id}/cameras/{camera}.jpg: one camera image now, through the robot's camera model
(what its vision gets; live images go over the websocket)."""
from __future__ import annotations

from fastapi import APIRouter, Depends, Response

from server.routers.deps import not_found, robot_or_404, session
from server.session import Session
from server.streams import encode_jpeg
from sim.camera import yuyv_to_rgb

router = APIRouter(prefix="/api/robots", tags=["cameras"])


@router.get("/{robot_id}/cameras/{camera}.jpg", summary="JPEG of a robot's top or bottom camera",
            response_class=Response, responses={200: {"content": {"image/jpeg": {}}}})
def camera(robot_id: str, camera: str, s: Session = Depends(session)):
    robot_or_404(s, robot_id)
    if camera not in ("top", "bottom"):
        raise not_found(f"unknown camera {camera!r}; cameras: top, bottom")
    tick, yuyv = s.call(lambda w: (w.tick, w.camera_yuyv(robot_id, camera)), touches=False)
    return Response(encode_jpeg(yuyv_to_rgb(yuyv)), media_type="image/jpeg", headers={"X-Sim-Tick": str(tick)})
