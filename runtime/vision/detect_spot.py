"""The penalty spot: a small white mark surrounded by field green (2013: a 0.10 m cross of 0.05 m
lines, 1.8 m in front of each goal line; configs/field/spl2013.toml penalty_mark_size_m).
Parameters: configs/vision/spot.toml (`SpotParams`). UPenn had a spot detector but ran with it
off (reference §9); the paper's 2013 changes add a distance check to it (§3.2.2).

Reads: a `VisionFrame` (label A, its HeadTransform). Gives: `SpotPercept` (vcm.spot fields
detect, v, centroid) with the rejected candidates.

Method: connected regions of white below the horizon (cv2.connectedComponentsWithStats, 8-way),
pre-filtered on their statistics all at once (area, size), then per remaining candidate, the
`MAX_CANDIDATES` whose box is closest to the mark's projected size first (a white goal net below
the horizon and a far line, which breaks into dashes thinner than a pixel, give many small white
regions; smallest first, they used up the budget before the mark was looked at):
- size: its bounding box must be about as wide and as tall as the mark would be at its row (the
  mark's size projected through the HeadTransform across and down the image), between
  `min_size_factor` and `max_size_factor` of it, give or take `size_slack_px`; a line piece,
  a robot or a goal's net is far larger, noise far smaller;
- away from the image edge (`edge_margin_px`): a cut-off mark cannot be told from a line's end;
- surrounded by green: in a ring around the box (`ring_factor` of the mark's size, at least
  `ring_min_px`) at least `min_green_ratio` of the pixels are field green (a line's end or a
  crossing has white there);
- on the ground within `max_distance_m` (the paper's distance check).
The accepted candidate with the most green around it is the spot; `v` is its centroid projected
to the ground (x, y, 0, 1) in the robot's ground frame, `centroid` in label A pixels. Pixel values
are for a 320-wide label A (the top camera) and scale linearly with its width.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np
from pydantic import Field

from runtime.config import Strict, load_config
from runtime.vision.detect_lines import REFERENCE_WIDTH_PX, ROW_SAMPLE_OFFSET, _expected_width_px
from runtime.vision.frame import SCALE_A, Rejection, VisionFrame, check
from runtime.vision.labels import FIELD, WHITE

DEFAULT_SPOT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "vision" / "spot.toml"
MAX_CANDIDATES = 20  # candidates examined one by one after the vectorised pre-filter (best size match first)


def _f(default, lo, hi, unit: str, description: str):
    return Field(default, ge=lo, le=hi, description=description, json_schema_extra={"unit": unit})


class SpotParams(Strict):
    mark_size_m: float = _f(0.10, 0.02, 0.5, "m", "size of the mark (spl2013.toml penalty_mark_size_m: a 0.10 m cross)")
    min_area_px: int = _f(3, 1, 10000, "px", "fewest white pixels of a candidate (top; x width ratio squared)")
    min_size_factor: float = _f(0.4, 0.0, 1.0, "1", "box at least this fraction of the mark's projected size ...")
    max_size_factor: float = _f(1.8, 1.0, 10.0, "1", "... and at most this multiple of it ...")
    size_slack_px: float = _f(2.0, 0.0, 20.0, "px", "... give or take this many pixels (labelling at the edges)")
    edge_margin_px: int = _f(2, 0, 50, "px", "the box must be this far from the image edge")
    horizon_margin_px: float = _f(3.0, 0.0, 50.0, "px", "candidates only this far below the horizon")
    ring_factor: float = _f(0.6, 0.1, 5.0, "1", "width of the ring around the box, in projected mark sizes")
    ring_min_px: int = _f(2, 1, 50, "px", "... at least this many pixels")
    min_green_ratio: float = _f(0.8, 0.0, 1.0, "1", "field green in the ring around the box")
    max_distance_m: float = _f(4.0, 0.2, 20.0, "m", "spots farther away are dropped (paper's distance check)")


def load_spot_params(path: str | Path = DEFAULT_SPOT_CONFIG) -> SpotParams:
    return load_config(path, SpotParams)


@dataclasses.dataclass
class SpotPercept:
    """vcm.spot: detect, v (x, y, 0, 1) on the ground, centroid (px, py) in label A pixels."""

    detect: int = 0
    v: tuple[float, float] = (0.0, 0.0)
    centroid: tuple[float, float] = (0.0, 0.0)
    rejected: list[Rejection] = dataclasses.field(default_factory=list)

    def to_vcm(self) -> dict[str, object]:
        if not self.detect:
            return {"detect": 0.0, "v": [0.0, 0.0, 0.0, 0.0], "centroid": [0.0, 0.0]}
        return {"detect": 1.0, "v": [float(self.v[0]), float(self.v[1]), 0.0, 1.0],
                "centroid": [float(self.centroid[0]), float(self.centroid[1])]}


def detect_spot(frame: VisionFrame, p: SpotParams) -> SpotPercept:
    """The penalty spot of one frame (see the module doc). Never raises on any frame content."""
    out = SpotPercept()
    a = frame.label_a
    h, w = a.shape
    k = w / REFERENCE_WIDTH_PX
    ht = frame.transform
    ground = frame.below_horizon(p.horizon_margin_px * k)
    # white only below the horizon's highest point: label the regions of those rows only
    any_ground = np.flatnonzero(ground.any(axis=1))
    r0 = int(any_ground[0]) if len(any_ground) else h
    white = (((a[r0:] & WHITE) != 0) & ground[r0:]).astype(np.uint8)
    if not check(out.rejected, "spot", "white pixels", int(white.sum()), ">=", p.min_area_px * k * k,
                 (0.0, 0.0, float(w - 1), float(h - 1))):
        return out
    _, _, stats, cents = cv2.connectedComponentsWithStats(white, connectivity=8)
    stats[:, 1] += r0
    cents[:, 1] += r0
    across, down = _expected_width_px(frame, p.mark_size_m)  # the mark's pixel size per row
    x0, y0, bw, bh, area = (stats[1:, i] for i in range(5))
    cy = np.clip(np.round(cents[1:, 1]).astype(int), 0, h - 1)
    exp_w, exp_h = across[cy], down[cy]
    slack = p.size_slack_px * k
    # vectorised pre-filter (no rejection record: most white regions are lines, nothing like a spot)
    plausible = ((area >= p.min_area_px * k * k) & (exp_w > 0)
                 & (bw <= p.max_size_factor * exp_w + slack) & (bh <= p.max_size_factor * exp_h + slack))
    order = np.flatnonzero(plausible)
    # closest to the mark's projected size first (not smallest first: the specks of a white net,
    # labelled WHITE like the lines, and the dashes a far line breaks into would fill the budget)
    misfit = (np.abs(np.log((bw[order] + 1.0) / (exp_w[order] + 1.0)))
              + np.abs(np.log((bh[order] + 1.0) / (exp_h[order] + 1.0))))
    # ties by position (top, then left): cv2's region numbering depends on its thread stripes
    order = order[np.lexsort((x0[order], y0[order], misfit))][:MAX_CANDIDATES]
    if len(order) == 0:
        return out
    # green sums over boxes from one summed-area table; the candidates' numbers as plain Python values
    green_sum = cv2.integral(((a & FIELD) != 0).astype(np.uint8))
    x0, y0, bw, bh = (v[order].tolist() for v in (x0, y0, bw, bh))
    exp_w, exp_h = exp_w[order].tolist(), exp_h[order].tolist()

    def green_in(ya: int, yb: int, xa: int, xb: int) -> int:
        return int(green_sum[yb, xb] - green_sum[ya, xb] - green_sum[yb, xa] + green_sum[ya, xa])

    # two passes, so that the survivors' centroids go to the ground in one projection; each
    # candidate's rejections are kept in its own list and recorded in candidate order
    rejections: list[list[Rejection]] = []
    survivors: list[tuple[int, int, float, tuple]] = []  # (position in order, region, ratio, box)
    for c, i in enumerate(order.tolist()):
        mine: list[Rejection] = []
        rejections.append(mine)
        bx, by, bwi, bhi, ew, eh = x0[c], y0[c], bw[c], bh[c], exp_w[c], exp_h[c]
        box = (float(bx), float(by), float(bx + bwi - 1), float(by + bhi - 1))
        if not check(mine, "spot", "width", bwi, ">=", p.min_size_factor * ew - slack, box):
            continue
        if not check(mine, "spot", "height", bhi, ">=", p.min_size_factor * eh - slack, box):
            continue
        m = p.edge_margin_px * k
        edge = min(bx, by, w - (bx + bwi), h - (by + bhi))
        if not check(mine, "spot", "edge distance", edge, ">=", m, box):
            continue
        rx = max(int(p.ring_min_px), int(math.ceil(p.ring_factor * ew)))
        ry = max(int(p.ring_min_px), int(math.ceil(p.ring_factor * eh)))
        xa, xb = max(0, bx - rx), min(w, bx + bwi + rx)
        ya, yb = max(0, by - ry), min(h, by + bhi + ry)
        ring_px = (yb - ya) * (xb - xa) - bhi * bwi
        ratio = (green_in(ya, yb, xa, xb) - green_in(by, by + bhi, bx, bx + bwi)) / max(ring_px, 1)
        if not check(mine, "spot", "green around", ratio, ">=", p.min_green_ratio, box):
            continue
        survivors.append((c, i, ratio, box))
    best = None
    if survivors:
        regions = np.array([i + 1 for _, i, _, _ in survivors])
        gxs, gys = (v.tolist() for v in ht.project(cents[regions, 0], cents[regions, 1] + ROW_SAMPLE_OFFSET,
                                                   0.0, SCALE_A))
        for (c, i, ratio, box), gx, gy in zip(survivors, gxs, gys):
            dist = math.hypot(gx, gy)
            if not check(rejections[c], "spot", "distance", dist if math.isfinite(dist) else math.inf, "<=",
                         p.max_distance_m, box):
                continue
            if best is None or ratio > best[0]:
                best = (ratio, (gx, gy), (float(cents[i + 1, 0]), float(cents[i + 1, 1])))
    for mine in rejections:
        out.rejected.extend(mine)
    if best is not None:
        out.detect, out.v, out.centroid = 1, best[1], best[2]
    return out
