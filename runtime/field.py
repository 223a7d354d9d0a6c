"""The soccer field as data: its config schema (configs/field/*.toml) and the geometry derived
from it (post centres, landmarks), shared by the simulator (sim/field.py builds it in MuJoCo) and
the robot software (the world model localises against it; a real robot loads the same file).

Field coordinates: origin at the centre spot, +x towards the opponent goal (`goal_pos_x`), +y to
the left, z up. All dimensions are measured to line centres, as in the SPL rules.

    cfg = load_field("configs/field/spl2013.toml")
    field_landmarks(cfg)["goal_pos_x_post_pos_y"]   # Landmark("post", 4.53, 0.8)
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, NamedTuple

from pydantic import Field, model_validator

from runtime.config import Strict, load_config

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs" / "field"
SIDES = ((1, "pos"), (-1, "neg"))  # sign and name part for the +/- side of an axis


def _f(default: object, unit: str, lo: float, hi: float, description: str) -> object:
    """A float config field with unit, closed range and description."""
    return Field(default, ge=lo, le=hi, description=description, json_schema_extra={"unit": unit})


Rgba = Annotated[
    list[Annotated[float, Field(ge=0.0, le=1.0)]],
    Field(min_length=4, max_length=4),
]


def _rgba(default: list[float], description: str) -> object:
    return Field(default, description=description + " (r, g, b, a, each in [0, 1])",
                 json_schema_extra={"unit": "1"})


# --------------------------------------------------------------------------------------------
# Config schema
# --------------------------------------------------------------------------------------------


class FieldSection(Strict):
    name: str = Field(..., description="human-readable name of the field layout",
                      json_schema_extra={"unit": ""})
    length_m: float = _f(..., "m", 2.0, 30.0, "field length between goal-line centres (x)")
    width_m: float = _f(..., "m", 1.0, 20.0, "field width between sideline centres (y)")
    line_width_m: float = _f(..., "m", 0.01, 0.2, "width of every field line")
    border_m: float = _f(..., "m", 0.0, 3.0, "carpet strip outside the lines on every side")
    centre_circle_diameter_m: float = _f(..., "m", 0.2, 5.0, "centre circle diameter (line centre)")
    centre_circle_segments: int = Field(64, ge=12, le=512, json_schema_extra={"unit": "1"},
                                        description="straight boxes that draw the centre circle")
    centre_mark_size_m: float = _f(0.1, "m", 0.0, 0.5,
                                   "length of the short line across the centre line at the centre spot")
    penalty_area_depth_m: float = _f(..., "m", 0.1, 5.0, "penalty area depth from the goal line (x)")
    penalty_area_width_m: float = _f(..., "m", 0.5, 10.0, "penalty area width (y)")
    goal_area_depth_m: float | None = _f(None, "m", 0.1, 5.0,
                                         "goal area depth from the goal line; omit for no goal area")
    goal_area_width_m: float | None = _f(None, "m", 0.5, 10.0,
                                         "goal area width (y); omit for no goal area")
    penalty_mark_distance_m: float = _f(..., "m", 0.5, 10.0,
                                        "distance of the penalty mark centre from the goal line")
    penalty_mark_size_m: float = _f(..., "m", 0.02, 0.5, "arm length of the penalty-mark cross")
    carpet_rgba: Rgba = _rgba(..., "carpet colour")
    line_rgba: Rgba = _rgba([1.0, 1.0, 1.0, 1.0], "line colour")

    @model_validator(mode="after")
    def _check_areas(self) -> "FieldSection":
        if (self.goal_area_depth_m is None) != (self.goal_area_width_m is None):
            raise ValueError("goal_area_depth_m and goal_area_width_m must be given together")
        if self.penalty_area_depth_m >= self.length_m / 2:
            raise ValueError("penalty_area_depth_m must be less than half the field length")
        if self.penalty_area_width_m >= self.width_m:
            raise ValueError("penalty_area_width_m must be less than the field width")
        if self.centre_circle_diameter_m >= self.width_m:
            raise ValueError("centre_circle_diameter_m must be less than the field width")
        return self


class GoalSection(Strict):
    rgba: Rgba = _rgba(..., "colour of posts, crossbar and frame")
    net_rgba: Rgba = _rgba([1.0, 1.0, 1.0, 0.35], "colour of the nets (use a low alpha)")
    post_diameter_m: float = _f(..., "m", 0.02, 0.3, "goal post diameter")
    inner_width_m: float = _f(..., "m", 0.5, 5.0,
                              "clear width between the posts; post centres at y = ±(inner + post)/2")
    post_setback_m: float = _f(0.0, "m", 0.0, 0.3,
                               "post centres lie this far behind the goal-line centre")
    height_m: float = _f(..., "m", 0.2, 3.0, "height of the crossbar underside above the carpet")
    crossbar_diameter_m: float = _f(..., "m", 0.02, 0.3, "crossbar diameter")
    depth_m: float = _f(..., "m", 0.1, 2.0, "from the post centres back to the back-frame centre")
    frame_diameter_m: float = _f(0.04, "m", 0.01, 0.2, "diameter of the back and side frame bars")
    net_height_m: float = _f(..., "m", 0.1, 3.0, "height of the back and side nets")
    net_thickness_m: float = _f(0.02, "m", 0.005, 0.1, "collision thickness of the net boxes")
    net_friction: float = _f(0.8, "1", 0.0, 2.0, "sliding friction of the net")
    net_solref_timeconst_s: float = _f(0.01, "s", 0.004, 1.0,
                                       "net contact time constant (softness); >= 2 x timestep")
    net_solref_dampratio: float = _f(1.5, "1", 0.0, 10.0,
                                     "net contact damping ratio; >= 1 means (almost) no bounce")

    @model_validator(mode="after")
    def _check_heights(self) -> "GoalSection":
        if self.net_height_m > self.height_m + self.crossbar_diameter_m:
            raise ValueError("net_height_m must not exceed the top of the crossbar")
        return self


class BallSection(Strict):
    radius_m: float = _f(..., "m", 0.01, 0.2, "ball radius")
    mass_kg: float = _f(..., "kg", 0.005, 1.0, "ball mass")
    inertia_factor: float = _f(2.0 / 3.0, "1", 0.3, 0.7,
                               "I = factor · m · r²: 2/3 for a hollow shell, 2/5 for a solid ball")
    rgba: Rgba = _rgba(..., "ball colour")
    friction: float = _f(..., "1", 0.0, 2.0, "sliding friction coefficient")
    torsional_friction_m: float = _f(..., "m", 0.0, 0.1, "torsional (spinning) friction length")
    rolling_friction_m: float = _f(..., "m", 0.0, 0.05,
                                   "rolling friction length: resisting torque = this · normal force")
    solref_timeconst_s: float = _f(..., "s", 0.004, 1.0,
                                   "contact time constant (softness); >= 2 x timestep")
    solref_dampratio: float = _f(..., "1", 0.0, 10.0,
                                 "contact damping ratio: lower bounces more, >= 1 does not bounce")
    solimp_dmin: float = _f(0.5, "1", 0.0001, 0.9999,
                            "contact impedance at zero penetration (lower is softer; < 0.9 avoids "
                            "micro-bouncing at rest with pyramidal friction cones)")
    solimp_dmax: float = _f(0.95, "1", 0.0001, 0.9999, "contact impedance at full width penetration")
    solimp_width_m: float = _f(0.001, "m", 0.0, 0.05, "penetration over which impedance goes dmin -> dmax")


class FieldConfig(Strict):
    field: FieldSection
    goal: GoalSection
    ball: BallSection

    @model_validator(mode="after")
    def _check_goal_fits(self) -> "FieldConfig":
        if self.goal.inner_width_m + 2 * self.goal.post_diameter_m >= self.field.width_m:
            raise ValueError("goal.inner_width_m does not fit the field width")
        return self


def load_field(path: str | os.PathLike[str]) -> FieldConfig:
    """Load and validate a field config (TOML); raises runtime.config.ConfigError."""
    return load_config(path, FieldConfig)


# --------------------------------------------------------------------------------------------
# Derived geometry
# --------------------------------------------------------------------------------------------


def post_centre_y(cfg: FieldConfig) -> float:
    """|y| of the goal-post centres."""
    return (cfg.goal.inner_width_m + cfg.goal.post_diameter_m) / 2


def post_centre_x(cfg: FieldConfig) -> float:
    """|x| of the goal-post centres."""
    return cfg.field.length_m / 2 + cfg.goal.post_setback_m


class Landmark(NamedTuple):
    kind: str  # "post", "L", "T", "X", "penalty_mark" or "centre"
    x: float
    y: float

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)


def field_landmarks(cfg: FieldConfig) -> dict[str, Landmark]:
    """Named 2D points in field coordinates for localisation.

    Names: `goal_pos_x_post_pos_y` (post centres), `centre`, `penalty_mark_pos_x`,
    `x_centre_circle_pos_y`, `t_centre_pos_y`, `t_penalty_area_pos_x_pos_y` (goal line ×
    penalty-area side line), `l_corner_pos_x_pos_y`, `l_penalty_area_pos_x_pos_y` (front corners),
    and the `*_goal_area_*` equivalents when the field has a goal area.
    """
    f = cfg.field
    hl, hw = f.length_m / 2, f.width_m / 2
    out: dict[str, Landmark] = {"centre": Landmark("centre", 0.0, 0.0)}
    boxes = [("penalty_area", f.penalty_area_depth_m, f.penalty_area_width_m)]
    if f.goal_area_depth_m is not None and f.goal_area_width_m is not None:
        boxes.append(("goal_area", f.goal_area_depth_m, f.goal_area_width_m))
    for sy, ny in SIDES:
        out[f"x_centre_circle_{ny}_y"] = Landmark("X", 0.0, sy * f.centre_circle_diameter_m / 2)
        out[f"t_centre_{ny}_y"] = Landmark("T", 0.0, sy * hw)
    for sx, nx in SIDES:
        out[f"penalty_mark_{nx}_x"] = Landmark("penalty_mark", sx * (hl - f.penalty_mark_distance_m), 0.0)
        for sy, ny in SIDES:
            out[f"goal_{nx}_x_post_{ny}_y"] = Landmark("post", sx * post_centre_x(cfg), sy * post_centre_y(cfg))
            out[f"l_corner_{nx}_x_{ny}_y"] = Landmark("L", sx * hl, sy * hw)
            for box, depth, width in boxes:
                out[f"t_{box}_{nx}_x_{ny}_y"] = Landmark("T", sx * hl, sy * width / 2)
                out[f"l_{box}_{nx}_x_{ny}_y"] = Landmark("L", sx * (hl - depth), sy * width / 2)
    return out
