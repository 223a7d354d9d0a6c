"""Walk parameters as the tuner shows them: flat {"group.name": value} dicts and slider rows.

Reads:  the WalkParams schema (runtime/motion/walk_params.py); a Walk's active and pending parameters.
Writes: nothing.
"""
from __future__ import annotations

from typing import Any

from runtime.config import unit_of
from runtime.motion.walk import Walk
from runtime.motion.walk_params import GROUPS, GROUP_TITLES, WalkParams


def flat(params: WalkParams) -> dict[str, Any]:
    """{"timing.tStep": 0.404, ...} in schema order."""
    data = params.model_dump()
    return {f"{g}.{k}": v for g in GROUPS for k, v in data[g].items()}


def requested(walk: Walk) -> WalkParams:
    """The parameters in effect at the next step (a pending change, else the active set)."""
    return walk._pending if walk._pending is not None else walk.p


def tuner_schema() -> list[dict[str, Any]]:
    """One row per parameter with numeric bounds for sliders (walk_params.schema_for_tuner gives them as text)."""
    rows = []
    for group in GROUPS:
        model = WalkParams.model_fields[group].annotation
        for name, f in model.model_fields.items():
            lo = next((m.ge for m in f.metadata if getattr(m, "ge", None) is not None), None)
            hi = next((m.le for m in f.metadata if getattr(m, "le", None) is not None), None)
            rows.append({"key": f"{group}.{name}", "name": name, "group": group, "group_title": GROUP_TITLES[group],
                         "type": "bool" if f.annotation is bool else "float", "unit": unit_of(f),
                         "min": lo, "max": hi, "description": f.description or ""})
    return rows
