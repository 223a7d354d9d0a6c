"""Vision benchmark (issue 12): time per frame of labelling and detection, and the detectors'
quality against the simulator's ground truth on seeded random scenes; prints the oracle's noise
model fitted from the measured errors (configs/vision/oracle.toml form, ready to paste).

Scenes. Scene k (k < `scenes`) has seed `seed + k`; every benchmark seed is < 10_000, so none is
a colortable training scene (those use seeds >= 10_000, sim/colortable_training.py). Each group
of `SCENES_PER_WORLD` scenes shares one world: the default scene (10 robots) with its own
`[lighting]` (intensity 0.5-1.5, half of the groups with a warm or cool tint), drawn from the
group's first seed. In each world the observer `blue1` runs its own software (sim.software, with
cognition off: the bench calls vision itself) and stands through its motion state machine
before the first scene; the other robots run none. Per scene:
- the observer at a random spot of the field (half the scenes facing anywhere, half towards a
  goal ± 45°), its head at a random yaw and pitch within the joint limits (HeadYaw ±119.5°,
  HeadPitch -38.5..29.5°), placed standing (World.place_robot) with those head angles;
- the ball: mostly in the direction the head looks (near: 0.1-1.5 m, far: 1.5-6 m, up to 35°
  beside the optical axis, so some are outside the image), else anywhere on the field;
- 0-3 other robots (either team) as occluders, some on the line of sight to the ball, the rest
  of the ten standing 40 m away;
- 3 ticks of physics (the robots are placed at rest), then both cameras' frames.

Ground truth (MuJoCo segmentation rendering, per geom, at the camera's resolution; the camera's
true pose from sim.oracle.OracleSource.view):
- the ball is *visible* when its pixels are at least half the area of its full image (the exact
  ellipse a sphere projects to; pixels outside the image or behind another object are missing)
  and it lies within `MAX_RANGE_M` (4 m) on the ground;
- a goal post likewise: its pixels at least half of its projected silhouette (the post's axis
  projected from the ground to its top, times its width at each depth) and within 4 m;
- a field corner (L/T, sim.oracle.field_corners) is in view when its vertex projects inside the
  image within 4 m and a field line shows within 1 pixel of it (nothing hides it);
- a field line is in view when its geoms (a straight line, or the centre circle) show at least
  `LINE_MIN_PX` pixels (top camera; bottom ×1/4);
- the penalty spot is in view when its centre projects inside the image within 4 m and at least
  3 of its 5 sample points (centre and arm ends) show the mark.

Matching. A ball detection is right when within max(0.5 m, 25 % of the true distance) of the true
ball (whether or not the ball counts as visible: a detection of a ball a third hidden is not
false). Posts the same against the nearest of the four real posts. Corners and the spot within
max(0.3 m, 15 %). A detected line is right when both ends and its middle lie within
max(0.15 m, 10 %) of the field's line geoms. Recall: visible objects detected / visible
objects; precision: right detections / detections. Distance error: |r_det - r_true| / r_true of the
right ball detections of visible balls (median, per cent); bearing error likewise (degrees). Post
type: a single post typed left (1) or right (2) is right when it is the goal's left/right post as
the robot sees it (the post farther left); two posts (type 3) when v1 is the left one.

Timing: label A+B (VisionFrame.make: labels and colour counts) and detection (every available
detector) per frame, rendering and the camera model excluded, median and p95 over all frames.

Oracle fit: per object kind, from the right detections of visible objects and the misses: range
sd = base + frac·r and bearing sd = base + per_m·r by least squares on |error|·√(π/2) (the mean
absolute value of a zero-mean Gaussian is sd·√(2/π)); miss probability base + per_m·r by least
squares on the miss indicator of visible objects (up to the oracle's max range); false-positive
rate per frame over the frames in which the object is not visible.

Failure pictures: `--shots DIR` saves annotated images (camera image, label A, truth in green,
detection in magenta, rejected candidates in orange with the check that rejected them) of the
first `SHOTS_PER_KIND` ball misses, false balls and post misses.

Colortable: the shipped one (configs/vision/colortable.raw, sim.colortable_training.default_colortable).
Detectors: those of runtime/vision (ball, goal, lines and corners, spot) with their configs/vision
params.
"""

import importlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import mujoco
import numpy as np

from harness import bench_world
from runtime.vision.frame import SCALE_A, VisionFrame
from runtime.vision.head_transform import HeadTransform
from runtime.vision.labels import FIELD, ORANGE, PINK, ROBOT_BLUE, WHITE, YELLOW
from sim.colortable_training import TRAIN_SEED_MIN, default_colortable
from sim.field import post_centre_x, post_centre_y
from sim.ground_truth import PixelClass, PixelClasses
from sim.oracle import NoiseParams, OracleParams, OracleSource, field_corners, load_oracle_params
from sim.scene import Lighting, load_scene
from sim.software import install_software

OBSERVER = "blue1"
CAMERAS = ("top", "bottom")
SCENES_PER_WORLD = 10
MAX_SEED = TRAIN_SEED_MIN  # 10_000: benchmark seeds < this; colortable training seeds >= this
SEED_STREAM = 0x766973  # "vis": the scene generator's own stream
MAX_RANGE_M = 4.0
VISIBLE_FRACTION = 0.5
SETTLE_TICKS = 3
STANCE_TIMEOUT_S = 5.0
FAR_XY_M = (40.0, 40.0)  # unused robots stand here, 1.5 m apart
LINE_MIN_PX = 300  # line pixels (top camera, 640×480) for a field line to count as in view
SHOTS_PER_KIND = 3
BARS = {  # figure -> (comparison, bar) from issue 12
    "top_ms": ("<=", 8.0), "bottom_ms": ("<=", 3.0),
    "ball_recall": (">=", 0.90), "ball_precision": (">=", 0.98), "ball_dist_err_pct": ("<=", 10.0),
    "post_recall": (">=", 0.85), "post_precision": (">=", 0.95),
}
GOAL_LEFT, GOAL_RIGHT, GOAL_BOTH = 1, 2, 3

# options that make a run of a few seconds: one world, the observer's software standing for ~2 s
QUICK = {"scenes": 2}


# ============================================================== pure logic (tests/sim/test_bench_vision.py)
def sphere_image_area_px(f_px: float, radius_m: float, centre_cam: np.ndarray) -> float:
    """Area in pixels of the image of a sphere (centre in the camera frame: x along the optical
    axis, metres) on a pinhole camera of focal length f_px: the exact ellipse of its tangent cone.
    0 when the sphere is not wholly in front of the camera."""
    x = float(centre_cam[0])
    dist = float(np.linalg.norm(centre_cam))
    if dist <= radius_m or x <= 0:
        return 0.0
    sin_a = radius_m / dist
    cos_a = math.sqrt(1.0 - sin_a * sin_a)
    cos_t = x / dist
    k = cos_t * cos_t - sin_a * sin_a
    if k <= 0:
        return 0.0
    return math.pi * f_px * f_px * sin_a * sin_a * cos_a / k ** 1.5


def visible(pixels: float, full_area_px: float, r_m: float, max_range_m: float = MAX_RANGE_M,
            fraction: float = VISIBLE_FRACTION) -> bool:
    """An object counts as visible when at least `fraction` of its full image shows and it is
    within `max_range_m` on the ground."""
    return full_area_px > 0 and pixels >= fraction * full_area_px and r_m <= max_range_m


def match_tolerance_m(r_true: float, abs_m: float = 0.5, rel: float = 0.25) -> float:
    return max(abs_m, rel * r_true)


def matches(det_xy, true_xy, abs_m: float = 0.5, rel: float = 0.25) -> bool:
    """A detection at det_xy is of the object at true_xy (robot ground frame, m): within
    max(abs_m, rel · true distance)."""
    r = math.hypot(*true_xy)
    return math.hypot(det_xy[0] - true_xy[0], det_xy[1] - true_xy[1]) <= match_tolerance_m(r, abs_m, rel)


def bearing_error_deg(det_xy, true_xy) -> float:
    d = math.atan2(det_xy[1], det_xy[0]) - math.atan2(true_xy[1], true_xy[0])
    return abs(math.degrees((d + math.pi) % (2 * math.pi) - math.pi))


def ratio(num: int, den: int) -> float:
    return num / den if den else float("nan")


def _line_fit(r: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least squares y = a + b·r with a, b >= 0 (a fit with a < 0 goes through 0; b < 0 is a
    constant)."""
    r, y = np.asarray(r, float), np.asarray(y, float)
    if len(r) == 0:
        return float("nan"), float("nan")
    if len(r) < 3 or np.ptp(r) < 1e-6:
        return float(max(np.mean(y), 0.0)), 0.0
    b, a = np.polyfit(r, y, 1)
    if b < 0:
        return float(max(np.mean(y), 0.0)), 0.0
    if a < 0:
        return 0.0, float(max(np.sum(r * y) / np.sum(r * r), 0.0))
    return float(a), float(b)


def fit_sd(r: np.ndarray, err: np.ndarray) -> tuple[float, float]:
    """(base, per metre) of a zero-mean Gaussian error whose sd grows linearly with r, from
    samples: least squares on |err|·√(π/2) (E|e| = sd·√(2/π))."""
    return _line_fit(r, np.abs(np.asarray(err, float)) * math.sqrt(math.pi / 2))


def fit_miss(r: np.ndarray, missed: np.ndarray) -> tuple[float, float, float]:
    """(base, per metre, max) of a miss probability min(max, base + per_m·r): least squares on the
    miss indicator; max is the fitted value at the largest distance seen (at most 1)."""
    r, m = np.asarray(r, float), np.asarray(missed, float)
    base, per_m = _line_fit(r, m)
    if not np.isfinite(base):
        return base, per_m, float("nan")
    top = min(1.0, base + per_m * float(r.max()))
    return min(base, 1.0), per_m, max(top, min(base, 1.0))


@dataclass
class KindStats:
    """What one kind of object gave over all frames, for the oracle fit."""

    r_hit: list = field(default_factory=list)  # true distance of right detections of visible objects
    range_err: list = field(default_factory=list)  # r_det - r_true (m)
    bearing_err: list = field(default_factory=list)  # signed (deg)
    r_seen: list = field(default_factory=list)  # true distance of visible objects (up to the oracle's range)
    missed: list = field(default_factory=list)  # 1 missed, 0 detected
    empty_frames: int = 0  # frames in which none is visible
    false_frames: int = 0  # ... of which with a false detection


def fitted_noise(stats: KindStats, current: NoiseParams) -> dict[str, float]:
    """The NoiseParams fields fitted from `stats`; a figure without data keeps `current`'s value."""
    out = current.model_dump()
    keys = set(NoiseParams.model_fields)
    out = {k: v for k, v in out.items() if k in keys}
    if len(stats.r_hit) >= 3:
        out["range_sd_base_m"], out["range_sd_frac"] = fit_sd(stats.r_hit, stats.range_err)
        out["bearing_sd_base_deg"], out["bearing_sd_per_m_deg"] = fit_sd(stats.r_hit, stats.bearing_err)
    if len(stats.r_seen) >= 3:
        out["miss_base"], out["miss_per_m"], out["miss_max"] = fit_miss(stats.r_seen, stats.missed)
    if stats.empty_frames:
        out["false_positive_rate"] = stats.false_frames / stats.empty_frames
    return out


def oracle_toml(fits: dict[str, dict[str, float]], current: OracleParams) -> str:
    """The [ball], [goal], [corner] sections of configs/vision/oracle.toml with the fitted noise
    (other keys as in `current`)."""
    lines = []
    for kind in ("ball", "goal", "corner"):
        section = getattr(current, kind).model_dump()
        section.update({k: v for k, v in fits.get(kind, {}).items() if np.isfinite(v)})
        limits = type(getattr(current, kind)).model_fields
        lines.append(f"[{kind}]")
        for key, value in section.items():
            meta = limits[key].metadata
            lo = next((m.ge for m in meta if hasattr(m, "ge")), None)
            hi = next((m.le for m in meta if hasattr(m, "le")), None)
            if isinstance(value, float):
                value = min(max(value, lo if lo is not None else value), hi if hi is not None else value)
                lines.append(f"{key} = {value:.4g}".replace("e-0", "e-"))
            else:
                lines.append(f"{key} = {value}")
        lines.append("")
    return "\n".join(lines)


def figure_line(name: str, value: float, detail: str = "") -> str:
    """One figure with PASS/FAIL against its bar (BARS), or no verdict without one."""
    text = f"vision {name} = {_fmt(value)}" + (f" ({detail})" if detail else "")
    if name in BARS:
        op, bar = BARS[name]
        ok = np.isfinite(value) and (value <= bar if op == "<=" else value >= bar)
        text += f"  bar {op} {bar:g}: {'PASS' if ok else 'FAIL'}"
    return text


def _fmt(v: float) -> str:
    if v is None or not np.isfinite(v):
        return "nan"
    return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


# ============================================================== scenes
@dataclass
class Placement:
    observer: tuple[float, float, float]  # x, y, heading (deg)
    head_deg: tuple[float, float]  # yaw, pitch
    ball: tuple[float, float]
    others: dict[str, tuple[float, float, float]]  # robot -> pose of the occluders in play


def scene_lighting(seed: int) -> Lighting:
    rng = np.random.default_rng([seed, SEED_STREAM, 1])
    intensity = float(rng.uniform(0.5, 1.5))
    tint = (1.0, 1.0, 1.0)
    if rng.random() < 0.5:
        t = float(rng.uniform(0.0, 1.0))
        tint = (1.0, 1.0 - 0.12 * t, 1.0 - 0.3 * t) if rng.random() < 0.5 else (1.0 - 0.25 * t, 1.0 - 0.08 * t, 1.0)
    return Lighting(intensity=intensity, tint_rgb=tint)


def _on_field(x: float, y: float, half_length: float, half_width: float) -> bool:
    return abs(x) <= half_length and abs(y) <= half_width


def scene_placement(seed: int, robot_ids: list[str], half_length: float, half_width: float,
                    goal_x: float) -> Placement:
    """The random placement of scene `seed` (see the module doc)."""
    rng = np.random.default_rng([seed, SEED_STREAM, 2])
    x, y = rng.uniform(-half_length + 0.2, half_length - 0.2), rng.uniform(-half_width + 0.2, half_width - 0.2)
    if rng.random() < 0.5:
        heading = rng.uniform(-180.0, 180.0)
    else:
        gx = goal_x * (1 if rng.random() < 0.5 else -1)
        heading = math.degrees(math.atan2(-y, gx - x)) + rng.uniform(-45.0, 45.0)
    yaw, pitch = rng.uniform(-119.5, 119.5), rng.uniform(-38.5, 29.5)
    look = math.radians(heading + yaw)
    ball = None
    for _ in range(20):
        if rng.random() < 0.8:
            r = rng.uniform(0.1, 1.5) if rng.random() < 0.5 else rng.uniform(1.5, 6.0)
            a = look + math.radians(rng.uniform(-35.0, 35.0))
            bx, by = x + r * math.cos(a), y + r * math.sin(a)
        else:
            bx, by = rng.uniform(-half_length, half_length), rng.uniform(-half_width, half_width)
        if _on_field(bx, by, half_length + 0.3, half_width + 0.3) and math.hypot(bx - x, by - y) > 0.12:
            ball = (float(bx), float(by))
            break
    if ball is None:
        ball = (float(x + 1.0 * math.cos(look)), float(y + 1.0 * math.sin(look)))
    others = {}
    candidates = [rid for rid in robot_ids if rid != OBSERVER]
    n = int(rng.integers(0, 4))
    taken = [(x, y), ball]
    for rid in rng.choice(candidates, size=n, replace=False):
        for _ in range(20):
            u = rng.random()
            if u < 0.5:  # on the line of sight to the ball
                f = rng.uniform(0.3, 0.8)
                ox = x + f * (ball[0] - x) + rng.normal(0.0, 0.15)
                oy = y + f * (ball[1] - y) + rng.normal(0.0, 0.15)
            elif u < 0.8:  # somewhere the head looks
                r, a = rng.uniform(0.5, 4.0), look + math.radians(rng.uniform(-30.0, 30.0))
                ox, oy = x + r * math.cos(a), y + r * math.sin(a)
            else:
                ox, oy = rng.uniform(-half_length, half_length), rng.uniform(-half_width, half_width)
            clear = all(math.hypot(ox - tx, oy - ty) > (0.4 if k != 1 else 0.2) for k, (tx, ty) in enumerate(taken))
            if clear:
                others[str(rid)] = (float(ox), float(oy), float(rng.uniform(-180.0, 180.0)))
                taken.append((ox, oy))
                break
    return Placement((float(x), float(y), float(heading)), (float(yaw), float(pitch)), ball, others)


# ============================================================== ground truth in one frame
@dataclass
class Truth:
    ball_xy: tuple[float, float]  # robot ground frame
    ball_r: float
    ball_fraction: float  # shown / full image area
    ball_visible: bool
    ball_px_a: tuple[float, float]  # label A pixel of the centre (may be outside)
    posts: list  # [(goal, side, (x, y), r, fraction, visible, label A (px, py) of its middle)]
    corners: list  # [(name, kind, (x, y), r)] in view
    corners_all: list  # [(kind, (x, y))] every corner
    lines_in_view: int
    spots: list  # [((x, y), r)] in view
    spot_all: list  # [(x, y)]


class TruthMaker:
    """Ground truth of the observer's frames in one world (see the module doc)."""

    def __init__(self, world):
        self.world = world
        m = world.model
        self.classes = PixelClasses(m)
        self.oracle = OracleSource(world, OBSERVER, load_oracle_params())
        self.ball_geom = m.geom("ball").id
        cfg = world.field
        self.post_geoms = {}
        for nx, sx in (("pos", 1), ("neg", -1)):
            for ny, sy in (("pos", 1), ("neg", -1)):
                g = m.geom(f"goal_{nx}_x_post_{ny}_y").id
                self.post_geoms[g] = (nx, ny, (sx * post_centre_x(cfg), sy * post_centre_y(cfg)))
        self.post_radius = cfg.goal.post_diameter_m / 2
        self.post_top = cfg.goal.height_m + cfg.goal.crossbar_diameter_m
        self.ball_radius = cfg.ball.radius_m
        names = [m.geom(g).name for g in range(m.ngeom)]
        self.line_object = np.full(m.ngeom + 1, -1, dtype=np.int32)  # geom id + 1 -> line object
        self.mark_geom = np.zeros(m.ngeom + 1, dtype=bool)
        objects: dict[str, int] = {}
        self.segments = []  # straight pieces of every line geom (field frame): (a, b)
        for g, name in enumerate(names):
            if not name.startswith("line_"):
                continue
            if "penalty_mark" in name:
                self.mark_geom[g + 1] = True
                continue
            key = "circle" if name.startswith("line_centre_circle") else name
            self.line_object[g + 1] = objects.setdefault(key, len(objects))
        mujoco.mj_forward(m, world.data)
        for g, name in enumerate(names):
            if name.startswith("line_") and "mark" not in name:
                c = world.data.geom_xpos[g][:2]
                axis = world.data.geom_xmat[g].reshape(3, 3)[:2, 0]
                half = m.geom_size[g][0]
                self.segments.append((c - half * axis, c + half * axis))
        self.seg_a = np.array([s[0] for s in self.segments])
        self.seg_b = np.array([s[1] for s in self.segments])
        self.corner_defs = field_corners(cfg)
        half = cfg.field.length_m / 2 - cfg.field.penalty_mark_distance_m
        self.spots_field = [(half, 0.0), (-half, 0.0)]
        self.mark_arm = cfg.field.penalty_mark_size_m * 0.4

    def geoms(self, camera: str) -> np.ndarray:
        """(H, W) geom id per pixel (-1: background) of the observer's camera, segmentation render."""
        w = self.world
        cams = w.robot_config.cameras
        width, height = cams.size(camera)
        renderer = w.renderers.get(width, height)
        renderer.update_scene(w.data, camera=w.camera_ids[(OBSERVER, camera)], scene_option=w.renderers.scene_option)
        renderer.enable_segmentation_rendering()
        try:
            seg = renderer.render()
        finally:
            renderer.disable_segmentation_rendering()
        return np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1).astype(np.int32)

    def field_to_ground(self):
        g2w = self.oracle.ground_in_world()
        w2g = np.linalg.inv(g2w)
        return lambda x, y, z=0.0: w2g[:3, :3] @ np.array([x, y, z], float) + w2g[:3, 3]

    def truth(self, camera: str, geoms: np.ndarray) -> Truth:
        ht = self.oracle.view(camera)
        to_g = self.field_to_ground()
        h, w = geoms.shape
        f = ht.focal_px()
        counts = np.bincount(geoms.ravel() + 1, minlength=self.world.model.ngeom + 1)
        # ball
        bw = self.world.data.xpos[self.world.ball_body]
        bg = to_g(*bw)
        cam = (bg - ht.position_m) @ ht.rotation
        full = sphere_image_area_px(f, self.ball_radius, cam)
        shown = float(counts[self.ball_geom + 1])
        frac = shown / full if full > 0 else 0.0
        r_ball = math.hypot(bg[0], bg[1])
        bpx, bpy = ht.pixel_of(bg[0], bg[1], bg[2], SCALE_A)
        # posts
        posts = []
        zs = np.linspace(0.0, self.post_top, 31)
        for g, (nx, ny, (fx, fy)) in self.post_geoms.items():
            pg = to_g(fx, fy)
            pts = np.stack([np.full_like(zs, pg[0]), np.full_like(zs, pg[1]), zs], axis=1)
            pc = (pts - ht.position_m) @ ht.rotation
            area = 0.0
            if (pc[:, 0] > 0.05).all():
                px, py = ht.pixel_of(pts[:, 0], pts[:, 1], pts[:, 2])
                seg_len = np.hypot(np.diff(px), np.diff(py))
                depth_mid = 0.5 * (pc[1:, 0] + pc[:-1, 0])
                area = float(np.sum(seg_len * 2 * self.post_radius * f / depth_mid))
            shown_p = float(counts[g + 1])
            r = math.hypot(pg[0], pg[1])
            fr = shown_p / area if area > 0 else 0.0
            mx, my = ht.pixel_of(pg[0], pg[1], self.post_top / 2, SCALE_A)
            posts.append((nx, ny, (float(pg[0]), float(pg[1])), r, fr, visible(shown_p, area, r),
                          (float(mx), float(my))))
        # corners: vertex in the image, within range, a line within 1 px of it
        corners, corners_all = [], []
        cls = self.classes.table[geoms + 1]
        for c in self.corner_defs:
            cg = to_g(*c.xy)
            corners_all.append((c.kind, (float(cg[0]), float(cg[1]))))
            r = math.hypot(cg[0], cg[1])
            px, py = ht.pixel_of(cg[0], cg[1], 0.0)
            if r > MAX_RANGE_M or not (np.isfinite(px) and 1 <= px < w - 1 and 1 <= py < h - 1):
                continue
            i, j = int(round(float(py))), int(round(float(px)))
            if (cls[max(0, i - 1):i + 2, max(0, j - 1):j + 2] == PixelClass.LINE).any():
                corners.append((c.name, c.kind, (float(cg[0]), float(cg[1])), r))
        # lines
        scale2 = (w / 640.0) ** 2
        per_object = np.bincount(self.line_object[geoms.ravel() + 1] + 1, minlength=self.line_object.max() + 2)[1:]
        lines_in_view = int((per_object >= LINE_MIN_PX * scale2).sum())
        # penalty spots
        spots, spot_all = [], []
        mark = self.mark_geom[geoms + 1]
        for sx, sy in self.spots_field:
            sg = to_g(sx, sy)
            spot_all.append((float(sg[0]), float(sg[1])))
            r = math.hypot(sg[0], sg[1])
            if r > MAX_RANGE_M:
                continue
            a = self.mark_arm
            pts = np.array([(sx, sy), (sx + a, sy), (sx - a, sy), (sx, sy + a), (sx, sy - a)])
            gp = np.array([to_g(px_, py_) for px_, py_ in pts])
            px, py = ht.pixel_of(gp[:, 0], gp[:, 1], gp[:, 2])
            if not (np.isfinite(px[0]) and 1 <= px[0] < w - 1 and 1 <= py[0] < h - 1):
                continue
            hits = 0
            for u, v in zip(px, py):
                if np.isfinite(u) and 0 <= u < w and 0 <= v < h:
                    i, j = int(v), int(u)
                    hits += bool(mark[max(0, i - 1):i + 2, max(0, j - 1):j + 2].any())
            if hits >= 3:
                spots.append(((float(sg[0]), float(sg[1])), r))
        return Truth((float(bg[0]), float(bg[1])), r_ball, frac, visible(shown, full, r_ball),
                     (float(bpx), float(bpy)), posts, corners, corners_all, lines_in_view, spots, spot_all)

    def on_lines(self, xy_ground_pts: np.ndarray, tol: np.ndarray) -> bool:
        """Every point (robot ground frame) within its tolerance of some field line geom."""
        g2w = self.oracle.ground_in_world()
        pts = xy_ground_pts @ g2w[:2, :2].T + g2w[:2, 3]
        ab = self.seg_b - self.seg_a
        for p, t in zip(pts, tol):
            s = np.clip(np.einsum("ij,ij->i", p - self.seg_a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            d = np.hypot(*(self.seg_a + s[:, None] * ab - p).T)
            if d.min() > t:
                return False
        return True


# ============================================================== detectors
def _detector(module: str, fn: str, loader: str):
    """(detect function, params from its configs/vision file) of a detector module."""
    mod = importlib.import_module(module)
    return getattr(mod, fn), getattr(mod, loader)()


@dataclass
class Frame:
    """One camera frame's truth, detections and timings."""

    scene_seed: int
    camera: str
    lighting: float
    truth: Truth
    label_ms: float
    detect_ms: float
    ball: object
    goal: object
    lines: object
    spot: object
    line_ok: list = field(default_factory=list)  # per detected line: on a field line
    detector_ms: dict = field(default_factory=dict)  # detector -> ms
    what: dict = field(default_factory=dict)  # "ball" / "post1" / "post2" -> what the pixels there really show


# ============================================================== annotated pictures
_LABEL_RGB = [(ORANGE, (255, 128, 0)), (YELLOW, (255, 230, 0)), (FIELD, (0, 140, 0)), (WHITE, (255, 255, 255)),
              (ROBOT_BLUE, (40, 80, 255)), (PINK, (255, 90, 200))]


def _label_rgb(a: np.ndarray) -> np.ndarray:
    out = np.zeros(a.shape + (3,), np.uint8)
    for bit, rgb in _LABEL_RGB:
        out[(a & int(bit)) > 0] = rgb
    return out


def save_shot(path: Path, frame: VisionFrame, fr: Frame, title: str) -> None:
    """Camera image and label A side by side at label A size ×2, truth (green), detections
    (magenta), rejected candidates (orange, with the check)."""
    h, w2 = frame.yuyv.shape
    rgb = cv2.cvtColor(frame.yuyv.reshape(h, w2 // 2, 2), cv2.COLOR_YUV2RGB_YUYV)
    wa, ha = frame.size_a
    k = 2 if wa >= 320 else 4  # label A pixels -> picture pixels
    cam = cv2.resize(rgb, (wa * k, ha * k), interpolation=cv2.INTER_AREA)
    lab = cv2.resize(_label_rgb(frame.label_a), (wa * k, ha * k), interpolation=cv2.INTER_NEAREST)
    t = fr.truth
    green, magenta, orange = (0, 255, 0), (255, 0, 255), (255, 150, 0)
    for img in (cam, lab):
        bx, by = t.ball_px_a
        if np.isfinite(bx):
            rad = max(3, int(k * 0.5 * frame.transform.focal_px(SCALE_A) * 0.065 / max(t.ball_r, 0.05)))
            cv2.circle(img, (int(bx * k), int(by * k)), rad, green, 1)
        for nx, ny, _, r, frac, vis, (mx, my) in t.posts:
            if np.isfinite(mx) and -50 < mx < wa + 50:
                cv2.drawMarker(img, (int(mx * k), int(my * k)), green, cv2.MARKER_CROSS, 12, 1)
        if fr.ball is not None and fr.ball.detect:
            cx, cy = fr.ball.centroid
            cv2.circle(img, (int(cx * k), int(cy * k)), max(3, int(k * fr.ball.axisMajor / 2)), magenta, 2)
        if fr.goal is not None and fr.goal.detect:
            for box in (fr.goal.postBoundingBox1, fr.goal.postBoundingBox2):
                if box[1] > box[0]:
                    cv2.rectangle(img, (int(box[0] * k), int(box[2] * k)), (int(box[1] * k), int(box[3] * k)), magenta, 2)
        for p in (fr.ball, fr.goal):
            for rej in [r for r in getattr(p, "rejected", []) if (r.box[2] - r.box[0]) < 0.9 * wa][:6]:
                x0, y0, x1, y1 = rej.box
                cv2.rectangle(img, (int(x0 * k), int(y0 * k)), (int((x1 + 1) * k), int((y1 + 1) * k)), orange, 1)
                cv2.putText(img, rej.text()[:40], (int(x0 * k), max(10, int(y0 * k) - 3)), cv2.FONT_HERSHEY_SIMPLEX,
                            0.35, orange, 1, cv2.LINE_AA)
    pic = np.concatenate([cam, lab], axis=1)
    bar = np.zeros((36, pic.shape[1], 3), np.uint8)
    for i, text in enumerate(title.split("\n")[:2]):
        cv2.putText(bar, text, (4, 14 + 16 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(np.concatenate([bar, pic], axis=0), cv2.COLOR_RGB2BGR))


# ============================================================== the run
def _wait_for_stance(world, software) -> None:
    """Step until the observer's motion state machine stands (bounded; ends early on a fault)."""
    for _ in range(round(STANCE_TIMEOUT_S / 0.01)):
        sw = software[OBSERVER]
        if not software.running(OBSERVER) or (sw.motion.state == "stance" and not sw.motion.player.playing):
            return
        world.step(1)


def _place(world, pl: Placement, previous: set[str]) -> set[str]:
    x, y, heading = pl.observer
    world.place_robot(OBSERVER, x, y, heading, joints_deg={"HeadYaw": pl.head_deg[0], "HeadPitch": pl.head_deg[1]})
    for rid, (ox, oy, oh) in pl.others.items():
        world.place_robot(rid, ox, oy, oh)
    for k, rid in enumerate(sorted(previous - set(pl.others))):
        world.place_robot(rid, FAR_XY_M[0] + 1.5 * world.robot_ids.index(rid), FAR_XY_M[1], 0.0)
    world.move_ball(*pl.ball)
    world.step(SETTLE_TICKS)
    return set(pl.others)


def _percentile(v, q) -> float:
    return float(np.percentile(v, q)) if len(v) else float("nan")


def run(scenes: int = 200, seed: int = 0, shots: str = "", rejections: bool = False) -> str:
    """Vision on `scenes` seeded random scenes (seeds `seed` .. `seed + scenes - 1`, all < 10000):
    time per frame of labelling and detection on both cameras, ball/post/line/corner/spot quality
    against ground truth, and the oracle noise model fitted from it. `shots`: a directory for
    annotated pictures of the first failures. `rejections`: also time the detectors with the
    recording of rejected candidates switched off (`frame.check` recording nothing), CPU time."""
    if scenes < 1:
        raise ValueError(f"--scenes must be at least 1, got {scenes}")
    if seed < 0 or seed + scenes > MAX_SEED:
        raise ValueError(f"benchmark scene seeds must lie in 0..{MAX_SEED - 1} (colortable training uses "
                         f">= {MAX_SEED}); --seed {seed} --scenes {scenes} reaches {seed + scenes - 1}")
    t_start = time.monotonic()
    lut = default_colortable()
    print(f"vision colortable: {getattr(lut, 'source', '') or type(lut).__name__}")
    detectors = [(name, _detector(f"runtime.vision.detect_{name}", f"detect_{name}", f"load_{name}_params"))
                 for name in ("ball", "goal", "lines", "spot")]
    shot_dir = Path(shots) if shots else None
    shot_counts: dict[str, int] = {}
    frames: list[Frame] = []
    frames_kept: list[VisionFrame] = []  # labelled frames for `rejections`
    oracle_params = load_oracle_params()
    base = load_scene("default")
    for g0 in range(seed, seed + scenes, SCENES_PER_WORLD):
        scene = base.model_copy(deep=True)
        scene.lighting = scene_lighting(g0)
        scene.scene.seed = g0
        with bench_world(scene) as world, install_software(world, robots=[OBSERVER]) as software:
            _wait_for_stance(world, software)
            truth_maker = TruthMaker(world)
            cfg = world.field
            robot = world.robots[OBSERVER]
            in_play: set[str] = set(world.robot_ids) - {OBSERVER}
            for s in range(g0, min(g0 + SCENES_PER_WORLD, seed + scenes)):
                pl = scene_placement(s, world.robot_ids, cfg.field.length_m / 2, cfg.field.width_m / 2,
                                     post_centre_x(cfg))
                in_play = _place(world, pl, in_play)
                for cam in CAMERAS:
                    yuyv = robot.image_yuyv(cam)
                    ht = HeadTransform.measure(robot, robot, cam)
                    t0 = time.perf_counter()
                    vf = VisionFrame.make(cam, world.time_s, yuyv, lut, ht)
                    t1 = time.perf_counter()
                    out, each_ms = {}, {}
                    for name, (fn, params) in detectors:
                        ta = time.perf_counter()
                        out[name] = fn(vf, params)
                        each_ms[name] = 1000 * (time.perf_counter() - ta)
                    t2 = time.perf_counter()
                    geoms = truth_maker.geoms(cam)
                    truth = truth_maker.truth(cam, geoms)
                    fr = Frame(s, cam, scene.lighting.intensity, truth, 1000 * (t1 - t0), 1000 * (t2 - t1),
                               out.get("ball"), out.get("goal"), out.get("lines"), out.get("spot"))
                    fr.line_ok = _lines_ok(fr, truth_maker)
                    fr.detector_ms = each_ms
                    fr.what = _what_is_there(fr, geoms, truth_maker)
                    frames.append(fr)
                    if rejections:
                        frames_kept.append(vf)
                    if shot_dir is not None:
                        _maybe_shot(shot_dir, shot_counts, vf, fr, scene.lighting)
        print(f"vision scenes {g0}..{min(g0 + SCENES_PER_WORLD, seed + scenes) - 1}: lighting "
              f"{scene.lighting.intensity:.2f} tint {tuple(round(c, 2) for c in scene.lighting.tint_rgb)}  "
              f"[{time.monotonic() - t_start:.0f} s wall so far]")
    if rejections:
        rejection_cost(frames_kept, detectors)
    summary = report(frames, oracle_params)
    print(f"vision bench: {len(frames)} frames of {scenes} scenes, {time.monotonic() - t_start:.0f} s wall")
    return summary


def rejection_cost(frames: list[VisionFrame], detectors, repeats: int = 7) -> None:
    """Print the detectors' CPU time per frame (time.process_time, median of `repeats` passes over
    `frames`) with rejected candidates recorded as shipped and with `check` recording nothing."""
    import runtime.vision.frame as frame_mod

    shipped = frame_mod.check

    def silent(rejected, detector, name, value, need, limit, box):  # the same test, nothing kept
        value = float(value)
        ok = limit[0] <= value <= limit[1] if need == "in" else frame_mod._OPS[need](value, limit)
        return bool(ok) and not math.isnan(value)

    modules = [importlib.import_module(f"runtime.vision.detect_{n}") for n, _ in detectors]
    per = {"recorded": [], "off": []}
    kept = 0
    try:
        for _ in range(repeats):
            for mode, fn in (("recorded", shipped), ("off", silent)):
                for m in modules:
                    m.check = fn
                t0 = time.process_time()
                n = 0
                for vf in frames:
                    for _name, (det, params) in detectors:
                        out = det(vf, params)
                        n += len(getattr(out, "rejected", ()))
                per[mode].append((time.process_time() - t0) / max(1, len(frames)))
                if mode == "recorded":
                    kept = n
    finally:
        for m in modules:
            m.check = shipped
    on, off = (1000 * float(np.median(per[k])) for k in ("recorded", "off"))
    print(f"vision rejection recording: detection {on:.3f} ms/frame recorded, {off:.3f} ms/frame off "
          f"(CPU, median of {repeats} passes over {len(frames)} frames; {kept / max(1, len(frames)):.1f} "
          f"rejections recorded per frame): {on - off:+.3f} ms ({100 * (on - off) / off:+.1f} %)")


def _lines_ok(fr: Frame, tm: TruthMaker) -> list[bool]:
    """Per detected line: both ends and the middle on a field line (max(0.15 m, 10 %))."""
    lines = getattr(fr.lines, "lines", None) or []
    out = []
    for ln in lines:
        a, b = np.array(ln.v1[:2], float), np.array(ln.v2[:2], float)
        pts = np.stack([a, b, (a + b) / 2])
        tol = np.maximum(0.15, 0.1 * np.hypot(pts[:, 0], pts[:, 1]))
        out.append(tm.on_lines(pts, tol))
    return out


def _geom_kind(name: str) -> str:
    if name == "carpet":
        return "field"
    if name.startswith("line_"):
        return "line"
    if name == "ball":
        return "ball"
    if name.startswith("goal_"):
        part = name.split("_x_", 1)[1] if "_x_" in name else name
        return "goal " + ("post" if part.startswith("post") else "crossbar" if part.startswith("crossbar")
                          else "net" if part.startswith("net") else "frame")
    if "/" in name:
        return "robot"
    return name or "hall"


def _what_is_there(fr: Frame, geoms: np.ndarray, tm: "TruthMaker") -> dict[str, str]:
    """For each detection, the object most of whose pixels lie in its box (label A boxes to image
    pixels; the field carpet only if nothing else is there): what a false detection really saw."""
    m = tm.world.model
    out = {}
    boxes = {}
    if fr.ball is not None and fr.ball.detect:
        cx, cy = fr.ball.centroid
        half = max(1.0, fr.ball.axisMajor / 2)
        boxes["ball"] = (cx - half, cx + half, cy - half, cy + half)
    if fr.goal is not None and fr.goal.detect:
        boxes["post1"] = tuple(fr.goal.postBoundingBox1)
        if int(fr.goal.type) == GOAL_BOTH:
            boxes["post2"] = tuple(fr.goal.postBoundingBox2)
    h, w = geoms.shape
    for key, (x0, x1, y0, y1) in boxes.items():
        c0, c1 = max(0, int(x0 * SCALE_A)), min(w, int(math.ceil((x1 + 1) * SCALE_A)))
        r0, r1 = max(0, int(y0 * SCALE_A)), min(h, int(math.ceil((y1 + 1) * SCALE_A)))
        ids = geoms[r0:r1, c0:c1].ravel()
        if ids.size == 0:
            out[key] = "outside the image"
            continue
        kinds: dict[str, int] = {}
        for g, n in zip(*np.unique(ids, return_counts=True)):
            k = _geom_kind(m.geom(int(g)).name if g >= 0 else "")
            kinds[k] = kinds.get(k, 0) + int(n)
        others = {k: n for k, n in kinds.items() if k != "field"}
        out[key] = max(others, key=others.get) if others else "field"
    return out


# ---------------------------------------------------------------- evaluation
def _ball_detected(fr: Frame):
    b = fr.ball
    return (float(b.v[0]), float(b.v[1])) if b is not None and b.detect else None


def _posts_detected(fr: Frame):
    """[(type, k, (x, y))] of the goal percept's posts (k = 1 for v1, 2 for v2)."""
    g = fr.goal
    if g is None or not g.detect:
        return []
    out = [(int(g.type), 1, (float(g.v1[0]), float(g.v1[1])))]
    if int(g.type) == GOAL_BOTH:
        out.append((int(g.type), 2, (float(g.v2[0]), float(g.v2[1]))))
    return out


def _nearest_post(truth: Truth, xy):
    return min(truth.posts, key=lambda p: math.hypot(p[2][0] - xy[0], p[2][1] - xy[1]))


def _left_side(truth: Truth, goal: str) -> str:
    """Which post ('pos'/'neg' y) of `goal` the robot sees on the left (larger bearing)."""
    a, b = [p for p in truth.posts if p[0] == goal]
    da = math.atan2(a[2][1], a[2][0]) - math.atan2(b[2][1], b[2][0])
    return a[1] if (da + math.pi) % (2 * math.pi) - math.pi > 0 else b[1]


def _why_missed(fr: Frame, what: str) -> str:
    """The check that rejected the candidate at the true object (label A), else 'no candidate'."""
    p = fr.ball if what == "ball" else fr.goal
    if what == "ball":
        targets = [fr.truth.ball_px_a]
    else:
        targets = [p_[6] for p_ in fr.truth.posts if p_[5]]
    for rej in getattr(p, "rejected", []):
        x0, y0, x1, y1 = rej.box
        for tx, ty in targets:
            if x0 - 3 <= tx <= x1 + 3 and (what != "ball" or y0 - 3 <= ty <= y1 + 3):
                return rej.check
    if what == "ball" and p is not None and p.detect:
        bx, by = p.centroid
        if any(abs(bx - tx) <= max(2.0, p.axisMajor) and abs(by - ty) <= max(2.0, p.axisMajor) for tx, ty in targets):
            return "detected there, position off"
        return "another candidate won"
    if what != "ball" and p is not None and p.detect:
        boxes = [p.postBoundingBox1] + ([p.postBoundingBox2] if int(p.type) == GOAL_BOTH else [])
        if any(b[0] - 2 <= tx <= b[1] + 2 for b in boxes for tx, _ in targets):
            return "detected there, position off"
    return "no candidate"


def _maybe_shot(shot_dir: Path, counts: dict, vf: VisionFrame, fr: Frame, lighting) -> None:
    t = fr.truth
    det = _ball_detected(fr)
    kinds = []
    if t.ball_visible and (det is None or not matches(det, t.ball_xy)):
        kinds.append(("ball_miss", f"ball missed: r {t.ball_r:.2f} m, {100 * t.ball_fraction:.0f}% shown; "
                                   f"{_why_missed(fr, 'ball')}"))
    if det is not None and not matches(det, t.ball_xy):
        kinds.append(("ball_false", f"false ball at ({det[0]:.2f}, {det[1]:.2f}) m: {fr.what.get('ball', '?')} there; "
                                    f"true r {t.ball_r:.2f} m"))
    for p in t.posts:
        if p[5] and not any(matches(xy, p[2]) for _, _, xy in _posts_detected(fr)):
            kinds.append(("post_miss", f"post {p[0]}x {p[1]}y missed: r {p[3]:.2f} m, {100 * p[4]:.0f}% shown; "
                                       f"{_why_missed(fr, 'goal')}"))
            break
    for (kind_, k, xy), key in zip(_posts_detected(fr), ("post1", "post2")):
        if not matches(xy, _nearest_post(t, xy)[2]):
            near = _nearest_post(t, xy)[2]
            kinds.append(("post_false", f"false post (type {kind_}) at ({xy[0]:.2f}, {xy[1]:.2f}) m: "
                                        f"{fr.what.get(key, '?')} there; nearest post ({near[0]:.2f}, {near[1]:.2f}) m"))
            break
    for kind, text in kinds:
        if counts.get(kind, 0) < SHOTS_PER_KIND:
            counts[kind] = counts.get(kind, 0) + 1
            title = (f"scene {fr.scene_seed} {fr.camera} light {lighting.intensity:.2f} "
                     f"tint {tuple(round(c, 2) for c in lighting.tint_rgb)}\n{text}")
            save_shot(shot_dir / f"{kind}_{counts[kind]}_scene{fr.scene_seed}_{fr.camera}.png", vf, fr, title)


def report(frames: list[Frame], oracle_params: OracleParams) -> str:
    """Print every figure (with PASS/FAIL against its bar) and the oracle fit; the summary line."""
    fig = {}
    for cam in CAMERAS:
        fs = [f for f in frames if f.camera == cam]
        lab, det = [f.label_ms for f in fs], [f.detect_ms for f in fs]
        tot = [a + b for a, b in zip(lab, det)]
        print(f"vision time {cam:6s} ({len(fs)} frames): label A+B median {np.median(lab):.2f} ms p95 "
              f"{_percentile(lab, 95):.2f}; detection median {np.median(det):.2f} ms p95 {_percentile(det, 95):.2f}; "
              f"total median {np.median(tot):.2f} ms p95 {_percentile(tot, 95):.2f}")
        fig[f"{cam}_ms"] = float(np.median(tot))
        names = list(fs[0].detector_ms) if fs else []
        print(f"vision time {cam:6s} per detector: " + ", ".join(
            f"{n} median {np.median([f.detector_ms[n] for f in fs]):.2f} ms p95 "
            f"{_percentile([f.detector_ms[n] for f in fs], 95):.2f}" for n in names))

    # ---- ball
    oracle_range = oracle_params.ball.max_range_m
    ball = KindStats()
    vis = hit = dets = right = 0
    dist_pct, bear = [], []
    why: dict[str, int] = {}
    false_where: dict[str, int] = {}
    by_bin: dict[str, list[int]] = {}
    for f in frames:
        t = f.truth
        det = _ball_detected(f)
        ok = det is not None and matches(det, t.ball_xy)
        seen_any = t.ball_fraction >= VISIBLE_FRACTION and t.ball_r <= oracle_range
        if det is not None:
            dets += 1
            right += ok
            if not ok:
                key = f"{f.camera}: {f.what.get('ball', '?')}"
                false_where[key] = false_where.get(key, 0) + 1
        if seen_any:
            b = f"{int(t.ball_r)}-{int(t.ball_r) + 1}" if t.ball_r < 4 else "4-6" if t.ball_r < 6 else "6+"
            cell = by_bin.setdefault(f"{f.camera} {b} m", [0, 0])
            cell[0] += ok
            cell[1] += 1
        if t.ball_visible:
            vis += 1
            hit += ok
            if ok:
                r_det = math.hypot(*det)
                dist_pct.append(100 * abs(r_det - t.ball_r) / t.ball_r)
                bear.append(bearing_error_deg(det, t.ball_xy))
            else:
                w = _why_missed(f, "ball")
                why[w] = why.get(w, 0) + 1
        if seen_any:
            ball.r_seen.append(t.ball_r)
            ball.missed.append(0 if ok else 1)
            if ok:
                ball.r_hit.append(t.ball_r)
                ball.range_err.append(math.hypot(*det) - t.ball_r)
                d = math.atan2(det[1], det[0]) - math.atan2(t.ball_xy[1], t.ball_xy[0])
                ball.bearing_err.append(math.degrees((d + math.pi) % (2 * math.pi) - math.pi))
        elif t.ball_fraction == 0.0:
            ball.empty_frames += 1
            ball.false_frames += det is not None and not ok
    fig["ball_recall"] = ratio(hit, vis)
    fig["ball_precision"] = ratio(right, dets)
    fig["ball_dist_err_pct"] = float(np.median(dist_pct)) if dist_pct else float("nan")
    fig["ball_bearing_err_deg"] = float(np.median(bear)) if bear else float("nan")
    print(figure_line("ball_recall", fig["ball_recall"], f"{hit}/{vis} visible balls <= {MAX_RANGE_M:g} m detected"))
    print(figure_line("ball_precision", fig["ball_precision"], f"{right}/{dets} detections right; false ones show: "
                      + (", ".join(f"{k} {v}" for k, v in sorted(false_where.items())) or "none")))
    print(figure_line("ball_dist_err_pct", fig["ball_dist_err_pct"],
                      f"median of {len(dist_pct)}; p90 {_fmt(_percentile(dist_pct, 90))}"))
    print(figure_line("ball_bearing_err_deg", fig["ball_bearing_err_deg"],
                      f"median of {len(bear)}; p90 {_fmt(_percentile(bear, 90))}"))
    print("vision ball recall by camera and distance (half shown, any range): " + ", ".join(
        f"{k} {v[0]}/{v[1]}" for k, v in sorted(by_bin.items())))
    print("vision ball misses by reason: " + (", ".join(f"{k} {v}" for k, v in sorted(why.items(), key=lambda kv: -kv[1]))
                                             or "none"))
    light_bins: dict[str, list[int]] = {}
    for f in frames:
        if f.truth.ball_visible:
            det = _ball_detected(f)
            key = "dim <0.8" if f.lighting < 0.8 else "bright >1.2" if f.lighting > 1.2 else "normal"
            cell = light_bins.setdefault(key, [0, 0])
            cell[0] += det is not None and matches(det, f.truth.ball_xy)
            cell[1] += 1
    print("vision ball recall by lighting intensity: " + ", ".join(f"{k} {v[0]}/{v[1]}" for k, v in sorted(light_bins.items())))

    # ---- posts
    post = KindStats()
    pvis = phit = pdets = pright = typed = typed_ok = unknown = 0
    pwhy: dict[str, int] = {}
    prange: dict[str, list[int]] = {}
    pfalse: dict[str, int] = {}
    for f in frames:
        t = f.truth
        found = _posts_detected(f)
        matched_true = set()
        for kind, k, xy in found:
            pdets += 1
            p = _nearest_post(t, xy)
            ok = matches(xy, p[2])
            pright += ok
            if not ok:
                there = f.what.get(f'post{k}', '?')
                there = "a real post, position off" if there == "goal post" else there
                key = f"{f.camera}: {there}"
                pfalse[key] = pfalse.get(key, 0) + 1
            if ok:
                matched_true.add((p[0], p[1]))
                left = _left_side(t, p[0])
                if kind in (GOAL_LEFT, GOAL_RIGHT):
                    typed += 1
                    typed_ok += (p[1] == left) == (kind == GOAL_LEFT)
                elif kind == GOAL_BOTH and k == 1:
                    typed += 1
                    typed_ok += p[1] == left
                elif kind == 0:
                    unknown += 1
        any_visible = False
        for nx, ny, xy, r, frac, is_vis, _ in t.posts:
            seen_any = frac >= VISIBLE_FRACTION and r <= oracle_params.goal.max_range_m
            any_visible |= frac > 0
            ok = (nx, ny) in matched_true
            if seen_any:
                b = f"{min(int(r // 2) * 2, 8)}-{min(int(r // 2) * 2, 8) + 2} m" if r < 10 else "10+ m"
                cell = prange.setdefault(b, [0, 0])
                cell[0] += ok
                cell[1] += 1
                post.r_seen.append(r)
                post.missed.append(0 if ok else 1)
                if ok:
                    xy_det = next(d for _, _, d in found if matches(d, xy))
                    post.r_hit.append(r)
                    post.range_err.append(math.hypot(*xy_det) - r)
                    d = math.atan2(xy_det[1], xy_det[0]) - math.atan2(xy[1], xy[0])
                    post.bearing_err.append(math.degrees((d + math.pi) % (2 * math.pi) - math.pi))
            if is_vis:
                pvis += 1
                phit += ok
                if not ok:
                    w = _why_missed(f, "goal")
                    pwhy[w] = pwhy.get(w, 0) + 1
        if not any_visible:
            post.empty_frames += 1
            post.false_frames += any(not matches(xy, _nearest_post(t, xy)[2]) for _, _, xy in found)
    fig["post_recall"] = ratio(phit, pvis)
    fig["post_precision"] = ratio(pright, pdets)
    fig["post_type_acc"] = ratio(typed_ok, typed)
    print(figure_line("post_recall", fig["post_recall"], f"{phit}/{pvis} visible posts <= {MAX_RANGE_M:g} m detected"))
    print(figure_line("post_precision", fig["post_precision"], f"{pright}/{pdets} detected posts right; false ones "
                      "show: " + (", ".join(f"{k} {v}" for k, v in sorted(pfalse.items(), key=lambda kv: -kv[1])) or "none")))
    print(figure_line("post_type_acc", fig["post_type_acc"],
                      f"{typed_ok}/{typed} typed posts right; {unknown} right posts typed unknown"))
    print("vision post recall by distance (half shown, any range): " + ", ".join(
        f"{k} {v[0]}/{v[1]}" for k, v in sorted(prange.items(), key=lambda kv: float(kv[0].split('-')[0].rstrip('+ m'))))
        + "; misses <= 4 m by reason: " + (", ".join(f"{k} {v}" for k, v in sorted(pwhy.items(), key=lambda kv: -kv[1]))
                                           or "none"))

    # ---- lines, corners, spot
    corner = KindStats()
    lf = [f for f in frames if f.truth.lines_in_view]
    lhit = sum(any(f.line_ok) for f in lf)
    ldet = sum(len(f.line_ok) for f in frames)
    lright = sum(sum(f.line_ok) for f in frames)
    fig["line_rate"] = ratio(lhit, len(lf))
    fig["line_precision"] = ratio(lright, ldet)
    print(figure_line("line_rate", fig["line_rate"], f"{lhit}/{len(lf)} frames with a field line in view "
                      f"found one; {lright}/{ldet} detected lines on a field line"))
    cvis = chit = cdet = cright = ctype = 0
    for f in frames:
        t = f.truth
        c = getattr(f.lines, "corner", None)
        detected = c is not None and c.detect
        ok = False
        if detected:
            cdet += 1
            xy = (float(c.v[0]), float(c.v[1]))
            near = [tc for tc in t.corners_all if matches(xy, tc[1], 0.3, 0.15)]
            ok = bool(near)
            cright += ok
            ctype += ok and int(c.type) == near[0][0]
        if t.corners:
            cvis += 1
            hit_c = detected and any(matches((float(c.v[0]), float(c.v[1])), tc[2], 0.3, 0.15) for tc in t.corners)
            chit += hit_c
            nearest = min(t.corners, key=lambda tc: tc[3])
            corner.r_seen.append(nearest[3])
            corner.missed.append(0 if hit_c else 1)
            if hit_c:
                xy = (float(c.v[0]), float(c.v[1]))
                tc = min(t.corners, key=lambda tc: math.hypot(xy[0] - tc[2][0], xy[1] - tc[2][1]))
                corner.r_hit.append(tc[3])
                corner.range_err.append(math.hypot(*xy) - tc[3])
                d = math.atan2(xy[1], xy[0]) - math.atan2(tc[2][1], tc[2][0])
                corner.bearing_err.append(math.degrees((d + math.pi) % (2 * math.pi) - math.pi))
        else:
            corner.empty_frames += 1
            corner.false_frames += detected and not ok
    fig["corner_recall"] = ratio(chit, cvis)
    print(figure_line("corner_recall", fig["corner_recall"], f"{chit}/{cvis} frames with a corner in view "
                      f"<= {MAX_RANGE_M:g} m found one"))
    fig["corner_precision"] = ratio(cright, cdet)
    print(figure_line("corner_precision", fig["corner_precision"], f"{cright}/{cdet} detected corners at a field "
                      f"corner; type right {ctype}/{cright}"))
    svis = shit = sdet = sright = 0
    for f in frames:
        s = f.spot
        det = (float(s.v[0]), float(s.v[1])) if s is not None and s.detect else None
        if det is not None:
            sdet += 1
            sright += any(matches(det, xy, 0.3, 0.15) for xy in f.truth.spot_all)
        for xy, r in f.truth.spots:
            svis += 1
            shit += det is not None and matches(det, xy, 0.3, 0.15)
    fig["spot_rate"] = ratio(shit, svis)
    fig["spot_precision"] = ratio(sright, sdet)
    print(figure_line("spot_rate", fig["spot_rate"], f"{shit}/{svis} penalty spots in view found; "
                      f"{sright}/{sdet} detections at a spot"))
    for name in ("top_ms", "bottom_ms"):
        print(figure_line(name, fig[name], "median, label A+B and detection"))

    # ---- oracle fit
    fits = {"ball": fitted_noise(ball, oracle_params.ball), "goal": fitted_noise(post, oracle_params.goal)}
    fits["corner"] = fitted_noise(corner, oracle_params.corner)
    print(f"vision oracle noise model fitted from {len(ball.r_hit)} ball and {len(post.r_hit)} post detections"
          + f", {len(corner.r_hit)} corners"
          + f"; mean range error ball {_fmt(float(np.mean(ball.range_err)) if ball.range_err else float('nan'))} m"
          + " (the oracle has no bias term). Paste into configs/vision/oracle.toml:")
    print(oracle_toml(fits, oracle_params))

    keys = ["top_ms", "bottom_ms", "ball_recall", "ball_precision", "ball_dist_err_pct", "ball_bearing_err_deg",
            "post_recall", "post_precision", "post_type_acc", "corner_recall", "line_rate", "spot_rate",
            # additive: a detector that fires everywhere must look worse too
            "corner_precision", "line_precision", "spot_precision"]
    return "vision " + " ".join(f"{k}={_fmt(fig[k]) if k in fig else 'na'}" for k in keys)


if __name__ == "__main__":
    print(run())
