"""Goal posts: yellow vertical blobs through UPenn's checks (reference §9, detectGoal.lua's NaoV4
thresholds), our own code. Both 2013 goals are yellow: the detector says left/right post, never
which goal (localisation decides).

    p = load_goal_params()                     # configs/vision/goal.toml
    goal = detect_goal(frame, p)
    goal.detect, goal.type, goal.v1, goal.v2   # vcm.goal; goal.rejected: why the others failed

Steps
-----
1. Colour count: label A must hold >= `min_color_count` yellow pixels.
2. Candidates: in each 8-connected yellow region of label B (largest first), the runs of
   adjacent columns whose yellow count is post-like: at least `post_min_height_b` (UPenn
   th_nPostB) and at least min(2 × the region's median column count, half its largest). A lone
   post is one run; a goal seen whole (posts and crossbar, one Π-shaped region whose median column
   is the crossbar's thickness) gives its two posts without the crossbar. The first `max_posts`
   candidates are checked.
3. Per candidate, the yellow of label A in its box narrowed to the post's own columns (the run
   of columns around the fullest with at least half its count) (runtime.vision.blobs.stats_a; lengths as a
   rectangle's sides, √(12λ)), checks in order (`Rejection.check` names the first that fails):
   "area" >= min_area; "orientation" (major axis from the image's horizontal) >= min_orientation;
   "fill extent" (area / (length · width)) >= min_fill_extent; "aspect ratio" (length / width)
   in aspect_ratio; "edge margin" (from the left/right image edge) >= edge_margin; "bad colour"
   (orange, cyan, robot blue and pink pixels / box) <= max_bad_color_ratio.
4. Position (the post's foot on the ground, z = 0): where the post's bottom is inside the image
   (not on the last rows), the bottom's pixel projected on the ground (label A row j samples
   camera row 2j: projected at j − 0.25). A bar whose foot is nearer than its width allows
   (the width-based distance with the width's ±1 px, / `foot_width_ratio`) is too thin for a post
   standing there and is dropped ("width at foot": the goal frame's 0.04 m uprights). The foot is
   not used (a robot hiding it: the visible bottom projects too far) if it is farther than
   `foot_width_ratio` beyond the width's range, or if the post's yellow reaches higher in the
   image than a whole post (crossbar top, `post_height_m` + `post_diameter_m`) standing at the
   foot would (`max_length_ratio` + 1 px); the position then comes from the post's width in
   pixels against `post_diameter_m`. A vertical cylinder at horizontal image angle φ is
   f·D/(d·cos²φ) pixels wide at horizontal distance d, hence d = f·D/(width·cos²φ). A post too
   thin for that ("width for distance" < `min_width_for_distance`, label A px at 320 wide) with
   no usable foot is dropped: one pixel more or less is ±50 % of its distance.
5. Two posts passing: "post separation" (centroid distance / the taller post's length, in
   `separation_ratio`) must hold, then type 3, v1 = the left post in the image, v2 = the right
   one. Otherwise the larger post alone: the crossbar is looked for in label A within ±5 post
   widths of the post's top; the mean column offset from the post of the columns there that are
   as thick as a crossbar (`crossbar_min_thickness_widths`), if > 0.6 width, types the post (crossbar to the right: the left post, 1; to the left: the right post, 2); else
   "unknown" (0), which needs area >= `min_area_unknown`. A single post is v1 (v2 stays 0, 0, 0, 1).

Resolution: pixel thresholds are UPenn's for label A of a 640×480 image (320×240), scaled by
s = (label A width) / 320: lengths × s, counts × s² (label B's `post_min_height_b` × s, at least 2).

UPenn's green check below the post is off on NaoV4 and not built.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import Field

from runtime.config import Strict, load_config
from runtime.vision.blobs import regions_b, stats_a
from runtime.vision.frame import SCALE_A, SCALE_B, Rejection, VisionFrame, check
from runtime.vision.labels import CYAN, ORANGE, PINK, ROBOT_BLUE, YELLOW

DEFAULT_GOAL_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "vision" / "goal.toml"
UPENN_WIDTH_A = 320
DETECTOR = "goal"
BAD_COLORS = ORANGE | CYAN | ROBOT_BLUE | PINK
UNKNOWN, LEFT, RIGHT, BOTH = 0, 1, 2, 3  # vcm.goal.type


def _f(desc: str, unit: str = "", **kw):
    return Field(..., description=desc, json_schema_extra={"unit": unit}, **kw)


class GoalParams(Strict):
    """configs/vision/goal.toml. Pixel values are for label A 320×240 (UPenn's 640×480), scaled with
    the frame's label A width: lengths × s, pixel counts × s² (s = width / 320)."""

    post_diameter_m: float = _f("post diameter (SPL 2013: 0.10)", "m", gt=0.0, le=1.0)
    post_height_m: float = _f("post height to the crossbar's underside (SPL 2013: 0.80)", "m", gt=0.0, le=3.0)
    min_color_count: float = _f("yellow label A pixels the frame needs (UPenn th_min_color_count 100; count: × s²)",
                                "px", ge=0.0)
    post_min_height_b: int = _f("vertical run of yellow label B pixels a post needs (UPenn th_nPostB 5; length: "
                                "× s, at least 2)", "px", ge=1, le=60)
    max_posts: int = _f("largest post candidates checked", "", ge=1, le=50)
    min_area: float = _f("yellow label A pixels per post (UPenn th_min_area 40; count: × s²)", "px", ge=0.0)
    min_orientation_deg: float = _f("post's major axis from the image's horizontal (UPenn th_min_orientation 60°)",
                                    "deg", ge=0.0, le=90.0)
    min_fill_extent: float = _f("area / (length · width) (UPenn th_min_fill_extent 0.75)", "", ge=0.0, le=1.0)
    aspect_ratio: tuple[float, float] = _f("allowed length / width (UPenn th_aspect_ratio {2.5, 15})", "")
    edge_margin: float = _f("least distance of the post from the left and right image edges (UPenn "
                            "th_edge_margin 5; length: × s)", "px", ge=0.0)
    max_bad_color_ratio: float = _f("orange, cyan, robot blue and pink pixels / the post's box (UPenn "
                                    "th_min_bad_color_ratio 0.1)", "", ge=0.0, le=1.0)
    separation_ratio: tuple[float, float] = _f(
        "allowed (distance between two posts' centroids) / (the taller post's length) (UPenn th_goal_separation "
        "{0.35, 2.0} for their 1.4 m wide goal, 1.75 face-on; the 2013 SPL goal is 1.6 m wide, 2.0 face-on, so "
        "ours goes to 2.5)", "")
    crossbar_search_widths: float = _f("crossbar searched within ± this many post widths of the post (UPenn 5)",
                                       "", gt=0.0)
    crossbar_min_offset_widths: float = _f("crossbar yellow's mean offset from the post, in post widths, that "
                                           "types the post left or right (UPenn 0.6)", "", ge=0.0)
    crossbar_min_thickness_widths: float = _f(
        "a column near the post's top counts as crossbar when this many post widths of it are yellow (ours: "
        "keeps the goal frame's 0.04 m bars, behind the post, out of the offset)", "", ge=0.0)
    min_area_unknown: float = _f("yellow label A pixels an untyped single post needs (UPenn "
                                 "th_min_area_unknown_post 200; count: × s²)", "px", ge=0.0)
    min_width_for_distance: float = _f("a post without a usable foot needs this width (label A px at 320 wide, "
                                       "scaled) for a distance from its width (ours)", "px", ge=0.0)
    foot_width_ratio: float = _f("the foot's projection is used while it is within this factor of the "
                                 "width-based distance (a hidden foot projects too far); a bar whose foot is "
                                 "nearer than the width's distance / this is too thin for a post there "
                                 "(\"width at foot\": the goal frame's uprights)", "", ge=1.0)
    max_length_ratio: float = _f("the foot's projection is used only while the post's yellow is at most this "
                                 "factor (+ 1 px) longer in the image than a whole post standing there (ours: a "
                                 "robot hiding the foot)", "", ge=1.0)


def load_goal_params(path: str | Path = DEFAULT_GOAL_CONFIG) -> GoalParams:
    return load_config(path, GoalParams)


Vec4 = tuple[float, float, float, float]
NO_V: Vec4 = (0.0, 0.0, 0.0, 1.0)


@dataclass
class GoalPercept:
    """vcm.goal (reference §2.2). `type`: 0 unknown single post, 1 left post, 2 right post, 3 both
    posts. `v1`, `v2`: the posts' feet (x, y, 0, 1) in the robot's ground frame (two posts: v1 the
    left one in the image). Pixel values in label A: `postBoundingBox` (x0, x1, y0, y1) as UPenn's,
    `postCentroid` (x, y), `postAxis` (length, width), `postOrientation` (rad from horizontal).
    `color` is the yellow label bit (both goals)."""

    detect: int = 0
    color: int = int(YELLOW)
    type: int = UNKNOWN
    v1: Vec4 = NO_V
    v2: Vec4 = NO_V
    postBoundingBox1: Vec4 = (0.0, 0.0, 0.0, 0.0)
    postBoundingBox2: Vec4 = (0.0, 0.0, 0.0, 0.0)
    postCentroid1: tuple[float, float] = (0.0, 0.0)
    postCentroid2: tuple[float, float] = (0.0, 0.0)
    postAxis1: tuple[float, float] = (0.0, 0.0)
    postAxis2: tuple[float, float] = (0.0, 0.0)
    postOrientation1: float = 0.0
    postOrientation2: float = 0.0
    rejected: list[Rejection] = field(default_factory=list)

    def to_vcm(self) -> dict[str, object]:
        out: dict[str, object] = {"detect": self.detect, "color": self.color, "type": self.type}
        for k in ("v1", "v2", "postBoundingBox1", "postBoundingBox2", "postCentroid1", "postCentroid2",
                  "postAxis1", "postAxis2"):
            out[k] = list(getattr(self, k))
        out["postOrientation1"], out["postOrientation2"] = self.postOrientation1, self.postOrientation2
        return out


@dataclass
class _Post:
    st: object  # StatsA
    v: Vec4

    def fill(self, percept: GoalPercept, k: int) -> None:
        x0, y0, x1, y1 = self.st.box
        setattr(percept, f"v{k}", self.v)
        setattr(percept, f"postBoundingBox{k}", (float(x0), float(x1), float(y0), float(y1)))
        setattr(percept, f"postCentroid{k}", (float(self.st.cx), float(self.st.cy)))
        setattr(percept, f"postAxis{k}", (float(self.st.length), float(self.st.width)))
        setattr(percept, f"postOrientation{k}", float(self.st.orientation_rad))


def _row(j: float) -> float:
    """Label A row j samples camera row 2j: in HeadTransform's label A coordinates (pixel centres
    of 2×2 blocks) that is j − 0.25."""
    return j - 0.25


def _width_distance(t, cx: float, cy: float, width: float, diameter: float) -> tuple[float, np.ndarray] | None:
    """(horizontal distance, the ray's horizontal unit direction) of a vertical post `width` label
    A px wide at the label A pixel (cx, cy) (module doc, step 4: d = f·D/(width·cos²φ)); None for a
    ray with no horizontal part. (Projecting the width through the pitched camera instead ranged the
    close posts still missed even farther: the measured width of those is short, not foreshortened.)"""
    f = t.focal_px(SCALE_A)
    ox, _ = t.centre_px(SCALE_A)
    phi = math.atan((cx - ox) / f)
    ray = t.rays(cx, _row(cy), SCALE_A)
    horiz = math.hypot(ray[0], ray[1])
    if horiz < 1e-6:
        return None
    b = np.array([ray[0] / horiz, ray[1] / horiz, 0.0])
    return f * diameter / (max(width, 1e-6) * math.cos(phi) ** 2), b


def _position(frame: VisionFrame, st, p: GoalParams, rej: list | None = None) -> Vec4 | None:
    """The post's foot on the ground (module doc, step 4); None if neither way gives one."""
    t = frame.transform
    a = frame.label_a
    h, _ = a.shape
    cam = t.position_m
    width = max(st.width, 1.0)
    ranged = _width_distance(t, st.cx, st.cy, width, p.post_diameter_m)
    if ranged is None:
        return None
    d_width, b = ranged
    w1 = d_width * width  # width of the post at 1 m
    # the width is known to a pixel: the range of distances it allows
    d_near, d_far = w1 / (width + 1.0), w1 / max(width - 1.0, 0.5)
    width_xy = (cam[0] + d_width * b[0], cam[1] + d_width * b[1])
    x0, y0, x1, y1 = st.box
    if y1 < h - 2:
        rows = a[max(y0, y1 - 2):y1 + 1, x0:x1 + 1] & YELLOW
        cols = np.nonzero(rows)[1]
        fx = x0 + float(cols.mean()) if cols.size else st.cx
        gx, gy = t.project(fx, _row(y1 + 0.5), 0.0, SCALE_A)
        gx, gy = float(gx), float(gy)
        if math.isfinite(gx):
            d_foot = math.hypot(gx - cam[0], gy - cam[1])
            # a bar thinner than a post standing at its foot: the goal frame's 0.04 m uprights
            if rej is not None and not check(rej, DETECTOR, "width at foot", d_foot, ">=",
                                             d_near / p.foot_width_ratio, st.box):
                return None
            if d_foot <= d_far * p.foot_width_ratio and _top_fits(t, st, gx, gy, p):
                return (gx, gy, 0.0, 1.0)
    s = a.shape[1] / UPENN_WIDTH_A
    if rej is not None and not check(rej, DETECTOR, "width for distance", st.width, ">=",
                                     p.min_width_for_distance * s, st.box):
        return None
    return (float(width_xy[0]), float(width_xy[1]), 0.0, 1.0)


def _top_fits(t, st, gx: float, gy: float, p: GoalParams) -> bool:
    """Whether the post's yellow, from its bottom row up, is no longer in the image than a whole
    post standing at the foot (gx, gy) (its top the crossbar's top: height + the bar, as thick as
    the post) would be, within `max_length_ratio`. A robot hiding the foot raises the visible
    bottom, which projects farther than the post stands; the yellow above it then reaches higher
    than a post that far could."""
    x0, y0, x1, y1 = st.box
    top = p.post_height_m + p.post_diameter_m
    _, top_row = t.pixel_of(gx, gy, top, SCALE_A)
    top_row = float(top_row)
    if not math.isfinite(top_row):
        return False
    bottom = _row(y1 + 0.5)
    expected = bottom - top_row
    seen = bottom - _row(y0 - 0.5)
    return expected > 0 and seen <= expected * p.max_length_ratio + 1.0


def _crossbar_type(a: np.ndarray, st, p: GoalParams) -> int:
    """LEFT / RIGHT from the crossbar's side at the post's top, UNKNOWN if it is not seen."""
    h, w = a.shape
    x0, y0, x1, y1 = st.box
    if y0 <= 0:  # the top is cut off: no crossbar in view
        return UNKNOWN
    pw = max(st.width, 1.0)
    cx = st.cx
    c0, c1 = max(0, int(round(cx - p.crossbar_search_widths * pw))), min(w - 1, int(round(cx + p.crossbar_search_widths * pw)))
    r0, r1 = max(0, int(round(y0 - pw))), min(h - 1, int(round(y0 + 2 * pw)))
    region = (a[r0:r1 + 1, c0:c1 + 1] & YELLOW) != 0
    # columns as thick as the crossbar (its thickness is the post's width): the goal frame's
    # thinner bars at the same height (0.04 m against 0.10 m) do not pull the offset their way
    cols = np.flatnonzero(region.sum(axis=0) >= p.crossbar_min_thickness_widths * pw)
    if cols.size == 0:
        return UNKNOWN
    offset = c0 + float(cols.mean()) - cx
    if offset > p.crossbar_min_offset_widths * pw:
        return LEFT
    if offset < -p.crossbar_min_offset_widths * pw:
        return RIGHT
    return UNKNOWN


def _post_boxes(label_b: np.ndarray, k: int, shape_a: tuple[int, int]) -> list[tuple[int, int, int, int]]:
    """Label A boxes of the post candidates, largest region first: in each yellow region of label
    B, the runs of adjacent columns whose yellow count is post-like (module doc, step 2)."""
    h, w = shape_a
    yellow = (label_b & YELLOW) != 0
    out = []
    for region in regions_b(label_b, YELLOW):
        sub = yellow[region.y0:region.y1 + 1, region.x0:region.x1 + 1]
        counts = sub.sum(axis=0)
        lit = counts[counts > 0]
        need = max(k, min(2 * float(np.median(lit)), 0.5 * float(counts.max())))
        post_cols = np.concatenate([[False], counts >= need, [False]])
        edges = np.flatnonzero(np.diff(post_cols.astype(np.int8)))
        for c0, c1 in zip(edges[::2], edges[1::2] - 1):
            rows = np.flatnonzero(sub[:, c0:c1 + 1].any(axis=1))
            x0, x1 = region.x0 + int(c0), region.x0 + int(c1)
            y0, y1 = region.y0 + int(rows[0]), region.y0 + int(rows[-1])
            out.append((x0 * SCALE_B, y0 * SCALE_B, min(w - 1, x1 * SCALE_B + SCALE_B - 1),
                        min(h - 1, y1 * SCALE_B + SCALE_B - 1)))
    return out


def _tighten(a: np.ndarray, box: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    """The post's own columns in a candidate's label A box: the run of adjacent columns around
    the fullest one whose yellow count is at least half of it (drops the crossbar's overhang and
    the goal frame's thin bars behind the post, which label B's 4-pixel blocks let in)."""
    x0, y0, x1, y1 = box
    counts = np.count_nonzero(a[y0:y1 + 1, x0:x1 + 1] & YELLOW, axis=0)
    if counts.size == 0 or counts.max() == 0:
        return box
    full = counts >= 0.5 * counts.max()
    peak = int(np.argmax(counts))
    lo, hi = peak, peak
    while lo > 0 and full[lo - 1]:
        lo -= 1
    while hi < counts.size - 1 and full[hi + 1]:
        hi += 1
    return (x0 + lo, y0, x0 + hi, y1)


def detect_goal(frame: VisionFrame, p: GoalParams) -> GoalPercept:
    out = GoalPercept()
    rej = out.rejected
    a = frame.label_a
    h, w = a.shape
    s = w / UPENN_WIDTH_A
    s2 = s * s
    whole = (0, 0, w - 1, h - 1)
    if not check(rej, DETECTOR, "yellow count", frame.counts.get(YELLOW, 0), ">=", p.min_color_count * s2, whole):
        return out
    k = max(2, int(round(p.post_min_height_b * s)))
    posts: list[_Post] = []
    for box_a in _post_boxes(frame.label_b, k, a.shape)[:p.max_posts]:
        st = stats_a(a, YELLOW, _tighten(a, box_a))
        if st is None:
            continue
        box = st.box
        if not check(rej, DETECTOR, "area", st.area, ">=", p.min_area * s2, box):
            continue
        if not check(rej, DETECTOR, "orientation", math.degrees(st.orientation_rad), ">=", p.min_orientation_deg, box):
            continue
        if not check(rej, DETECTOR, "fill extent", st.area / max(st.length * st.width, 1.0), ">=",
                     p.min_fill_extent, box):
            continue
        if not check(rej, DETECTOR, "aspect ratio", st.length / max(st.width, 1e-6), "in", p.aspect_ratio, box):
            continue
        if not check(rej, DETECTOR, "edge margin", min(box[0], w - 1 - box[2]), ">=", p.edge_margin * s, box):
            continue
        x0, y0, x1, y1 = box
        bad = int(np.count_nonzero(a[y0:y1 + 1, x0:x1 + 1] & BAD_COLORS))
        if not check(rej, DETECTOR, "bad colour", bad / st.box_area, "<=", p.max_bad_color_ratio, box):
            continue
        v = _position(frame, st, p, rej)
        if v is None:
            continue
        posts.append(_Post(st, v))
    if not posts:
        return out
    if len(posts) >= 2:
        p1, p2 = sorted(posts[:2], key=lambda q: q.st.cx)
        sep = math.hypot(p2.st.cx - p1.st.cx, p2.st.cy - p1.st.cy) / max(p1.st.length, p2.st.length, 1.0)
        union = (min(p1.st.box[0], p2.st.box[0]), min(p1.st.box[1], p2.st.box[1]),
                 max(p1.st.box[2], p2.st.box[2]), max(p1.st.box[3], p2.st.box[3]))
        if check(rej, DETECTOR, "post separation", sep, "in", p.separation_ratio, union):
            out.detect, out.type = 1, BOTH
            p1.fill(out, 1)
            p2.fill(out, 2)
            return out
    post = posts[0]
    kind = _crossbar_type(a, post.st, p)
    if kind == UNKNOWN and not check(rej, DETECTOR, "area (unknown post)", post.st.area, ">=",
                                     p.min_area_unknown * s2, post.st.box):
        return out
    out.detect, out.type = 1, kind
    post.fill(out, 1)
    return out
