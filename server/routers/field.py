"""/api/field: the loaded scene's field geometry, for the 2D field view (its live data: the `field` stream)."""
from __future__ import annotations

from fastapi import APIRouter, Depends

from server.field_view import field_geometry
from server.models import FieldGeometry
from server.routers.deps import session
from server.session import Session

router = APIRouter(prefix="/api/field", tags=["field"])


@router.get("", response_model=FieldGeometry,
            summary="Field lines, centre circle, penalty marks, goal posts and landmarks of the loaded scene")
def field(s: Session = Depends(session)):
    return field_geometry(s.world.field)
