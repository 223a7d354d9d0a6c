"""The ball: orange blobs of the label images through UPenn's checks (reference §9, detectBall.lua's
NaoV4 thresholds; the paper's §3 and §3.2.2), our own code.

    p = load_ball_params()                     # configs/vision/ball.toml
    ball = detect_ball(frame, p)               # frame: runtime.vision.frame.VisionFrame
    ball.detect, ball.v, ball.r                # vcm.ball fields; ball.rejected: why the others failed

Steps
-----
1. Colour count: label A must hold >= `min_color` orange pixels.
2. Candidates: the 8-connected orange regions of label B (cv2.connectedComponentsWithStats), the
   `max_blobs` largest; each one's box goes back to label A, where its orange pixels give area,
   centroid and axes (runtime.vision.blobs.stats_a).
3. Per candidate, in this order (the first failing check is recorded, `Rejection.check` is its name):
   "area" >= min_area; "fill rate" (orange pixels / their bounding box) >= min_fill_rate;
   "distance agreement" (distance from the blob's size / distance from projecting its centre onto
   the plane z = ball radius, both on the ground); "height" (the size-based centre's z above the
   ground) <= max_height_m; "ground" (green or white below the ball; above it when the ball is cut
   off at the bottom edge, the paper's "field opposite the part cut off"). The first candidate
   that passes every check is the ball.
4. Position: the centre projected onto the plane z = radius (HeadTransform.project). Far balls
   are placed by their pixel row, which is 1/4 to 1/20 of a pixel's worth of distance error
   where the size is several pixels' worth; the size-based distance only checks it.

Resolution: every pixel threshold is UPenn's value for label A of a 640×480 image (320×240) and is
scaled by s = (label A width) / 320: lengths by s, areas (pixel counts) by s². So the top camera
(label A 320×240) uses the values as they are and the bottom camera (our 320×240 image, label A
160×120) uses half the lengths and a quarter of the counts.

Cut-off balls: where the blob touches an image edge, the centroid of what is visible is not the
ball's centre. Along an axis cut at one edge, the centre is put half a diameter in from the blob's
far side; the diameter comes from the uncut axis (the largest of √(4A/π), the major axis and the
uncut extent).

Size-based distance off the optical axis: a sphere at angle θ from the axis images as an ellipse
whose axis across the radial direction is f·D/depth and along it f·D/(depth·cos θ) (depth along
the optical axis); √(4A/π) is f·D/(depth·√cos θ). So each diameter estimate is brought back to
the axis (× cos θ or × √cos θ) before depth = f·D/diameter, and the range along the ray is
depth / cos θ. Without this a ball in an image corner (θ ≈ 37°) would seem 25 % nearer.

UPenn's inclined projection plane (the plane tilted 10° beyond 0.5 m, for a body tilt their walk
commanded but did not measure) is not used: our HeadTransform takes the torso tilt from the IMU,
so the plane z = radius is the ball's. UPenn's ground check runs only with the head pitched up
past 10° (`th_headAngle` −10°); ours runs at every pitch (`ground_check`), as nothing but the
carpet or a line lies below a ball on the field in the image.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import Field

from runtime.config import Strict, load_config
from runtime.vision.blobs import count_in_box, regions_b, stats_a
from runtime.vision.frame import SCALE_A, SCALE_B, Rejection, VisionFrame, check
from runtime.vision.labels import FIELD, ORANGE, WHITE

DEFAULT_BALL_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "vision" / "ball.toml"
UPENN_WIDTH_A = 320  # label A width of UPenn's 640×480 images: the resolution the thresholds are for
DETECTOR = "ball"


def _f(desc: str, unit: str = "", **kw):
    return Field(..., description=desc, json_schema_extra={"unit": unit}, **kw)


class BallParams(Strict):
    """configs/vision/ball.toml. Pixel values are for label A 320×240 (UPenn's 640×480) and are
    scaled with the frame's label A width: lengths × s, pixel counts × s² (s = width / 320)."""

    diameter_m: float = _f("ball diameter (SPL 2013 street-hockey ball 0.065; UPenn diameter)", "m", gt=0.0, le=0.5)
    min_color: float = _f("orange label A pixels the whole frame needs (UPenn th_min_color 6; count: × s²)",
                          "px", ge=0.0)
    max_blobs: int = _f("largest orange label B regions checked (UPenn: 5)", "", ge=1, le=50)
    min_area: float = _f("orange label A pixels a candidate needs (UPenn th_min_area 6; count: × s²)", "px", ge=0.0)
    min_fill_rate: float = _f("orange pixels / their bounding box (a disc 0.785; UPenn th_min_fill_rate 0.35)",
                              "", ge=0.0, le=1.0)
    distance_ratio: tuple[float, float] = _f(
        "allowed range of (distance from the size) / (distance from projecting the centre onto the "
        "plane z = radius), both on the ground (ours: UPenn checks the size-based height only)", "")
    max_height_m: float = _f("highest centre above the ground, from the size-based position (UPenn th_height_max)",
                             "m", gt=0.0)
    ground_check: bool = _f("check for green or white below the ball (UPenn: only with the head pitched up past "
                            "10°, th_headAngle; ours at every pitch)")
    ground_box: tuple[float, float, float, float] = _f(
        "box below the ball: columns from centre + [0], to centre + [1], rows from the ball's bottom + [2] to "
        "bottom + [3] (UPenn th_ground_boundingbox {-30, 30, 0, 20}; lengths: × s)", "px")
    min_ground_green: float = _f("green pixels the box needs, or (UPenn th_min_green1 400; count: × s² × the "
                                 "fraction of the box inside the image)", "px", ge=0.0)
    min_ground_white: float = _f("white pixels it needs (UPenn th_min_green2 150; count: × s² × fraction inside)",
                                 "px", ge=0.0)
    min_box_inside: float = _f("fraction of the ground box that must be inside the image; less (a ball at the "
                               "bottom edge) and the box is put above the ball instead, and with less there too "
                               "the check is skipped", "", ge=0.0, le=1.0)
    dr_factor: float = _f("distance error given to the ball filter: dr = dr_factor · r (UPenn 0.25)", "", ge=0.0)
    da_deg: float = _f("bearing error given to the ball filter (UPenn 10°)", "deg", ge=0.0, le=180.0)


def load_ball_params(path: str | Path = DEFAULT_BALL_CONFIG) -> BallParams:
    return load_config(path, BallParams)


@dataclass
class BallPercept:
    """vcm.ball (reference §2.2): `v` (x, y, z, 1) of the ball's centre in the robot's ground frame,
    `r` its distance on the ground, `dr`, `da` (rad) its errors, `centroid` the centre in label A
    pixels, `axisMajor`/`axisMinor` the blob's axes in label A pixels."""

    detect: int = 0
    centroid: tuple[float, float] = (0.0, 0.0)
    v: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    r: float = 0.0
    dr: float = 0.0
    da: float = 0.0
    axisMajor: float = 0.0
    axisMinor: float = 0.0
    rejected: list[Rejection] = field(default_factory=list)

    def to_vcm(self) -> dict[str, object]:
        return {"detect": self.detect, "centroid": list(self.centroid), "v": list(self.v), "r": self.r,
                "dr": self.dr, "da": self.da, "axisMajor": self.axisMajor, "axisMinor": self.axisMinor}


def _centre(stats, shape, diameter: float) -> tuple[float, float]:
    """The ball's centre in label A: the centroid, or half a diameter in from the far side along
    an axis the image cuts at one edge."""
    h, w = shape
    x0, y0, x1, y1 = stats.box
    cx, cy = stats.cx, stats.cy
    cut_l, cut_r, cut_t, cut_b = x0 <= 0, x1 >= w - 1, y0 <= 0, y1 >= h - 1
    if cut_l != cut_r:
        cx = x1 + 0.5 - diameter / 2 if cut_l else x0 - 0.5 + diameter / 2
    if cut_t != cut_b:
        cy = y1 + 0.5 - diameter / 2 if cut_t else y0 - 0.5 + diameter / 2
    return cx, cy


def detect_ball(frame: VisionFrame, p: BallParams) -> BallPercept:
    out = BallPercept()
    rej = out.rejected
    a = frame.label_a
    h, w = a.shape
    s = w / UPENN_WIDTH_A
    s2 = s * s
    whole = (0, 0, w - 1, h - 1)
    if not check(rej, DETECTOR, "orange count", frame.counts.get(ORANGE, 0), ">=", p.min_color * s2, whole):
        return out
    t = frame.transform
    f = t.focal_px(SCALE_A)
    ox, oy = t.centre_px(SCALE_A)
    radius = p.diameter_m / 2
    cam = t.position_m
    for region in regions_b(frame.label_b, ORANGE)[:p.max_blobs]:
        st = stats_a(a, ORANGE, region.box_a(a.shape, SCALE_B))
        if st is None:  # label B and label A disagree (cannot happen with label B from this label A)
            continue
        box = st.box
        if not check(rej, DETECTOR, "area", st.area, ">=", p.min_area * s2, box):
            continue
        if not check(rej, DETECTOR, "fill rate", st.area / st.box_area, ">=", p.min_fill_rate, box):
            continue
        # diameter estimates, each brought back to the optical axis (module doc)
        x0, y0, x1, y1 = box
        d_area = math.sqrt(4 * st.area / math.pi)
        extents = []
        if x0 > 0 and x1 < w - 1:
            extents.append(x1 - x0 + 1)
        if y0 > 0 and y1 < h - 1:
            extents.append(y1 - y0 + 1)
        d_img = max([d_area, st.axis_major] + extents)
        cx, cy = _centre(st, a.shape, d_img)
        cos_t = f / math.sqrt(f * f + (cx - ox) ** 2 + (cy - oy) ** 2)
        d_axis = max([d_area * math.sqrt(cos_t), st.axis_major * cos_t] + [e * cos_t for e in extents])
        rng = f * p.diameter_m / d_axis / cos_t
        ray = t.rays(cx, cy, SCALE_A)
        v_scale = cam + rng * ray
        px, py = t.project(cx, cy, radius, SCALE_A)
        px, py = float(px), float(py)
        d_scale = math.hypot(v_scale[0], v_scale[1])
        d_proj = math.hypot(px, py) if math.isfinite(px) else math.nan
        # NaN (the centre's ray does not reach the ball's plane: above the horizon) fails the check
        if not check(rej, DETECTOR, "distance agreement", d_scale / d_proj if d_proj > 0 else math.nan, "in",
                     p.distance_ratio, box):
            continue
        if not check(rej, DETECTOR, "height", v_scale[2], "<=", p.max_height_m, box):
            continue
        if p.ground_check:
            rad_img = d_img / 2
            bx0, bx1, by0, by1 = (v * s for v in p.ground_box)
            below = (cx + bx0, cy + rad_img + by0, cx + bx1, cy + rad_img + by1)
            above = (cx + bx0, cy - rad_img - by1, cx + bx1, cy - rad_img - by0)
            full = (bx1 - bx0 + 1) * (by1 - by0 + 1)
            ground_box = None
            for gb in (below, above):
                green, inside = count_in_box(a, FIELD, gb)
                if inside >= p.min_box_inside * full:
                    ground_box = gb
                    break
            if ground_box is not None:
                white, _ = count_in_box(a, WHITE, ground_box)
                frac = inside / full
                need_g, need_w = p.min_ground_green * s2 * frac, p.min_ground_white * s2 * frac
                if green < need_g and white < need_w:
                    # neither: recorded as the green shortfall (the white one failed too)
                    check(rej, DETECTOR, "ground", green, ">=", need_g, box)
                    continue
        r = math.hypot(px, py)
        out.detect = 1
        out.centroid = (float(cx), float(cy))
        out.v = (px, py, radius, 1.0)
        out.r = r
        out.dr = p.dr_factor * r
        out.da = math.radians(p.da_deg)
        out.axisMajor = float(st.axis_major)
        out.axisMinor = float(st.axis_minor)
        return out
    return out
