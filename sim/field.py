"""The soccer field, goals and ball of the MuJoCo world, built from a field config.

Field coordinates (also the world frame): origin at the centre spot, +x towards the opponent
goal (`goal_pos_x`), +y to the left, z up; the carpet surface is z = 0. All dimensions are
measured to line centres, as in the SPL rules.

    spec = mujoco.MjSpec()
    cfg = load_field("configs/field/spl2013.toml")
    set_render_quality(spec)
    add_field(spec, cfg)
    add_ball(spec, cfg)
    model = spec.compile()

Contact design: the ball has contact priority 1, so ball-carpet (and ball-robot) contacts use the
ball's friction, rolling friction and bounce (solref). The goal nets have priority 2, so a ball
hitting a net uses the net's soft, non-bouncy parameters instead. Lines are visual only.
"""
from __future__ import annotations

import math

import mujoco

from runtime.field import (  # noqa: F401 - the field's schema and geometry, re-exported for sim users
    CONFIG_DIR, SIDES, FieldConfig, Landmark, field_landmarks, load_field, post_centre_x, post_centre_y,
)

LINE_THICKNESS = 0.001  # m, height of the line boxes; their top face is 1 mm above the carpet
BALL_PRIORITY = 1       # contact priority: ball parameters win over carpet, posts, robots
NET_PRIORITY = 2        # ... but the net's parameters win over the ball's
# Geom group of what a line of sight passes through (the 1 mm line boxes, the translucent nets):
# the oracle's ray casts leave this group out. 2 is still drawn by MuJoCo's default options.
SEE_THROUGH_GROUP = 2


# --------------------------------------------------------------------------------------------
# Building the world
# --------------------------------------------------------------------------------------------


def set_render_quality(spec: mujoco.MjSpec) -> None:
    """Cheap offscreen rendering: no shadow map, no multisampling (see platform notes)."""
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0


def _material(spec: mujoco.MjSpec, name: str, rgba: list[float]) -> str:
    """A matte material (no specular highlight, so colours stay stable for vision)."""
    spec.add_material(name=name, rgba=rgba, specular=0.0, shininess=0.0, reflectance=0.0)
    return name


def _line(spec: mujoco.MjSpec, name: str, x: float, y: float, length: float, width: float,
          angle: float = 0.0) -> None:
    """A visual-only line box centred at (x, y), `length` along the direction `angle` (rad)."""
    half = angle / 2
    spec.worldbody.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[x, y, LINE_THICKNESS / 2], quat=[math.cos(half), 0, 0, math.sin(half)],
        size=[length / 2, width / 2, LINE_THICKNESS / 2],
        contype=0, conaffinity=0, material="field_line", group=SEE_THROUGH_GROUP,
    )


def _bar(spec: mujoco.MjSpec, name: str, a: list[float], b: list[float], diameter: float,
         material: str) -> None:
    """A colliding cylinder from point a to point b."""
    spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, fromto=[*a, *b],
                            size=[diameter / 2, 0, 0], material=material)


def _add_carpet(spec: mujoco.MjSpec, cfg: FieldConfig) -> None:
    f = cfg.field
    spec.worldbody.add_geom(
        name="carpet", type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[f.length_m / 2 + f.border_m, f.width_m / 2 + f.border_m, 0.1],
        material="field_carpet",
    )


def _add_boundary_lines(spec: mujoco.MjSpec, cfg: FieldConfig) -> None:
    f = cfg.field
    w = f.line_width_m
    for s, n in SIDES:
        # sidelines run the full length, overlapping the goal lines at the corners
        _line(spec, f"line_sideline_{n}_y", 0.0, s * f.width_m / 2, f.length_m + w, w)
        _line(spec, f"line_goal_line_{n}_x", s * f.length_m / 2, 0.0, f.width_m + w, w, math.pi / 2)


def _add_centre_line_and_mark(spec: mujoco.MjSpec, cfg: FieldConfig) -> None:
    f = cfg.field
    _line(spec, "line_centre", 0.0, 0.0, f.width_m, f.line_width_m, math.pi / 2)
    if f.centre_mark_size_m > 0:
        _line(spec, "line_centre_mark", 0.0, 0.0, f.centre_mark_size_m, f.line_width_m)


def _add_centre_circle(spec: mujoco.MjSpec, cfg: FieldConfig) -> None:
    f = cfg.field
    n, r, w = f.centre_circle_segments, f.centre_circle_diameter_m / 2, f.line_width_m
    # segment length closes the gaps at the outer edge of the line; inner edges overlap
    length = 2 * (r + w / 2) * math.tan(math.pi / n)
    for i in range(n):
        a = 2 * math.pi * i / n
        _line(spec, f"line_centre_circle_{i:03d}", r * math.cos(a), r * math.sin(a), length, w,
              a + math.pi / 2)


def _add_box_lines(spec: mujoco.MjSpec, cfg: FieldConfig, box: str, depth: float, width: float) -> None:
    """A penalty or goal area: front line parallel to the goal line plus two side lines."""
    f = cfg.field
    w, hl = f.line_width_m, f.length_m / 2
    for sx, nx in SIDES:
        _line(spec, f"line_{box}_{nx}_x_front", sx * (hl - depth), 0.0, width + w, w, math.pi / 2)
        for sy, ny in SIDES:
            _line(spec, f"line_{box}_{nx}_x_side_{ny}_y", sx * (hl - depth / 2), sy * width / 2, depth, w)


def _add_penalty_marks(spec: mujoco.MjSpec, cfg: FieldConfig) -> None:
    f = cfg.field
    for s, n in SIDES:
        x = s * (f.length_m / 2 - f.penalty_mark_distance_m)
        _line(spec, f"line_penalty_mark_{n}_x_along_x", x, 0.0, f.penalty_mark_size_m, f.line_width_m)
        _line(spec, f"line_penalty_mark_{n}_x_along_y", x, 0.0, f.penalty_mark_size_m, f.line_width_m,
              math.pi / 2)


def _add_goal(spec: mujoco.MjSpec, cfg: FieldConfig, sx: int, nx: str) -> None:
    """Posts, crossbar, back/side frame and nets of the goal at x = sx · length/2."""
    g = cfg.goal
    px, py = sx * post_centre_x(cfg), post_centre_y(cfg)
    bx = sx * (post_centre_x(cfg) + g.depth_m)  # back frame centre
    top = g.height_m + g.crossbar_diameter_m  # posts reach the top of the crossbar
    bar_z = g.height_m + g.crossbar_diameter_m / 2
    fr = g.frame_diameter_m / 2
    name = f"goal_{nx}_x"
    mat = "goal_frame"
    for sy, ny in SIDES:
        _bar(spec, f"{name}_post_{ny}_y", [px, sy * py, 0.0], [px, sy * py, top], g.post_diameter_m, mat)
    _bar(spec, f"{name}_crossbar", [px, -py, bar_z], [px, py, bar_z], g.crossbar_diameter_m, mat)

    # frame: ground bars and top bars along the sides, uprights and bars at the back
    for sy, ny in SIDES:
        y = sy * py
        _bar(spec, f"{name}_frame_ground_{ny}_y", [px, y, fr], [bx, y, fr], g.frame_diameter_m, mat)
        _bar(spec, f"{name}_frame_top_{ny}_y", [px, y, g.net_height_m - fr], [bx, y, g.net_height_m - fr],
             g.frame_diameter_m, mat)
        _bar(spec, f"{name}_frame_upright_{ny}_y", [bx, y, 0.0], [bx, y, g.net_height_m], g.frame_diameter_m, mat)
    _bar(spec, f"{name}_frame_ground_back", [bx, -py, fr], [bx, py, fr], g.frame_diameter_m, mat)
    _bar(spec, f"{name}_frame_top_back", [bx, -py, g.net_height_m - fr], [bx, py, g.net_height_m - fr],
         g.frame_diameter_m, mat)

    # nets: thin translucent boxes just inside the frame; they collide but do not bounce
    t = g.net_thickness_m
    inner_x = (abs(px) + abs(bx)) / 2
    nets = {
        "back": ([bx - sx * (fr + t / 2), 0.0, g.net_height_m / 2], [t / 2, py, g.net_height_m / 2]),
        "top": ([sx * inner_x, 0.0, g.net_height_m + t / 2], [g.depth_m / 2, py, t / 2]),
    }
    for sy, ny in SIDES:
        nets[f"side_{ny}_y"] = ([sx * inner_x, sy * (py - fr - t / 2), g.net_height_m / 2],
                                [g.depth_m / 2, t / 2, g.net_height_m / 2])
    for part, (pos, size) in nets.items():
        spec.worldbody.add_geom(
            name=f"{name}_net_{part}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=size,
            material="goal_net", priority=NET_PRIORITY, condim=3, group=SEE_THROUGH_GROUP,
            friction=[g.net_friction, 0.005, 0.0001],
            solref=[g.net_solref_timeconst_s, g.net_solref_dampratio],
        )


def _add_lights(spec: mujoco.MjSpec) -> None:
    """Two shadowless directional lights: one straight down, one slanted for some shading."""
    for name, direction, diffuse in (("light_overhead", [0, 0, -1], 0.4),
                                     ("light_slanted", [0.3, 0.2, -1], 0.2)):
        spec.worldbody.add_light(
            name=name, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, pos=[0, 0, 6], dir=direction,
            diffuse=[diffuse] * 3, ambient=[0.1] * 3, specular=[0.0] * 3, castshadow=False,
        )


def add_field(spec: mujoco.MjSpec, cfg: FieldConfig) -> None:
    """Add carpet, lines, both goals and lights to the spec's worldbody."""
    f = cfg.field
    _material(spec, "field_carpet", f.carpet_rgba)
    _material(spec, "field_line", f.line_rgba)
    _material(spec, "goal_frame", cfg.goal.rgba)
    _material(spec, "goal_net", cfg.goal.net_rgba)
    _add_carpet(spec, cfg)
    _add_boundary_lines(spec, cfg)
    _add_centre_line_and_mark(spec, cfg)
    _add_centre_circle(spec, cfg)
    _add_box_lines(spec, cfg, "penalty_area", f.penalty_area_depth_m, f.penalty_area_width_m)
    if f.goal_area_depth_m is not None and f.goal_area_width_m is not None:
        _add_box_lines(spec, cfg, "goal_area", f.goal_area_depth_m, f.goal_area_width_m)
    _add_penalty_marks(spec, cfg)
    for sx, nx in SIDES:
        _add_goal(spec, cfg, sx, nx)
    _add_lights(spec)


def add_ball(spec: mujoco.MjSpec, cfg: FieldConfig) -> None:
    """Add the ball (body, freejoint and sphere geom all named `ball`), resting on the centre spot."""
    b = cfg.ball
    _material(spec, "ball", b.rgba)
    body = spec.worldbody.add_body(name="ball", pos=[0.0, 0.0, b.radius_m])
    body.add_freejoint(name="ball")
    body.mass = b.mass_kg
    body.ipos = [0.0, 0.0, 0.0]  # centre of mass at the sphere centre (the spec default is "unset")
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.inertia = [b.inertia_factor * b.mass_kg * b.radius_m**2] * 3
    body.explicitinertial = True
    body.add_geom(
        name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[b.radius_m, 0, 0], material="ball",
        condim=6, priority=BALL_PRIORITY,
        friction=[b.friction, b.torsional_friction_m, b.rolling_friction_m],
        solref=[b.solref_timeconst_s, b.solref_dampratio],
        solimp=[b.solimp_dmin, b.solimp_dmax, b.solimp_width_m, 0.5, 2.0],
    )


# --------------------------------------------------------------------------------------------
# Measuring the ball (python -m sim.field [config.toml ...])
# --------------------------------------------------------------------------------------------


def measure_ball(cfg: FieldConfig, cone: mujoco.mjtCone = mujoco.mjtCone.mjCONE_PYRAMIDAL,
                 timestep: float = 0.002) -> dict[str, float]:
    """Bounce apex of a 0.5 m drop, and stop time/distance of a 2 m/s roll on the carpet."""
    spec = mujoco.MjSpec()
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = cone
    add_field(spec, cfg)
    add_ball(spec, cfg)
    model = spec.compile()
    data = mujoco.MjData(model)
    r = cfg.ball.radius_m

    data.qpos[:3] = (1.0, 1.0, r + 0.5)
    touched, apex = False, 0.0
    while data.time < 3.0:
        mujoco.mj_step(model, data)
        h = data.qpos[2] - r
        touched = touched or h < 0.001
        apex = max(apex, h) if touched else apex

    mujoco.mj_resetData(model, data)
    data.qpos[:3] = (1.0, -3.5, r)  # roll along +y beyond the sideline: nothing in the way
    data.qvel[1], data.qvel[3] = 2.0, -2.0 / r
    while data.time < 20.0 and (data.time < 0.1 or math.hypot(*data.qvel[:3]) >= 0.01):
        mujoco.mj_step(model, data)
    return {"bounce_apex_m": apex, "roll_stop_s": data.time, "roll_distance_m": data.qpos[1] + 3.5}


if __name__ == "__main__":
    import sys

    for p in sys.argv[1:] or sorted(CONFIG_DIR.glob("*.toml")):
        c = load_field(p)
        for cone in (mujoco.mjtCone.mjCONE_PYRAMIDAL, mujoco.mjtCone.mjCONE_ELLIPTIC):
            res = measure_ball(c, cone)
            print(f"{c.field.name:10s} {cone.name[7:].lower():9s} drop 0.5 m -> bounce "
                  f"{res['bounce_apex_m']:.3f} m; roll 2 m/s -> stops after "
                  f"{res['roll_distance_m']:.2f} m in {res['roll_stop_s']:.2f} s")
