"""Field lines and corners (the paper's §3: "white next to green, restricted Hough"; corners L and
T; centre-circle elimination). Parameters: configs/vision/lines.toml (`LineParams`).

Reads: a `VisionFrame` (label A, its HeadTransform). Gives: `LinePercept` (vcm.line fields, and
`.corner`, a `CornerPercept` with the vcm.corner fields), each with the rejected candidates.

Method (label A, vectorised; the only Python loops run over Hough segments and lines, a few dozen):
1. Line points. Below the horizon (HeadTransform.horizon_row + a margin), every run of white
   along a row and along a column that has field green within `green_gap_px` beyond both of its
   ends and is no wider than a field line there: a 0.05 m line projects to a known width in
   pixels at each row (measured through the HeadTransform at the image's centre column, across
   and down the image), so a run wider than `width_factor` × that + `width_slack_px` (and never
   more than `max_width_px`) is a robot, a goal's net or a white blob, not a line. The run's
   centre is a line point. Every field line crosses either the rows or the columns at 45° or
   more, so it keeps points in one of the two scans.
2. Restricted Hough: cv2.HoughLinesP on the line points (only those: the white inside of lines
   and blobs never votes). Segments claim the points within `inlier_px` of them, longest first,
   so a field line found twice keeps its points once; each claimed set is refitted (principal
   axis), and collinear pieces whose ends are within `connect_px` of each other's line are
   joined (UPenn's connect_th).
3. Ground: both ends projected to the ground (HeadTransform.project); checks: length in the
   image (`min_length_px`), ends on the ground, distance (`max_distance_m`, the paper's
   distance check). Lines nearly parallel on the ground (`parallel_max_deg`, UPenn's
   min_angle_diff) and within `merge_dist_m` of each other are one field line (an occluder or a
   Hough gap split it).
4. Centre circle: the shorter lines whose ground points fit one circle of the centre circle's
   radius (algebraic fit, `circle_*`), each about as well as it fits its own straight line
   (`circle_line_*`: the two short arms of an L fit such a circle too, but far worse than a
   line), are arcs of the circle, not lines: dropped, with any corner on them or within
   `min_center_dist_m` of the circle's centre.
5. Corners: pairs of ground lines at ≥ `corner_min_angle_deg` (UPenn's max_angle_diff) whose
   intersection lies within `dist_threshold_m` of both segments, each at least
   `length_threshold_px` long. L when both end at the intersection (within `end_tol_m`), T when
   one passes through it; two that both pass through (an X) are not a corner. The corner with
   the longest shorter line is reported.

Frames and units: ground positions in the robot's ground frame (x forward, y left, m), angles
in radians in (−π/2, π/2] for lines (a line has no direction), pixel positions in label A pixels.
Every pixel threshold in the file is for a 320-pixel-wide label A (the top camera; UPenn's NaoV4
label A is the same size, so their numbers apply unchanged) and is scaled linearly with the label
A width (bottom camera, 160 wide: × 0.5).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np
from pydantic import Field

from runtime.config import Strict, load_config
from runtime.vision.frame import SCALE_A, Rejection, VisionFrame, check
from runtime.vision.labels import FIELD, WHITE

# the tables its percepts fill (the vision module writes them: runtime/vision/vision.py)
READS: tuple[str, ...] = ()
WRITES = ("vcm.line", "vcm.corner")

DEFAULT_LINES_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "vision" / "lines.toml"
MAX_LINES = 12  # vcm.line arrays are [12] (reference §2.2)
REFERENCE_WIDTH_PX = 320  # label A width the pixel thresholds are given for
ROW_SAMPLE_OFFSET = -0.25  # label A row j samples camera row 2j: at j - 0.25 in label A coordinates
CORNER_L, CORNER_T = 1, 2


def _f(default, lo, hi, unit: str, description: str):
    return Field(default, ge=lo, le=hi, description=description, json_schema_extra={"unit": unit})


class LineParams(Strict):
    # line points
    line_width_m: float = _f(0.05, 0.01, 0.3, "m", "field line width (configs/field/spl2013.toml line_width_m)")
    max_width_px: float = _f(16.0, 1.0, 100.0, "px", "widest white run that can be a line anywhere (UPenn "
                             "max_width 16 at NaoV4's 320x240 label A, unchanged for our top label A)")
    width_factor: float = _f(2.0, 1.0, 10.0, "1", "a run may be this many times the projected line width "
                             "(oblique lines cross a scan at up to 45 deg: x1.41, plus perspective)")
    width_slack_px: float = _f(2.5, 0.0, 20.0, "px", "... plus this many pixels (labelling at the edges)")
    green_gap_px: int = _f(2, 0, 10, "px", "field green must be within this many pixels beyond each end of a run")
    horizon_margin_px: float = _f(2.0, 0.0, 50.0, "px", "line points only this far below the horizon")
    min_points: int = _f(30, 1, 100000, "1", "line points needed to look for lines at all (top; x width ratio)")
    max_points: int = _f(5000, 1, 1000000, "1", "more line points than this is noise (a wrong colortable), not "
                         "lines: the frame is skipped (top; x width ratio; a full view of the field has ~1000)")
    # Hough and joining
    hough_votes: int = _f(8, 2, 1000, "1", "votes for a Hough line (cv2.HoughLinesP threshold)")
    max_segments: int = _f(60, 1, 1000, "1", "Hough segments examined, longest first (bounds the time per frame)")
    min_length_px: float = _f(10.0, 2.0, 500.0, "px", "shortest line in the image (UPenn min_length 10)")
    max_gap_px: float = _f(4.0, 0.0, 50.0, "px", "gap bridged along a Hough segment (UPenn max_gap 0 on "
                           "their run centres; ours alternate between row and column runs)")
    inlier_px: float = _f(1.5, 0.3, 10.0, "px", "line points within this of a segment are its points")
    connect_px: float = _f(1.4, 0.1, 20.0, "px", "collinear pieces whose ends are within this of each "
                           "other's line are joined (UPenn connect_th 1.4)")
    # ground checks
    max_distance_m: float = _f(5.0, 0.5, 20.0, "m", "lines whose nearer end is farther are dropped (paper's "
                               "distance check)")
    parallel_max_deg: float = _f(15.0, 1.0, 45.0, "deg", "ground lines closer in angle are the same direction "
                                 "(UPenn min_angle_diff 15)")
    merge_dist_m: float = _f(0.12, 0.01, 1.0, "m", "parallel ground lines within this of each other are one line")
    merge_gap_m: float = _f(1.0, 0.0, 10.0, "m", "... if the gap between their ends is at most this")
    # corners
    corner_min_angle_deg: float = _f(70.0, 30.0, 90.0, "deg", "two ground lines at least this far apart in "
                                     "angle can form a corner (UPenn max_angle_diff 70)")
    dist_threshold_m: float = _f(0.6, 0.0, 5.0, "m", "the intersection must be within this of both segments "
                                 "(UPenn corner dist_threshold 0.6)")
    length_threshold_px: float = _f(6.0, 0.0, 500.0, "px", "each line of a corner at least this long in the image "
                                    "(UPenn corner length_threshold 6)")
    end_tol_m: float = _f(0.2, 0.0, 2.0, "m", "a line whose end is within this of the intersection ends there "
                          "(L); otherwise it passes through (T)")
    min_center_dist_m: float = _f(1.5, 0.0, 10.0, "m", "corners this close to a detected centre circle's centre "
                                  "are dropped (UPenn corner min_center_dist 1.5, theirs from the field pose)")
    # centre circle
    circle_radius_m: float = _f(0.75, 0.1, 5.0, "m", "centre circle radius (spl2013.toml diameter 1.5 / 2)")
    circle_radius_tol_m: float = _f(0.15, 0.0, 2.0, "m", "fitted radius may differ this much")
    circle_max_rms_m: float = _f(0.04, 0.001, 1.0, "m", "ground points' rms distance from the fitted circle")
    circle_max_chord_m: float = _f(1.6, 0.1, 10.0, "m", "only lines shorter than this can be circle arcs")
    circle_min_arc_deg: float = _f(35.0, 0.0, 360.0, "deg", "the arcs must span at least this angle at the centre")
    circle_line_factor: float = _f(2.0, 1.0, 100.0, "1", "a line is an arc of the circle only if its points lie at "
                                   "most this many times as far (median) from the circle as from their own straight "
                                   "line (two short straight lines, an L, also fit a 0.75 m circle within the rms "
                                   "above, but far worse than each fits its straight line)")
    circle_line_slack_m: float = _f(0.005, 0.0, 0.5, "m", "... plus this (the ground noise of a short arc, whose "
                                    "curvature is too small to show)")


def load_lines_params(path: str | Path = DEFAULT_LINES_CONFIG) -> LineParams:
    return load_config(path, LineParams)


@dataclasses.dataclass
class Line:
    """One detected line: ends in label A pixels and on the ground."""

    p1: tuple[float, float]
    p2: tuple[float, float]
    v1: tuple[float, float]
    v2: tuple[float, float]
    points_m: np.ndarray  # (n, 2) its line points on the ground

    @property
    def length_m(self) -> float:
        return math.hypot(self.v2[0] - self.v1[0], self.v2[1] - self.v1[1])

    @property
    def angle_rad(self) -> float:
        """Ground direction in (−π/2, π/2]."""
        a = math.atan2(self.v2[1] - self.v1[1], self.v2[0] - self.v1[0])
        if a <= -math.pi / 2:
            a += math.pi
        elif a > math.pi / 2:
            a -= math.pi
        return a

    @property
    def length_px(self) -> float:
        return math.hypot(self.p2[0] - self.p1[0], self.p2[1] - self.p1[1])

    @property
    def box(self) -> tuple[float, float, float, float]:
        return (min(self.p1[0], self.p2[0]), min(self.p1[1], self.p2[1]),
                max(self.p1[0], self.p2[0]), max(self.p1[1], self.p2[1]))


@dataclasses.dataclass
class CornerPercept:
    """vcm.corner: detect, type (1 L, 2 T), v (the corner), v1, v2 (the far ends of its two
    lines: v1 − v and v2 − v are the corner's two directions), each (x, y, 0, 1) on the ground;
    vc0, v10, v20 the same three points in label A pixels (px, py, 0, 1)."""

    detect: int = 0
    type: int = 0
    v: tuple[float, float] = (0.0, 0.0)
    v1: tuple[float, float] = (0.0, 0.0)
    v2: tuple[float, float] = (0.0, 0.0)
    vc0: tuple[float, float] = (0.0, 0.0)
    v10: tuple[float, float] = (0.0, 0.0)
    v20: tuple[float, float] = (0.0, 0.0)
    candidates: list[dict] = dataclasses.field(default_factory=list)  # every accepted corner (best first)
    rejected: list[Rejection] = dataclasses.field(default_factory=list)

    def to_vcm(self) -> dict[str, object]:
        def h(p):
            return [float(p[0]), float(p[1]), 0.0, 1.0] if self.detect else [0.0, 0.0, 0.0, 0.0]
        return {"detect": float(self.detect), "type": float(self.type),
                "vc0": h(self.vc0), "v10": h(self.v10), "v20": h(self.v20),
                "v": h(self.v), "v1": h(self.v1), "v2": h(self.v2)}


@dataclasses.dataclass
class LinePercept:
    """vcm.line (fields of [12]: one per line, zero beyond nLines): v1x, v1y, v2x, v2y the ground
    ends, endpoint11/12 the first end's label A (px, py), endpoint21/22 the second's, lengths (m)
    and angles (rad) per line (our additions); v (x, y, 0, 1) the centre and angle the direction
    of the longest line. `corner` is the vcm.corner percept, `circle` the centre circle
    (x, y, radius) if one was seen (not in vcm)."""

    detect: int = 0
    lines: list[Line] = dataclasses.field(default_factory=list)
    corner: CornerPercept = dataclasses.field(default_factory=CornerPercept)
    circle: tuple[float, float, float] | None = None
    rejected: list[Rejection] = dataclasses.field(default_factory=list)

    @property
    def nLines(self) -> int:  # noqa: N802 (UPenn's name)
        return len(self.lines)

    def vcm_tables(self) -> dict[str, dict[str, object]]:
        """{table: fields} for both tables this detector fills (what the vision module writes)."""
        return {"vcm.line": self.to_vcm(), "vcm.corner": self.corner.to_vcm()}

    def to_vcm(self) -> dict[str, object]:
        def col(fn):
            vals = [float(fn(ln)) for ln in self.lines[:MAX_LINES]]
            return vals + [0.0] * (MAX_LINES - len(vals))
        out: dict[str, object] = {"detect": float(self.detect), "nLines": float(min(self.nLines, MAX_LINES))}
        for key, fn in (("v1x", lambda ln: ln.v1[0]), ("v1y", lambda ln: ln.v1[1]),
                        ("v2x", lambda ln: ln.v2[0]), ("v2y", lambda ln: ln.v2[1]),
                        ("endpoint11", lambda ln: ln.p1[0]), ("endpoint12", lambda ln: ln.p1[1]),
                        ("endpoint21", lambda ln: ln.p2[0]), ("endpoint22", lambda ln: ln.p2[1]),
                        ("lengths", lambda ln: ln.length_m), ("angles", lambda ln: ln.angle_rad)):
            out[key] = col(fn)
        if self.lines:
            best = max(self.lines, key=lambda ln: ln.length_m)
            out["v"] = [(best.v1[0] + best.v2[0]) / 2, (best.v1[1] + best.v2[1]) / 2, 0.0, 1.0]
            out["angle"] = best.angle_rad
        else:
            out["v"] = [0.0, 0.0, 0.0, 0.0]
            out["angle"] = 0.0
        return out


# ------------------------------------------------------------------ 1. line points
def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Runs of True along each row: (row, first column, one past the last column)."""
    h, w = mask.shape
    padded = np.zeros((h, w + 2), np.int8)
    padded[:, 1:-1] = mask
    # one nonzero pass: along a row the changes alternate start (+1), end (-1)
    idx = np.flatnonzero(np.diff(padded, axis=1))
    rows, cols = np.divmod(idx, w + 1)
    return rows[0::2], cols[0::2], cols[1::2]


def _scan(white: np.ndarray, green_near: np.ndarray, max_run: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (row, column) of the white runs along rows with green beyond both ends and no
    wider than max_run[row]; also the number of runs turned down for their width."""
    w = white.shape[1]
    rows, s, e = _runs(white)
    ok = (s > 0) & (e < w)
    rows, s, e = rows[ok], s[ok], e[ok]
    ok = green_near[rows, s - 1] & green_near[rows, e]
    rows, s, e = rows[ok], s[ok], e[ok]
    narrow = (e - s) <= max_run[rows]
    return rows[narrow].astype(float), ((s + e - 1) / 2.0)[narrow], np.count_nonzero(~narrow)


_GROUND_PER_PX: list[tuple] = []  # the last few (transform, size, (across, down) ground metres per pixel)


def _ground_per_px(frame: VisionFrame) -> tuple[np.ndarray, np.ndarray]:
    """Per label A row: the ground distance (m) one pixel covers across a row and down a column at
    the image's centre column; NaN above the horizon. Cached for the last few transforms (the
    line and the spot detectors both need it for the same frame)."""
    w, h = frame.size_a
    ht = frame.transform
    for t, size, value in _GROUND_PER_PX:
        if t is ht and size == (w, h):
            return value
    rows = np.arange(h, dtype=float) + ROW_SAMPLE_OFFSET
    cx = (w - 1) / 2
    # HeadTransform.project of the four probes per row (left, right, up, down) written out for
    # them: the ray through (px, py) is R·(f, ocx − px, ocy − py) (its length does not matter),
    # it meets the ground at t = −c_z / d_z (NaN unless t > 0)
    rot, c = ht.camera_in_ground[:3, :3], ht.camera_in_ground[:3, 3]
    f = ht.focal_px(SCALE_A)
    ocx, ocy = ht.centre_px(SCALE_A)
    px = np.array([cx - 0.5, cx + 0.5, cx, cx])[:, None]
    py = rows[None, :] + np.array([0.0, 0.0, -0.5, 0.5])[:, None]
    d = [f * rot[i, 0] + (ocx - px) * rot[i, 1] + (ocy - py) * rot[i, 2] for i in range(3)]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -c[2] / d[2]
        t[~(t > 0)] = np.nan
        gx, gy = c[0] + t * d[0], c[1] + t * d[1]
    xl, xr, xu, xd = gx
    yl, yr, yu, yd = gy
    value = (np.hypot(xr - xl, yr - yl), np.hypot(xd - xu, yd - yu))
    _GROUND_PER_PX.insert(0, (ht, (w, h), value))
    del _GROUND_PER_PX[4:]
    return value


def _expected_width_px(frame: VisionFrame, line_width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Per label A row: the pixel width of a ground line `line_width_m` wide across a row
    (horizontal) and down a column (vertical), at the image's centre column; 0 above the horizon."""
    m_across, m_down = _ground_per_px(frame)
    with np.errstate(invalid="ignore", divide="ignore"):
        across = line_width_m / m_across
        down = line_width_m / m_down
    return np.nan_to_num(across, nan=0.0, posinf=0.0), np.nan_to_num(down, nan=0.0, posinf=0.0)


def line_points(frame: VisionFrame, p: LineParams) -> tuple[np.ndarray, dict[str, int]]:
    """(n, 2) label A (px, py) of line points (step 1), and counts for the record."""
    a = frame.label_a
    h, w = a.shape
    k = w / REFERENCE_WIDTH_PX
    ground = frame.below_horizon(p.horizon_margin_px * k)
    # only the rows below the horizon's highest point can hold white: scan from one row above
    # them (so a run starting on the first ground row still sees the row above it) and dilate the
    # green from g rows above that (the dilation of the rows kept is then that of the full frame)
    any_ground = np.flatnonzero(ground.any(axis=1))
    if len(any_ground) == 0:
        return np.zeros((0, 2)), {"white": 0, "wide_runs": 0}
    g = int(p.green_gap_px)
    r0 = max(0, int(any_ground[0]) - 1)
    rg = max(0, r0 - g)
    white = ((a[r0:] & WHITE) != 0) & ground[r0:]
    green = ((a[rg:] & FIELD) != 0).astype(np.uint8)
    green_h = cv2.dilate(green[r0 - rg:], np.ones((1, 2 * g + 1), np.uint8)).astype(bool)
    green_v = cv2.dilate(green, np.ones((2 * g + 1, 1), np.uint8))[r0 - rg:].astype(bool)
    across, down = _expected_width_px(frame, p.line_width_m)
    cap = p.max_width_px * k
    max_h = np.minimum(cap, p.width_factor * across + p.width_slack_px * k)[r0:]
    max_v = np.minimum(cap, p.width_factor * down + p.width_slack_px * k)
    r1, c1, wide1 = _scan(white, green_h, max_h)
    r1 += r0
    # columns: the transposed image's rows; the width limit is per image row, so look it up at the run's centre row
    hc = h - r0
    wt, gt = np.ascontiguousarray(white.T), np.ascontiguousarray(green_v.T)
    cols, s, e = _runs(wt)
    ok = (s > 0) & (e < hc)
    cols, s, e = cols[ok], s[ok], e[ok]
    ok = gt[cols, s - 1] & gt[cols, e]
    cols, s, e = cols[ok], s[ok] + r0, e[ok] + r0
    centre_row = (s + e - 1) / 2.0
    narrow = (e - s) <= max_v[np.clip(np.round(centre_row).astype(int), 0, h - 1)]
    pts = np.concatenate([np.stack([c1, r1], axis=1),
                          np.stack([cols[narrow].astype(float), centre_row[narrow]], axis=1)])
    return pts, {"white": int(white.sum()), "wide_runs": int(wide1 + np.count_nonzero(~narrow))}


# ------------------------------------------------------------------ 2. Hough and refit
def _fit(pts: np.ndarray) -> tuple[tuple[float, float], tuple[float, float], float, float]:
    """Principal axis of points: (centre, unit direction, t_min, t_max along it)."""
    c = pts.mean(axis=0)
    d = pts - c
    (sxx, sxy), (_, syy) = (d.T @ d).tolist()
    a = 0.5 * math.atan2(2 * sxy, sxx - syy)
    ux, uy = math.cos(a), math.sin(a)
    t = d @ np.array([ux, uy])
    return (float(c[0]), float(c[1])), (ux, uy), float(t.min()), float(t.max())


def _collinear(fi, fj, conn: float, cos_max: float) -> bool:
    """Both ends of piece j within `conn` of piece i's line, and nearly the same direction."""
    ci, ui, _, _ = fi
    cj, uj, t0, t1 = fj
    if abs(ui[0] * uj[0] + ui[1] * uj[1]) < cos_max:
        return False
    for t in (t0, t1):
        ex, ey = cj[0] + t * uj[0] - ci[0], cj[1] + t * uj[1] - ci[1]
        if abs(ex * ui[1] - ey * ui[0]) > conn:
            return False
    return True


def _segments(pts: np.ndarray, size: tuple[int, int], p: LineParams, k: float) -> tuple[list[np.ndarray], list]:
    """Indices into `pts` of each image segment's points (step 2), and each one's `_fit`."""
    w, h = size
    img = np.zeros((h, w), np.uint8)
    ij = np.round(pts).astype(int)
    img[np.clip(ij[:, 1], 0, h - 1), np.clip(ij[:, 0], 0, w - 1)] = 255
    hough = cv2.HoughLinesP(img, 1, math.pi / 180, max(2, int(round(p.hough_votes * k))),
                            minLineLength=p.min_length_px * k, maxLineGap=p.max_gap_px * k)
    if hough is None:
        return [], []
    segs = hough.reshape(-1, 4).astype(float)
    length = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
    keep = length > 1e-6
    segs, length = segs[keep], length[keep]
    order = np.argsort(-length, kind="stable")[:p.max_segments]
    segs, length = segs[order], length[order]
    # every segment against every point at once: (segments, points)
    u = (segs[:, 2:] - segs[:, :2]) / length[:, None]
    dx = pts[None, :, 0] - segs[:, None, 0]
    dy = pts[None, :, 1] - segs[:, None, 1]
    t = dx * u[:, None, 0] + dy * u[:, None, 1]
    off = np.abs(dx * u[:, None, 1] - dy * u[:, None, 0])
    tol = p.inlier_px * max(k, 0.5)
    gap = p.max_gap_px * k + tol
    near = (off <= tol) & (t >= -gap) & (t <= length[:, None] + gap)
    free = np.ones(len(pts), bool)
    sets: list[np.ndarray] = []
    seg_of, point = np.nonzero(near)  # grouped by segment, each group's points in ascending order
    bounds = np.searchsorted(seg_of, np.arange(len(segs) + 1)).tolist()
    for n in range(len(segs)):  # longest first: a field line found twice keeps its points once
        mine = point[bounds[n]:bounds[n + 1]]
        if len(mine) < 2:
            continue
        mine = mine[free[mine]]
        if len(mine) < 2:
            continue
        sets.append(mine)
        free[mine] = False
    # join collinear pieces (connect_th)
    conn = max(p.connect_px * k, 0.5)
    cos_max = math.cos(math.radians(10.0))
    fits = [_fit(pts[s]) for s in sets]
    i = 0
    while i < len(sets):
        joined = False
        j = i + 1
        while j < len(sets):
            if _collinear(fits[i], fits[j], conn, cos_max) or _collinear(fits[j], fits[i], conn, cos_max):
                sets[i] = np.concatenate([sets[i], sets[j]])
                fits[i] = _fit(pts[sets[i]])
                del sets[j], fits[j]
                joined = True
            else:
                j += 1
        if not joined:
            i += 1
    return sets, fits


# ------------------------------------------------------------------ 3.-5. ground, circle, corners
def _ground_line(fit, gx: tuple[float, float], gy: tuple[float, float], ground_pts: np.ndarray) -> tuple[Line, bool]:
    """The line through a segment's points (its fit, its ends projected: gx, gy); False if an end
    misses the ground."""
    (cx, cy), (ux, uy), t0, t1 = fit
    points = ground_pts[np.isfinite(ground_pts).all(axis=1)]
    line = Line((cx + t0 * ux, cy + t0 * uy), (cx + t1 * ux, cy + t1 * uy),
                (gx[0], gy[0]), (gx[1], gy[1]), points)
    return line, all(math.isfinite(v) for v in (*gx, *gy))


def _direction(ln: Line) -> np.ndarray:
    dx, dy = ln.v2[0] - ln.v1[0], ln.v2[1] - ln.v1[1]
    n = max(math.hypot(dx, dy), 1e-9)
    return np.array([dx / n, dy / n])


def _merge_ground(lines: list[Line], frame: VisionFrame, p: LineParams) -> list[Line]:
    """Step 3's merge: nearly parallel ground lines within merge_dist_m and merge_gap_m are one."""
    lines = sorted(lines, key=lambda ln: -ln.length_m)
    cos_par = math.cos(math.radians(p.parallel_max_deg))
    merged = True
    while merged:
        merged = False
        for i in range(len(lines)):
            a = lines[i]
            ua, va = _direction(a), np.array(a.v1)
            for j in range(i + 1, len(lines)):
                b = lines[j]
                if abs(ua @ _direction(b)) < cos_par:
                    continue
                ends = np.array([b.v1, b.v2]) - va
                lateral = np.abs(ends[:, 0] * ua[1] - ends[:, 1] * ua[0])
                t = ends @ ua
                gap = max(0.0, t.min() - a.length_m, -t.max())
                if lateral.max() > p.merge_dist_m or gap > p.merge_gap_m:
                    continue
                pts = np.concatenate([a.points_m, b.points_m])
                c, u, t0, t1 = _fit(pts) if len(pts) >= 2 else (a.v1, (float(ua[0]), float(ua[1])), 0.0, a.length_m)
                e1 = (c[0] + t0 * u[0], c[1] + t0 * u[1])
                e2 = (c[0] + t1 * u[0], c[1] + t1 * u[1])
                q = frame.transform.pixel_of([e1[0], e2[0]], [e1[1], e2[1]], 0.0, SCALE_A)
                lines[i] = Line((float(q[0][0]), float(q[1][0]) - ROW_SAMPLE_OFFSET),
                                (float(q[0][1]), float(q[1][1]) - ROW_SAMPLE_OFFSET),
                                (float(e1[0]), float(e1[1])), (float(e2[0]), float(e2[1])), pts)
                del lines[j]
                merged = True
                break
            if merged:
                break
    return lines


def _fit_circle(pts: np.ndarray) -> tuple[float, float, float, float]:
    """Algebraic (Kåsa) circle fit: (cx, cy, r, rms distance). Solved about the points' mean (the
    2x2 normal equations of the same least-squares problem); nearly collinear points fall back
    to the minimum-norm least-squares solution."""
    m = pts.mean(axis=0)
    u, v = pts[:, 0] - m[0], pts[:, 1] - m[1]
    uu, vv = u * u, v * v
    suu, svv, suv = float(uu.sum()), float(vv.sum()), float(u @ v)
    det = suu * svv - suv * suv
    if det > 1e-9 * (suu + svv) ** 2:
        bu, bv = 0.5 * float(u @ (uu + vv)), 0.5 * float(v @ (uu + vv))
        a, b = (bu * svv - bv * suv) / det, (bv * suu - bu * suv) / det
        cx, cy = a + float(m[0]), b + float(m[1])
        r = math.sqrt(a * a + b * b + (suu + svv) / len(pts))
    else:
        lhs = np.column_stack([2 * pts[:, 0], 2 * pts[:, 1], np.ones(len(pts))])
        sol, *_ = np.linalg.lstsq(lhs, (pts ** 2).sum(axis=1), rcond=None)
        cx, cy = float(sol[0]), float(sol[1])
        r = math.sqrt(max(sol[2] + cx * cx + cy * cy, 0.0))
    rms = float(np.sqrt(np.mean((np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r) ** 2)))
    return cx, cy, r, rms


def _median(v: np.ndarray) -> float:
    """np.median of a short 1-d array (the same value; np.median's overhead is most of its time
    here). NaN if any value is NaN or the array is empty."""
    n = len(v)
    if n == 0:
        return math.nan
    v = np.sort(v)
    if math.isnan(v[-1]):
        return math.nan
    return float(v[n // 2]) if n % 2 else float((v[n // 2 - 1] + v[n // 2]) / 2)


def _straight_residual(pts: np.ndarray) -> float:
    """Median distance of points from their own principal axis (how straight they are)."""
    c, u, _, _ = _fit(pts)
    d = pts - c
    return _median(np.abs(d[:, 0] * u[1] - d[:, 1] * u[0]))


def _arc_span_deg(pts: np.ndarray, cx: float, cy: float) -> float:
    """Angle at the centre covered by the points (360 minus the largest empty gap)."""
    ang = np.sort(np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx))
    gaps = np.diff(np.concatenate([ang, [ang[0] + 2 * math.pi]]))
    return math.degrees(2 * math.pi - gaps.max())


def _centre_circle(lines: list[Line], p: LineParams) -> tuple[tuple[float, float, float] | None, set[int]]:
    """Step 4: the circle (x, y, r) and the indices of the lines on it.

    Seeds: each short line's own circle fit (an arc of the circle is visibly curved) and the fit
    of all short lines together; a seed of about the right radius collects the lines whose points
    lie on it (and on it about as well as on their own straight line: `circle_line_*`), the union
    is refitted and must pass radius, rms and arc-span checks. The passing fit with the most
    points wins."""
    cand = [i for i, ln in enumerate(lines) if ln.length_m <= p.circle_max_chord_m and len(ln.points_m) >= 3]
    if not cand:
        return None, set()
    pts = {i: lines[i].points_m[:: max(1, len(lines[i].points_m) // 60)] for i in cand}
    straight = {i: _straight_residual(pts[i]) for i in cand}
    near = 2 * p.circle_max_rms_m

    def on_circle(cx: float, cy: float, r: float) -> set[int]:
        on = set()
        for i in cand:
            off = _median(np.abs(np.hypot(pts[i][:, 0] - cx, pts[i][:, 1] - cy) - r))
            if off <= near and off <= p.circle_line_factor * straight[i] + p.circle_line_slack_m:
                on.add(i)
        return on

    seeds = [_fit_circle(pts[i]) for i in cand if len(pts[i]) >= 5]
    everything = np.concatenate([pts[i] for i in cand])
    if len(everything) >= 6:
        seeds.append(_fit_circle(everything))
    best, best_n = None, 0
    for cx, cy, r, _ in seeds:
        if abs(r - p.circle_radius_m) > p.circle_radius_tol_m:
            continue
        on = on_circle(cx, cy, r)
        if not on:
            continue
        union = np.concatenate([pts[i] for i in sorted(on)])
        if len(union) < 6:
            continue
        fx, fy, fr, rms = _fit_circle(union)
        if (abs(fr - p.circle_radius_m) <= p.circle_radius_tol_m and rms <= p.circle_max_rms_m
                and _arc_span_deg(union, fx, fy) >= p.circle_min_arc_deg and len(union) > best_n):
            on = on_circle(fx, fy, fr)
            if on:
                best, best_n = ((fx, fy, fr), on), len(union)
    return best if best is not None else (None, set())


def _corners(lines: list[Line], circle, frame: VisionFrame, p: LineParams, k: float,
             rejected: list[Rejection]) -> list[dict]:
    out = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            a, b = lines[i], lines[j]
            box = (min(a.box[0], b.box[0]), min(a.box[1], b.box[1]), max(a.box[2], b.box[2]), max(a.box[3], b.box[3]))
            ua, ub = _direction(a), _direction(b)
            angle = math.degrees(math.acos(min(1.0, abs(float(ua @ ub)))))
            if not check(rejected, "corner", "corner angle", angle, ">=", p.corner_min_angle_deg, box):
                continue
            # intersection of the two infinite ground lines
            m = np.array([ua, -ub]).T
            ta, tb = np.linalg.solve(m, np.subtract(b.v1, a.v1))
            x = np.array(a.v1) + ta * ua
            dist = max(max(0.0, -ta, ta - a.length_m), max(0.0, -tb, tb - b.length_m))
            if not check(rejected, "corner", "corner distance", dist, "<=", p.dist_threshold_m, box):
                continue
            short = min(a.length_px, b.length_px)
            if not check(rejected, "corner", "corner line length", short, ">=", p.length_threshold_px * k, box):
                continue
            if circle is not None:
                cd = math.hypot(x[0] - circle[0], x[1] - circle[1])
                if not check(rejected, "corner", "centre circle distance", cd, ">=", p.min_center_dist_m, box):
                    continue
            inside = [min(ta, a.length_m - ta), min(tb, b.length_m - tb)]  # > end_tol: passes through
            passes = [s > p.end_tol_m for s in inside]
            if not check(rejected, "corner", "lines passing through", sum(passes), "<=", 1, box):
                continue
            ctype = CORNER_T if any(passes) else CORNER_L
            far_a = a.v2 if ta < a.length_m / 2 else a.v1
            far_b = b.v2 if tb < b.length_m / 2 else b.v1
            if ctype == CORNER_T and passes[1]:  # the stem first
                far_a, far_b = far_b, far_a
            out.append({"type": ctype, "v": (float(x[0]), float(x[1])), "v1": tuple(map(float, far_a)),
                        "v2": tuple(map(float, far_b)), "strength": min(a.length_m, b.length_m), "lines": (i, j)})
    out.sort(key=lambda c: -c["strength"])
    ht = frame.transform
    for c in out:
        pts = np.array([c["v"], c["v1"], c["v2"]])
        px, py = ht.pixel_of(pts[:, 0], pts[:, 1], 0.0, SCALE_A)
        c["pixels"] = [(float(px[n]), float(py[n]) - ROW_SAMPLE_OFFSET) for n in range(3)]
    return out


# ------------------------------------------------------------------ the detector
def detect_lines(frame: VisionFrame, p: LineParams) -> LinePercept:
    """Lines and corners of one frame (see the module doc). Never raises on any frame content."""
    out = LinePercept()
    w, h = frame.size_a
    k = w / REFERENCE_WIDTH_PX
    whole = (0.0, 0.0, float(w - 1), float(h - 1))
    pts, counts = line_points(frame, p)
    if not check(out.rejected, "line", "line points", len(pts), ">=", p.min_points * k, whole):
        return out
    if not check(out.rejected, "line", "too many line points", len(pts), "<=", p.max_points * k, whole):
        return out
    lines: list[Line] = []
    sets, fits = _segments(pts, (w, h), p, k)
    if sets:
        gx, gy = frame.transform.project(pts[:, 0], pts[:, 1] + ROW_SAMPLE_OFFSET, 0.0, SCALE_A)
        ground = np.stack([gx, gy], axis=1)
        # both ends of every segment in one projection
        ex = [c[0] + t * u[0] for c, u, t0, t1 in fits for t in (t0, t1)]
        ey = [c[1] + t * u[1] + ROW_SAMPLE_OFFSET for c, u, t0, t1 in fits for t in (t0, t1)]
        ends_x, ends_y = (v.tolist() for v in frame.transform.project(ex, ey, 0.0, SCALE_A))
    for n, idx in enumerate(sets):
        line, on_ground = _ground_line(fits[n], ends_x[2 * n:2 * n + 2], ends_y[2 * n:2 * n + 2], ground[idx])
        if not check(out.rejected, "line", "length in image", line.length_px, ">=", p.min_length_px * k, line.box):
            continue
        if not check(out.rejected, "line", "ends on the ground", float(on_ground), "==", 1.0, line.box):
            continue
        near = min(math.hypot(*line.v1), math.hypot(*line.v2))
        if not check(out.rejected, "line", "distance", near, "<=", p.max_distance_m, line.box):
            continue
        lines.append(line)
    lines = _merge_ground(lines, frame, p)
    circle, on_circle = _centre_circle(lines, p)
    if circle is not None:
        out.circle = circle
        for i in sorted(on_circle):
            q = lines[i].points_m
            off = _median(np.abs(np.hypot(q[:, 0] - circle[0], q[:, 1] - circle[1]) - circle[2]))
            out.rejected.append(Rejection("line", "on the centre circle", off, ">", 2 * p.circle_max_rms_m, lines[i].box))
        lines = [ln for i, ln in enumerate(lines) if i not in on_circle]
    lines.sort(key=lambda ln: -ln.length_m)
    for ln in lines[MAX_LINES:]:
        out.rejected.append(Rejection("line", "line count", float(MAX_LINES + 1), "<=", float(MAX_LINES), ln.box))
    out.lines = lines[:MAX_LINES]
    out.detect = int(bool(out.lines))
    corners = _corners(out.lines, circle, frame, p, k, out.corner.rejected)
    if corners:
        best = corners[0]
        out.corner.detect, out.corner.type = 1, best["type"]
        out.corner.v, out.corner.v1, out.corner.v2 = best["v"], best["v1"], best["v2"]
        out.corner.vc0, out.corner.v10, out.corner.v20 = best["pixels"]
    out.corner.candidates = corners
    return out
