"""Oracle percepts: the vision tables (vcm) filled from the simulator's ground truth.

    source = OracleSource(world, "blue2", load_oracle_params(), oracle_rng(seed, 1))
    vcm = source.percepts("top")      # {"vcm.ball": {"detect": 1, "v": [...], ...}, "vcm.goal": ..., ...}

For `perception = "oracle"`: games and behaviour tests run without rendering or detectors, and
what reaches the world model has the detectors' form (UPenn's vcm field names, reference
upenn-runtime.md §2.2 and §9), their limits (what one camera sees now) and their kind of errors.
Only `vcm.status.oracle` (1 here, 0 from vision; written by the cognition loop) tells the two modes apart.

What is seen. An object is seen by a camera when at least `min_visible_fraction` of its sample
points (ball: its centre and 4 points at 0.7 radius around it across the line of sight; a post:
`post_samples` points along its axis; a corner: its vertex) are inside that camera's image and
not occluded, and it is large enough in label A (`min_diameter_px`, `min_width_px`). Occlusion is
a MuJoCo ray cast (`mj_multiRay`, all of a percept's points at once) from the camera to each point: a point is occluded when the first
opaque geom on the ray is neither the object itself nor beyond the point. Opaque: robots (other
robots and the observer's own arms, legs and body: the bottom camera can see its own feet; only
the observer's head, which holds the cameras, is excluded through mj_ray's `bodyexclude`), goal
frames, the ball and the carpet; not opaque: the translucent nets and the 1 mm line boxes, which
the field puts in their own geom group (sim/field.py SEE_THROUGH_GROUP) that the rays leave out.

Camera pose: MuJoCo's own camera pose (`data.cam_xpos/cam_xmat`), i.e. ground truth, not the
HeadTransform from the measured joints and IMU. The oracle decides what is really in the image,
so it must use the real camera; HeadTransform agrees with it within 1 mm / 0.1° (tests/sim/
test_head_transform.py), and the detectors' errors from it are part of the measured noise model.
The pose and the object positions are read from the same kinematics MuJoCo's renderer draws
(`data.xpos`, `geom_xpos`, `cam_xpos`), so a rendered frame of the same tick shows what the oracle
reports. Positions are in the robot's ground frame (origin on the ground below the torso, x along
the torso's heading, y left, z up), as the detectors' `v` vectors (runtime/vision/frame.py).

Lines and the penalty spot (vcm.line, vcm.spot). The straight field lines (`field_lines`:
sidelines, goal lines, centre line, penalty/goal-area lines; not the centre circle, which
detect_lines drops) are sampled every `line.sample_step_m`; a sample is seen when it is in the image,
within `line.max_range_m` and unblocked (ray cast as above). Each visible run of samples (runs of
one field line with a hidden gap up to `merge_gap_m` joined) is a line, its ends refined by
bisection to where it leaves the image, the range or the view; lines shorter than `min_length_px`
in label A are dropped. They are ordered longest first, at most MAX_LINES, each missed with the
probability at its nearer end's distance, each end noisy on its own; `v` and `angle` are the
longest line's, as detect_lines gives them. The penalty mark nearest the robot is the spot when
`min_visible_fraction` of its centre and four arm ends are seen and it is `min_size_px` wide.
Their errors are modest defaults, not fitted by the vision benchmark yet.

Errors (configs/vision/oracle.toml, `OracleParams`): per object kind, Gaussian noise on the
horizontal range r and the bearing with standard deviations growing linearly with r, a miss
probability growing linearly with r, and false positives (a ball, a single unknown post, an L
corner at a random spot of the image on the ground) at a rate per processed frame when the real
object is not seen. The defaults are UPenn's stated errors taken as upper bounds; the vision
benchmark fits them from the real detectors. Pixel fields (centroids, axes, boxes, in label A
pixels) are the true projections (a detector measures pixels well; its errors arise in
pixel -> ground), `v`, `r` and post/corner positions are the noisy ones.

Randomness: only the generator given to the source (`oracle_rng(scene seed, robot index)`, a
stream of its own: never `world.rngs`, which drive the IMU noise). Every call draws the same
number of values whatever is visible, so a robot's noise sequence depends only on its seed and
on how many frames it processed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from pydantic import Field

from runtime.config import Strict, load_config
from runtime.motion import kinematics as K
from runtime.shm.tables import MAX_LINES
from sim.field import SEE_THROUGH_GROUP
from runtime.vision.frame import SCALE_A, SCALE_B
from runtime.vision.head_transform import HeadTransform
from runtime.vision.labels import Label
from sim.field import LINE_THICKNESS, field_landmarks, post_centre_x, post_centre_y

# the tables whose fields `percepts` fills (the cognition loop writes them; vcm.goal and vcm.corner
# come with the vision tables of runtime/shm/tables.py)
WRITES = ("vcm.ball", "vcm.goal", "vcm.corner", "vcm.line", "vcm.spot")
DEFAULT_PATH = Path(__file__).resolve().parent.parent / "configs" / "vision" / "oracle.toml"
ORACLE_STREAM = 0x6F7263  # third seed word of the oracle's generators ("orc"): distinct from other streams
GOAL_UNKNOWN, GOAL_LEFT, GOAL_RIGHT, GOAL_BOTH = 0, 1, 2, 3  # vcm.goal.type
CORNER_L, CORNER_T = 1, 2  # vcm.corner.type (detectCorner.lua: 1 for L, 2 for T)
RIM_FRACTION = 0.7  # ball rim sample points at this fraction of the radius (inside the silhouette)
OPAQUE = np.array([group != SEE_THROUGH_GROUP for group in range(6)], dtype=np.uint8)  # mj_ray geomgroup


def _f(default: float, unit: str, lo: float, hi: float, description: str):
    return Field(default, ge=lo, le=hi, description=description, json_schema_extra={"unit": unit})


class NoiseParams(Strict):
    """Errors of one kind of percept, as functions of its horizontal distance r."""

    range_sd_base_m: float = _f(0.0, "m", 0.0, 5.0, "range noise sd at r = 0 (sd = base + frac · r)")
    range_sd_frac: float = _f(0.25, "1", 0.0, 2.0,
                              "range noise sd per metre of range (UPenn's dr = 0.25 · r as an upper bound)")
    bearing_sd_base_deg: float = _f(10.0, "deg", 0.0, 90.0,
                                    "bearing noise sd at r = 0 (UPenn's da = 10° as an upper bound)")
    bearing_sd_per_m_deg: float = _f(0.0, "deg/m", 0.0, 30.0, "bearing noise sd growth per metre of range")
    miss_base: float = _f(0.0, "1", 0.0, 1.0, "probability of missing a seen object at r = 0")
    miss_per_m: float = _f(0.025, "1/m", 0.0, 1.0, "growth of the miss probability per metre")
    miss_max: float = _f(0.9, "1", 0.0, 1.0, "cap of the miss probability")
    false_positive_rate: float = _f(0.01, "1", 0.0, 1.0,
                                    "probability per processed frame of a false detection when the object is not seen")
    max_range_m: float = _f(10.0, "m", 0.1, 20.0, "nothing farther is reported (true or false)")

    def range_sd(self, r: float) -> float:
        return self.range_sd_base_m + self.range_sd_frac * r

    def bearing_sd_rad(self, r: float) -> float:
        return math.radians(self.bearing_sd_base_deg + self.bearing_sd_per_m_deg * r)

    def miss_probability(self, r: float) -> float:
        return min(self.miss_max, self.miss_base + self.miss_per_m * r)


class BallOracleParams(NoiseParams):
    min_diameter_px: float = _f(3.0, "px", 0.0, 50.0,
                                "smallest ball seen, diameter in label A pixels (detectBall: area >= 6)")
    report_dr_frac: float = _f(0.25, "1", 0.0, 2.0, "vcm.ball.dr = this · r (detectBall.lua)")
    report_da_deg: float = _f(10.0, "deg", 0.0, 90.0, "vcm.ball.da (detectBall.lua)")


class GoalOracleParams(NoiseParams):
    min_width_px: float = _f(1.5, "px", 0.0, 50.0, "narrowest post seen, width in label A pixels")
    crossbar_probe_m: float = _f(0.3, "m", 0.0, 2.0, (
        "a single post is typed left/right only when the crossbar this far from it is seen and the "
        "post's top is in the image (detectGoal: crossbar search, post touching the top is unknown)"))
    wrong_type_prob: float = _f(0.0, "1", 0.0, 1.0, "a typed single post gets the other side's type")


class CornerOracleParams(NoiseParams):
    arm_m: float = _f(0.3, "m", 0.01, 3.0, "the corner's line ends (v1, v2) this far along its two lines")


class LineOracleParams(NoiseParams):
    sample_step_m: float = _f(0.1, "m", 0.01, 1.0, (
        "a line is sampled this often along its length; the visible runs of samples (in the image, "
        "unblocked, within max_range_m) are the reported lines, their ends refined by bisection"))
    min_length_px: float = _f(10.0, "px", 0.0, 500.0,
                              "shortest reported line in label A pixels (detect_lines min_length_px, top camera)")
    merge_gap_m: float = _f(1.0, "m", 0.0, 10.0, (
        "visible runs of one field line with a hidden gap of at most this are one line (detect_lines merge_gap_m)"))
    false_length_m: float = _f(0.5, "m", 0.05, 5.0, "length of a false line (a random segment on the ground)")


class SpotOracleParams(NoiseParams):
    min_size_px: float = _f(2.0, "px", 0.0, 50.0, "smallest penalty mark seen, its cross's width in label A pixels")


class VisibilityParams(Strict):
    min_visible_fraction: float = _f(0.5, "1", 0.0, 1.0, (
        "share of an object's sample points that must be in the image and unblocked ('ball >= half visible')"))
    post_samples: int = Field(5, ge=1, le=50, description="sample points along a goal post",
                              json_schema_extra={"unit": "1"})


class OracleParams(Strict):
    visibility: VisibilityParams = Field(default_factory=VisibilityParams)
    ball: BallOracleParams = Field(default_factory=BallOracleParams)
    goal: GoalOracleParams = Field(default_factory=lambda: GoalOracleParams(
        miss_base=0.02, miss_per_m=0.02, max_range_m=12.0))
    corner: CornerOracleParams = Field(default_factory=lambda: CornerOracleParams(
        miss_base=0.05, miss_per_m=0.05, false_positive_rate=0.0, max_range_m=4.0))
    line: LineOracleParams = Field(default_factory=lambda: LineOracleParams(
        range_sd_frac=0.01, bearing_sd_base_deg=0.5, miss_per_m=0.05, false_positive_rate=0.0, max_range_m=5.0))
    spot: SpotOracleParams = Field(default_factory=lambda: SpotOracleParams(
        range_sd_frac=0.01, bearing_sd_base_deg=0.5, miss_per_m=0.05, false_positive_rate=0.0, max_range_m=4.0))


def load_oracle_params(path: str | Path = DEFAULT_PATH) -> OracleParams:
    """configs/vision/oracle.toml (or another file) validated; raises runtime.config.ConfigError."""
    return load_config(path, OracleParams)


def oracle_rng(scene_seed: int, robot_index: int) -> np.random.Generator:
    """The oracle's generator of one robot: seeded by the scene seed and the robot's index."""
    return np.random.default_rng([int(scene_seed), int(robot_index), ORACLE_STREAM])


@dataclass(frozen=True)
class Corner:
    """A field corner: its kind (CORNER_L / CORNER_T), vertex and the directions of its two lines
    (for a T: the stem first, then one side of the bar), in field coordinates."""

    name: str
    kind: int
    xy: tuple[float, float]
    arm1: tuple[float, float]
    arm2: tuple[float, float]


def field_corners(cfg) -> list[Corner]:
    """The L and T corners of a field config (sim.field.field_landmarks), with their lines."""
    out = []
    for name, lm in field_landmarks(cfg).items():
        sx = math.copysign(1.0, lm.x) if lm.x else 0.0
        sy = math.copysign(1.0, lm.y) if lm.y else 0.0
        if name.startswith("l_corner_"):  # field corner: along the goal line and the sideline
            out.append(Corner(name, CORNER_L, lm.xy, (-sx, 0.0), (0.0, -sy)))
        elif name.startswith("l_"):  # front corner of a box: towards the goal line and along the front line
            out.append(Corner(name, CORNER_L, lm.xy, (sx, 0.0), (0.0, -sy)))
        elif name.startswith("t_centre_"):  # centre line meets the sideline: stem into the field
            out.append(Corner(name, CORNER_T, lm.xy, (0.0, -sy), (1.0, 0.0)))
        elif name.startswith("t_"):  # a box's side line meets the goal line
            out.append(Corner(name, CORNER_T, lm.xy, (-sx, 0.0), (0.0, sy)))
    return out


@dataclass(frozen=True)
class FieldLine:
    """A straight field line (centre of its width) in field coordinates."""

    name: str
    a: tuple[float, float]
    b: tuple[float, float]


def field_lines(cfg) -> list[FieldLine]:
    """The straight lines a line detector reports (sim.field's boxes): sidelines, goal lines, the
    centre line, the penalty (and goal) area lines. Not the centre circle (detect_lines drops it),
    the centre mark or the penalty marks (shorter than a detected line; the marks are vcm.spot)."""
    f = cfg.field
    hl, hw = f.length_m / 2, f.width_m / 2
    out = [FieldLine("centre", (0.0, -hw), (0.0, hw))]
    boxes = [("penalty_area", f.penalty_area_depth_m, f.penalty_area_width_m)]
    if f.goal_area_depth_m is not None and f.goal_area_width_m is not None:
        boxes.append(("goal_area", f.goal_area_depth_m, f.goal_area_width_m))
    for s, n in ((1, "pos"), (-1, "neg")):
        out.append(FieldLine(f"sideline_{n}_y", (-hl, s * hw), (hl, s * hw)))
        out.append(FieldLine(f"goal_line_{n}_x", (s * hl, -hw), (s * hl, hw)))
        for box, depth, width in boxes:
            x = s * (hl - depth)
            out.append(FieldLine(f"{box}_{n}_x_front", (x, -width / 2), (x, width / 2)))
            for sy, ny in ((1, "pos"), (-1, "neg")):
                out.append(FieldLine(f"{box}_{n}_x_side_{ny}_y", (s * hl, sy * width / 2), (x, sy * width / 2)))
    return out


def _zeros(n: int) -> list[float]:
    return [0.0] * n


def empty_ball() -> dict:
    return {"detect": 0.0, "centroid": _zeros(2), "v": _zeros(4), "r": 0.0, "dr": 0.0, "da": 0.0,
            "axisMajor": 0.0, "axisMinor": 0.0}


def empty_goal() -> dict:
    return {"detect": 0.0, "color": 0.0, "type": 0.0, "v1": _zeros(4), "v2": _zeros(4),
            "postBoundingBox1": _zeros(4), "postBoundingBox2": _zeros(4),
            "postCentroid1": _zeros(2), "postCentroid2": _zeros(2),
            "postAxis1": _zeros(2), "postAxis2": _zeros(2),
            "postOrientation1": 0.0, "postOrientation2": 0.0}


def empty_corner() -> dict:
    return {"detect": 0.0, "type": 0.0, "vc0": _zeros(4), "v10": _zeros(4), "v20": _zeros(4),
            "v": _zeros(4), "v1": _zeros(4), "v2": _zeros(4)}


def empty_line() -> dict:
    out = {"detect": 0.0, "nLines": 0.0}
    for key in ("v1x", "v1y", "v2x", "v2y", "endpoint11", "endpoint12", "endpoint21", "endpoint22",
                "lengths", "angles"):
        out[key] = _zeros(MAX_LINES)
    out.update(v=_zeros(4), angle=0.0)
    return out


def empty_spot() -> dict:
    return {"detect": 0.0, "color": 0.0, "v": _zeros(4), "bboxB": _zeros(4), "centroid": _zeros(2)}


def _line_angle(dx: float, dy: float) -> float:
    """Direction of a line (no sense) in (-pi/2, pi/2], as detect_lines' Line.angle_rad."""
    a = math.atan2(dy, dx)
    if a <= -math.pi / 2:
        a += math.pi
    elif a > math.pi / 2:
        a -= math.pi
    return a


class OracleSource:
    """Oracle percepts of one robot (see the module docstring)."""

    def __init__(self, world, robot_id: str, params: OracleParams | None = None,
                 rng: np.random.Generator | None = None):
        self.world = world
        self.robot_id = robot_id
        self.index = world._robot_index(robot_id)
        self.params = params if params is not None else load_oracle_params()
        self.rng = rng if rng is not None else oracle_rng(world.scene.scene.seed, self.index)
        m = world.model
        self.head_body = m.body(f"{robot_id}/Head").id
        self.ball_geom = m.geom("ball").id
        cfg = world.field
        self.ball_radius = cfg.ball.radius_m
        self.post_top = cfg.goal.height_m + cfg.goal.crossbar_diameter_m
        self.crossbar_z = cfg.goal.height_m + cfg.goal.crossbar_diameter_m / 2
        self.post_radius = cfg.goal.post_diameter_m / 2
        px, py = post_centre_x(cfg), post_centre_y(cfg)
        # goal -> (post at +y, post at -y): (field xy, geom id); crossbar geom
        self.goals = {}
        for sx, nx in ((1, "pos"), (-1, "neg")):
            posts = [((sx * px, sy * py), m.geom(f"goal_{nx}_x_post_{ny}_y").id)
                     for sy, ny in ((1, "pos"), (-1, "neg"))]
            self.goals[nx] = (posts, m.geom(f"goal_{nx}_x_crossbar").id)
        self.corners = field_corners(cfg)
        self.corner_xyz = np.array([[c.xy[0], c.xy[1], LINE_THICKNESS + 1e-3] for c in self.corners])
        self.lines = field_lines(cfg)
        self.line_z = LINE_THICKNESS + 1e-3
        hl = cfg.field.length_m / 2 - cfg.field.penalty_mark_distance_m
        self.spots = [(hl, 0.0), (-hl, 0.0)]
        self.spot_size = cfg.field.penalty_mark_size_m
        self.post_mid = np.array([[*xy, self.post_top / 2] for posts, _ in self.goals.values() for xy, _ in posts])

    # ------------------------------------------------------------ frames
    def ground_in_world(self) -> np.ndarray:
        """The robot's ground frame in the world (ground truth, the renderer's kinematics)."""
        d = self.world.data
        t = self.world.torso_ids[self.index]
        rot = d.xmat[t].reshape(3, 3)
        return K.transform(K.rot_z(math.atan2(rot[1, 0], rot[0, 0])), (d.xpos[t][0], d.xpos[t][1], 0.0))

    def view(self, camera: str) -> HeadTransform:
        """The camera's true geometry now as a HeadTransform (MuJoCo's camera pose)."""
        w = self.world
        d = w.data
        info = w.robots[self.robot_id].info(camera)
        cid = w.camera_ids[(self.robot_id, camera)]
        mat = d.cam_xmat[cid].reshape(3, 3)  # columns: MuJoCo camera x (right), y (up), z (backward)
        cam_world = K.transform(np.stack([-mat[:, 2], -mat[:, 0], mat[:, 1]], axis=1), d.cam_xpos[cid])
        world_to_ground = np.linalg.inv(self.ground_in_world())
        t = w.torso_ids[self.index]
        torso_world = K.transform(d.xmat[t].reshape(3, 3), d.xpos[t])
        return HeadTransform(info, world_to_ground @ torso_world, world_to_ground @ cam_world, "L")

    # ------------------------------------------------------------ visibility
    def _unblocked(self, origin: np.ndarray, point: np.ndarray, targets: tuple[int, ...]) -> bool:
        """True when the first opaque geom on the ray origin -> point is a target or lies beyond the point."""
        return bool(self._unblocked_many(origin, np.asarray(point, float)[None, :], targets)[0])

    def _unblocked_many(self, origin: np.ndarray, points: np.ndarray, targets: tuple[int, ...]) -> np.ndarray:
        """`_unblocked` for (n, 3) world points at once: one mj_multiRay from the camera, leaving out
        the see-through group (lines, nets) so the first hit is the first opaque geom."""
        n = len(points)
        if n == 0:
            return np.zeros(0, dtype=bool)
        vec = points - origin
        dist = np.sqrt(np.einsum("ij,ij->i", vec, vec))
        near = dist < 1e-9
        vec = vec / np.where(near, 1.0, dist)[:, None]
        gid = np.empty(n, dtype=np.int32)
        hit = np.empty(n, dtype=float)
        mujoco.mj_multiRay(self.world.model, self.world.data, np.asarray(origin, float), vec.reshape(-1), OPAQUE,
                           1, self.head_body, gid, hit, None, n, float(dist.max()) + 1.0)
        seen = near | (gid < 0) | (hit >= dist - 1e-6)
        for t in targets:
            seen |= gid == t
        return seen

    def _seen(self, ht: HeadTransform, origin: np.ndarray, to_ground: np.ndarray, points: np.ndarray,
              targets: tuple[int, ...]) -> tuple[float, np.ndarray]:
        """(share of the world points seen, (n,) seen mask)."""
        g = points @ to_ground[:3, :3].T + to_ground[:3, 3]
        px, py = ht.pixel_of(g[:, 0], g[:, 1], g[:, 2])
        seen = ht.in_image(px, py) & np.isfinite(px)
        if seen.any():
            seen[seen] = self._unblocked_many(origin, points[seen], targets)
        return float(seen.mean()), seen

    # ------------------------------------------------------------ noise
    def _noisy(self, p: NoiseParams, x: float, y: float, n_r: float, n_a: float) -> tuple[float, float, float]:
        """(x, y, r) with range and bearing noise from standard normal draws n_r, n_a."""
        r = math.hypot(x, y)
        a = math.atan2(y, x)
        r2 = max(0.01, r + p.range_sd(r) * n_r)
        a2 = a + p.bearing_sd_rad(r) * n_a
        return r2 * math.cos(a2), r2 * math.sin(a2), r2

    # ------------------------------------------------------------ percepts
    def percepts(self, camera: str) -> dict[str, dict]:
        """The vcm tables for the frame `camera` would deliver now: table key -> field values
        (every field of the table; zeros where nothing is detected)."""
        ht = self.view(camera)
        g2w = self.ground_in_world()
        w2g = np.linalg.inv(g2w)
        origin = self.world.data.cam_xpos[self.world.camera_ids[(self.robot_id, camera)]].copy()
        u = self.rng.random(16)
        n = self.rng.standard_normal(12)
        # drawn after the first ones, so ball/goal/corner keep their sequences of before
        u_line = self.rng.random(MAX_LINES + 4)
        n_line = self.rng.standard_normal(4 * MAX_LINES)
        u_spot = self.rng.random(4)
        n_spot = self.rng.standard_normal(2)
        out = {"vcm.ball": self._ball(ht, origin, w2g, u[0:4], n[0:2]),
               "vcm.goal": self._goal(ht, origin, w2g, u[4:12], n[2:10]),
               "vcm.corner": self._corner(ht, origin, w2g, u[12:16], n[10:12]),
               "vcm.line": self._line(ht, origin, w2g, u_line, n_line),
               "vcm.spot": self._spot(ht, origin, w2g, u_spot, n_spot)}
        return {table: {k: [float(a) for a in v] if isinstance(v, list) else float(v) for k, v in fields.items()}
                for table, fields in out.items()}

    def _random_ground(self, ht: HeadTransform, ux: float, uy: float, z: float, max_range: float):
        """A ground-frame point at height z seen at a random pixel below the horizon (ux, uy in
        0..1), brought nearer along its bearing if beyond `max_range`; None if the camera sees
        no ground."""
        w, h = ht.size_px(SCALE_A)
        px = ux * (w - 1)
        horizon = float(ht.horizon_row(px, SCALE_A))
        top = max(0.0, horizon + 1.0) if math.isfinite(horizon) else 0.0
        if top > h - 1:
            return None
        x, y = ht.project(px, top + uy * (h - 1 - top), z, SCALE_A)
        x, y = float(x), float(y)
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        r = math.hypot(x, y)
        if r > max_range:
            x, y = x * max_range / r, y * max_range / r
        return x, y

    def _depth(self, ht: HeadTransform, p_ground) -> float:
        return float((np.asarray(p_ground, float) - ht.position_m) @ ht.rotation[:, 0])

    def _ball(self, ht, origin, w2g, u, n) -> dict:
        p = self.params.ball
        out = empty_ball()
        d = self.world.data
        c = d.xpos[self.world.ball_body].copy()
        rad = self.ball_radius
        view = c - origin
        dist = float(np.linalg.norm(view))
        view /= dist
        side = np.cross(view, (0.0, 0.0, 1.0))
        side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([0.0, 1.0, 0.0])
        up = np.cross(side, view)
        k = RIM_FRACTION * rad
        points = np.stack([c, c + k * side, c - k * side, c + k * up, c - k * up])
        cg = w2g[:3, :3] @ c + w2g[:3, 3]
        r_true = math.hypot(cg[0], cg[1])
        depth = self._depth(ht, cg)
        diameter = 2 * rad * ht.focal_px(SCALE_A) / depth if depth > 1e-6 else 0.0
        share, _ = self._seen(ht, origin, w2g, points, (self.ball_geom,))
        seen = (share >= self.params.visibility.min_visible_fraction and diameter >= p.min_diameter_px
                and r_true <= p.max_range_m)
        if seen and u[0] >= p.miss_probability(r_true):
            x, y, r = self._noisy(p, cg[0], cg[1], n[0], n[1])
            cx, cy = ht.pixel_of(cg[0], cg[1], cg[2], SCALE_A)
            z = float(cg[2])
        elif not seen and u[1] < p.false_positive_rate:
            spot = self._random_ground(ht, u[2], u[3], rad, p.max_range_m)
            if spot is None:
                return out
            x, y = spot
            r, z = math.hypot(x, y), rad
            cx, cy = ht.pixel_of(x, y, z, SCALE_A)
            depth = self._depth(ht, (x, y, z))
            diameter = 2 * rad * ht.focal_px(SCALE_A) / depth
        else:
            return out
        out.update(detect=1.0, centroid=[float(cx), float(cy)], v=[x, y, z, 1.0], r=r,
                   dr=p.report_dr_frac * r, da=math.radians(p.report_da_deg),
                   axisMajor=float(diameter), axisMinor=float(diameter))
        return out

    def _post_image(self, ht, xy_ground) -> dict:
        """Pixel fields of a post standing at ground (x, y): label A box, centroid, axes, orientation."""
        x, y = xy_ground
        zs = np.linspace(0.0, self.post_top, 21)
        px, py = ht.pixel_of(np.full_like(zs, x), np.full_like(zs, y), zs, SCALE_A)
        inside = ht.in_image(px, py, SCALE_A) & np.isfinite(px)
        if not inside.any():
            inside = np.isfinite(px)
        px, py = px[inside], py[inside]
        depth = self._depth(ht, (x, y, self.post_top / 2))
        width = 2 * self.post_radius * ht.focal_px(SCALE_A) / max(depth, 1e-6)
        w, h = ht.size_px(SCALE_A)
        box = [max(-0.5, float(px.min()) - width / 2), min(w - 0.5, float(px.max()) + width / 2),
               max(-0.5, float(py.min())), min(h - 0.5, float(py.max()))]
        length = float(math.hypot(px[-1] - px[0], py[-1] - py[0])) if len(px) > 1 else 0.0
        orientation = float(math.atan2(-(py[-1] - py[0]), px[-1] - px[0])) if len(px) > 1 else math.pi / 2
        return {"box": box, "centroid": [(box[0] + box[1]) / 2, (box[2] + box[3]) / 2],
                "axis": [max(length, width), width], "orientation": orientation,
                "top_in_image": bool(inside[-1]) if len(inside) else False}

    def _goal(self, ht, origin, w2g, u, n) -> dict:
        p = self.params.goal
        vis = self.params.visibility
        out = empty_goal()
        candidates = []  # (goal name, [(post index, ground xy, r)])
        # cull: posts behind the camera or far beside the image need no closer look
        mid = self.post_mid @ w2g[:3, :3].T + w2g[:3, 3]
        mx, _ = ht.pixel_of(mid[:, 0], mid[:, 1], mid[:, 2])
        width, _ = ht.size_px()
        near = np.isfinite(mx) & (mx > -0.5 * width) & (mx < 1.5 * width)
        slot = 0
        for gname, (posts, crossbar) in self.goals.items():
            seen_posts = []
            for (fx, fy), geom in posts:
                if not near[slot]:
                    slot += 1
                    continue
                zs = np.linspace(0.05, self.post_top - 0.1, vis.post_samples) if vis.post_samples > 1 \
                    else np.array([self.post_top / 2])
                pts = np.stack([np.full_like(zs, fx), np.full_like(zs, fy), zs], axis=1)
                gp = w2g[:3, :3] @ np.array([fx, fy, 0.0]) + w2g[:3, 3]
                r = math.hypot(gp[0], gp[1])
                depth = self._depth(ht, (gp[0], gp[1], self.post_top / 2))
                width = 2 * self.post_radius * ht.focal_px(SCALE_A) / depth if depth > 1e-6 else 0.0
                ok = r <= p.max_range_m and width >= p.min_width_px
                if ok:
                    share, _ = self._seen(ht, origin, w2g, pts, (geom, crossbar))
                    ok = share >= vis.min_visible_fraction
                if ok and u[slot] >= p.miss_probability(r):
                    seen_posts.append((slot, (float(gp[0]), float(gp[1])), r, (fx, fy)))
                slot += 1
            if seen_posts:
                candidates.append((gname, seen_posts, crossbar))
        if candidates:
            gname, seen_posts, crossbar = max(candidates, key=lambda c: (len(c[1]), -min(s[2] for s in c[1])))
            images = [self._post_image(ht, s[1]) for s in seen_posts]
            noisy = [self._noisy(p, *s[1], n[2 * s[0]], n[2 * s[0] + 1]) for s in seen_posts]
            if len(seen_posts) == 2:
                order = sorted(range(2), key=lambda i: images[i]["centroid"][0])  # left in the image first
                kind = GOAL_BOTH
            else:
                order = [0]
                kind = self._single_post_type(ht, origin, w2g, gname, seen_posts[0][3], images[0], crossbar, u[6])
        elif u[4] < p.false_positive_rate:
            spot = self._random_ground(ht, u[5], u[7], 0.0, p.max_range_m)
            if spot is None:
                return out
            images = [self._post_image(ht, spot)]
            noisy = [(spot[0], spot[1], math.hypot(*spot))]
            order, kind = [0], GOAL_UNKNOWN
        else:
            return out
        out.update(detect=1.0, color=float(Label.YELLOW), type=float(kind))
        for k, i in enumerate(order, start=1):
            x, y, _ = noisy[i]
            im = images[i]
            out[f"v{k}"] = [x, y, 0.0, 1.0]
            out[f"postBoundingBox{k}"] = im["box"]
            out[f"postCentroid{k}"] = im["centroid"]
            out[f"postAxis{k}"] = im["axis"]
            out[f"postOrientation{k}"] = im["orientation"]
        return out

    def _single_post_type(self, ht, origin, w2g, gname, post_xy, image, crossbar, u_flip) -> int:
        """Left/right from the crossbar next to the post (detectGoal.lua), unknown if not seen."""
        posts, _ = self.goals[gname]
        other = next(xy for xy, _ in posts if xy != post_xy)
        if not image["top_in_image"]:
            return GOAL_UNKNOWN
        direction = np.array([other[0] - post_xy[0], other[1] - post_xy[1]])
        direction /= np.linalg.norm(direction)
        probe = np.array([post_xy[0] + self.params.goal.crossbar_probe_m * direction[0],
                          post_xy[1] + self.params.goal.crossbar_probe_m * direction[1], self.crossbar_z])
        post_top = np.array([post_xy[0], post_xy[1], self.crossbar_z])
        share, _ = self._seen(ht, origin, w2g, probe[None, :], (crossbar,))
        if share < 1.0:
            return GOAL_UNKNOWN
        gp = np.stack([probe, post_top]) @ w2g[:3, :3].T + w2g[:3, 3]
        px, _ = ht.pixel_of(gp[:, 0], gp[:, 1], gp[:, 2], SCALE_A)
        kind = GOAL_LEFT if px[0] > px[1] else GOAL_RIGHT  # crossbar to the right: a left post
        if u_flip < self.params.goal.wrong_type_prob:
            kind = GOAL_RIGHT if kind == GOAL_LEFT else GOAL_LEFT
        return kind

    def _corner(self, ht, origin, w2g, u, n) -> dict:
        p = self.params.corner
        out = empty_corner()
        gp_all = self.corner_xyz @ w2g[:3, :3].T + w2g[:3, 3]
        px, py = ht.pixel_of(gp_all[:, 0], gp_all[:, 1], gp_all[:, 2])
        r_all = np.hypot(gp_all[:, 0], gp_all[:, 1])
        inside = ht.in_image(px, py) & np.isfinite(px) & (r_all <= p.max_range_m)
        best = None  # the nearest corner seen (detectCorner picks the closest)
        for i in np.flatnonzero(inside)[np.argsort(r_all[inside])]:
            if self._unblocked(origin, self.corner_xyz[i], ()):
                best = (self.corners[i], float(r_all[i]), gp_all[i])
                break
        if best is not None and u[0] >= p.miss_probability(best[1]):
            c, _, gp = best
            x, y, _ = self._noisy(p, gp[0], gp[1], n[0], n[1])
            rot = w2g[:2, :2]
            arms = [rot @ np.array(a) for a in (c.arm1, c.arm2)]
            true_pts = [gp[:2]] + [gp[:2] + p.arm_m * a for a in arms]
            kind = c.kind
        elif best is None and u[1] < p.false_positive_rate:
            spot = self._random_ground(ht, u[2], u[3], 0.0, p.max_range_m)
            if spot is None:
                return out
            x, y = spot
            a = 2 * math.pi * u[0]
            arms = [np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])]
            true_pts = [np.array(spot)] + [np.array(spot) + p.arm_m * arm for arm in arms]
            kind = CORNER_L
        else:
            return out
        shift = np.array([x, y]) - true_pts[0]
        ground = [pt + shift for pt in true_pts]
        pix = [ht.pixel_of(pt[0], pt[1], 0.0, SCALE_A) for pt in true_pts]
        out.update(detect=1.0, type=float(kind))
        for key, (cx, cy) in zip(("vc0", "v10", "v20"), pix):
            out[key] = [float(cx), float(cy), 0.0, 0.0]
        for key, pt in zip(("v", "v1", "v2"), ground):
            out[key] = [float(pt[0]), float(pt[1]), 0.0, 1.0]
        return out

    # ------------------------------------------------------------ lines and the penalty spot
    def _line_points_seen(self, ht, origin, g2w, xy: np.ndarray, max_range: float) -> np.ndarray:
        """Ground-frame points (n, 2) of field lines: in the image, within range and unblocked."""
        px, py = ht.pixel_of(xy[:, 0], xy[:, 1], self.line_z)
        seen = np.isfinite(px) & ht.in_image(px, py) & (np.hypot(xy[:, 0], xy[:, 1]) <= max_range)
        if seen.any():
            g = np.column_stack([xy[seen], np.full(int(seen.sum()), self.line_z)])
            seen[seen] = self._unblocked_many(origin, g @ g2w[:3, :3].T + g2w[:3, 3], ())
        return seen

    def _line_samples(self, step: float) -> tuple[np.ndarray, list[tuple[int, int, float]]]:
        """Every straight field line sampled every `step` (field frame, (N, 2)) and per line
        (first sample, number of samples, length); made once."""
        if getattr(self, "_samples_step", None) != step:
            pts, spans = [], []
            for ln in self.lines:
                a, b = np.array(ln.a, float), np.array(ln.b, float)
                length = float(np.linalg.norm(b - a))
                k = max(2, int(math.ceil(length / step)) + 1)
                ts = np.linspace(0.0, 1.0, k)
                spans.append((sum(len(q) for q in pts), k, length))
                pts.append(a[None, :] + ts[:, None] * (b - a)[None, :])
            self._samples, self._spans, self._samples_step = np.concatenate(pts), spans, step
        return self._samples, self._spans

    def _visible_runs(self, ht, origin, w2g, p) -> list[tuple[np.ndarray, np.ndarray]]:
        """The visible pieces (ground-frame ends) of every straight field line, line by line: all
        samples projected and ray-cast at once, then each piece's ends refined by bisection (all
        ends of all lines at once) towards where the line leaves the image, the range or the view."""
        g2w = np.linalg.inv(w2g)
        rot, shift = w2g[:2, :2], w2g[:2, 3]
        samples, spans = self._line_samples(p.sample_step_m)
        seen_all = self._line_points_seen(ht, origin, g2w, samples @ rot.T + shift, p.max_range_m)
        if not seen_all.any():
            return []
        seg_a, seg_b, t_in, t_out = [], [], [], []
        for li, (s0, k, length) in enumerate(spans):
            seen = seen_all[s0:s0 + k]
            if not seen.any():
                continue
            edges = np.diff(np.concatenate(([0], seen.astype(np.int8), [0])))
            starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
            ts = np.linspace(0.0, 1.0, k)
            # one field line hidden in the middle (a robot) is still one line when the gap is short
            merged = [[int(starts[0]), int(stops[0])]]
            for i, j in zip(starts[1:], stops[1:]):
                if (ts[i] - ts[merged[-1][1]]) * length <= p.merge_gap_m:
                    merged[-1][1] = int(j)
                else:
                    merged.append([int(i), int(j)])
            a = rot @ np.array(self.lines[li].a, float) + shift
            b = rot @ np.array(self.lines[li].b, float) + shift
            for i, j in merged:
                seg_a += [a, a]
                seg_b += [b, b]
                t_in += [ts[i], ts[j]]
                t_out += [ts[i - 1] if i > 0 else 0.0, ts[j + 1] if j < k - 1 else 1.0]
        seg_a, seg_b = np.array(seg_a), np.array(seg_b)
        t_in, t_out = np.array(t_in), np.array(t_out)
        open_end = t_in != t_out  # an end at the line's own end stays there
        for _ in range(8):
            mid = (t_in + t_out) / 2
            ok = self._line_points_seen(ht, origin, g2w, seg_a + mid[:, None] * (seg_b - seg_a), p.max_range_m)
            t_in = np.where(open_end & ok, mid, t_in)
            t_out = np.where(open_end & ~ok, mid, t_out)
        ends = seg_a + t_in[:, None] * (seg_b - seg_a)
        return [(ends[2 * r], ends[2 * r + 1]) for r in range(len(ends) // 2)]

    def _line(self, ht, origin, w2g, u, n) -> dict:
        p = self.params.line
        out = empty_line()
        found = []  # (true ground end 1, end 2)
        runs = self._visible_runs(ht, origin, w2g, p)
        if runs:
            e = np.array(runs)  # (n, 2 ends, 2)
            px, py = ht.pixel_of(e[:, :, 0], e[:, :, 1], 0.0, SCALE_A)
            long_enough = np.hypot(px[:, 1] - px[:, 0], py[:, 1] - py[:, 0]) >= \
                p.min_length_px * ht.size_px(SCALE_A)[0] / 320
            found = [run for run, ok in zip(runs, long_enough) if ok]
        found.sort(key=lambda e: -float(np.linalg.norm(e[1] - e[0])))  # longest first, as detect_lines
        lines = []
        for rank, (e1, e2) in enumerate(found[:MAX_LINES]):
            near = min(math.hypot(*e1), math.hypot(*e2))
            if u[rank] < p.miss_probability(near):
                continue
            v1 = self._noisy(p, float(e1[0]), float(e1[1]), n[4 * rank], n[4 * rank + 1])[:2]
            v2 = self._noisy(p, float(e2[0]), float(e2[1]), n[4 * rank + 2], n[4 * rank + 3])[:2]
            lines.append((v1, v2, e1, e2))
        if not found and u[MAX_LINES] < p.false_positive_rate:
            spot = self._random_ground(ht, u[MAX_LINES + 1], u[MAX_LINES + 2], 0.0, p.max_range_m)
            if spot is not None:
                ang = math.pi * u[MAX_LINES + 3]
                d = 0.5 * p.false_length_m * np.array([math.cos(ang), math.sin(ang)])
                e1, e2 = np.array(spot) - d, np.array(spot) + d
                lines.append((tuple(e1), tuple(e2), e1, e2))
        if not lines:
            return out
        lines.sort(key=lambda ln: -math.hypot(ln[1][0] - ln[0][0], ln[1][1] - ln[0][1]))
        out.update(detect=1.0, nLines=float(len(lines)))
        for i, (v1, v2, e1, e2) in enumerate(lines):
            p1 = ht.pixel_of(e1[0], e1[1], 0.0, SCALE_A)
            p2 = ht.pixel_of(e2[0], e2[1], 0.0, SCALE_A)
            out["v1x"][i], out["v1y"][i], out["v2x"][i], out["v2y"][i] = v1[0], v1[1], v2[0], v2[1]
            out["endpoint11"][i], out["endpoint12"][i] = float(p1[0]), float(p1[1])
            out["endpoint21"][i], out["endpoint22"][i] = float(p2[0]), float(p2[1])
            out["lengths"][i] = math.hypot(v2[0] - v1[0], v2[1] - v1[1])
            out["angles"][i] = _line_angle(v2[0] - v1[0], v2[1] - v1[1])
        v1, v2 = lines[0][0], lines[0][1]
        out["v"] = [(v1[0] + v2[0]) / 2, (v1[1] + v2[1]) / 2, 0.0, 1.0]
        out["angle"] = out["angles"][0]
        return out

    def _spot_image(self, ht, x, y) -> tuple[list[float], list[float], float]:
        """(label B box x0, x1, y0, y1; label A centroid; width in label A px) of a mark at ground (x, y)."""
        h = self.spot_size / 2
        xs = np.array([x - h, x + h, x, x])
        ys = np.array([y, y, y - h, y + h])
        bx, by = ht.pixel_of(xs, ys, 0.0, SCALE_A * SCALE_B)
        ax, ay = ht.pixel_of(xs, ys, 0.0, SCALE_A)
        cx, cy = ht.pixel_of(x, y, 0.0, SCALE_A)
        width = float(max(ax.max() - ax.min(), ay.max() - ay.min()))
        return ([float(bx.min()), float(bx.max()), float(by.min()), float(by.max())],
                [float(cx), float(cy)], width)

    def _spot(self, ht, origin, w2g, u, n) -> dict:
        p = self.params.spot
        out = empty_spot()
        h = self.spot_size / 2
        best = None  # the nearest mark seen
        for sx, sy in self.spots:
            g = w2g[:3, :3] @ np.array([sx, sy, 0.0]) + w2g[:3, 3]
            r = math.hypot(g[0], g[1])
            if r > p.max_range_m or (best is not None and r >= best[0]):
                continue
            _, _, width = self._spot_image(ht, g[0], g[1])
            if not (np.isfinite(width) and width >= p.min_size_px):
                continue
            pts = np.array([[sx + dx, sy + dy, self.line_z]
                            for dx, dy in ((0, 0), (h, 0), (-h, 0), (0, h), (0, -h))])
            share, _ = self._seen(ht, origin, w2g, pts, ())
            if share >= self.params.visibility.min_visible_fraction:
                best = (r, float(g[0]), float(g[1]))
        if best is not None and u[0] >= p.miss_probability(best[0]):
            x_true, y_true = best[1], best[2]
            x, y, _ = self._noisy(p, x_true, y_true, n[0], n[1])
        elif best is None and u[1] < p.false_positive_rate:
            spot = self._random_ground(ht, u[2], u[3], 0.0, p.max_range_m)
            if spot is None:
                return out
            x_true, y_true = x, y = spot
        else:
            return out
        box, centroid, _ = self._spot_image(ht, x_true, y_true)
        out.update(detect=1.0, color=float(Label.WHITE), v=[x, y, 0.0, 1.0], bboxB=box, centroid=centroid)
        return out
