"""Colour blobs for the detectors: connected regions of one label bit in label B, and the
statistics of one colour inside a box of label A (area, centroid, axes, orientation).

    regions = regions_b(frame.label_b, Label.ORANGE)          # largest first
    s = stats_a(frame.label_a, Label.ORANGE, region.box_a(frame.label_a.shape))

All OpenCV/NumPy on whole arrays; nothing loops over pixels in Python.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class RegionB:
    """One 8-connected region of a colour in label B: its bounding box (inclusive) and pixel count."""

    x0: int
    y0: int
    x1: int
    y1: int
    area: int

    def box_a(self, shape_a: tuple[int, int], scale_b: int) -> tuple[int, int, int, int]:
        """The region's box in label A pixels (inclusive), clipped to label A of `shape_a` (h, w)."""
        h, w = shape_a
        return (self.x0 * scale_b, self.y0 * scale_b, min(w - 1, self.x1 * scale_b + scale_b - 1),
                min(h - 1, self.y1 * scale_b + scale_b - 1))


def regions_b(label_b: np.ndarray, bit: int, mask: np.ndarray | None = None) -> list[RegionB]:
    """The 8-connected regions of `bit` in label B (or of `mask`, a uint8 0/1 image), largest first."""
    m = ((label_b & bit) != 0).astype(np.uint8) if mask is None else mask
    if not m.any():
        return []
    n, _, st, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    order = np.argsort(-st[1:, cv2.CC_STAT_AREA], kind="stable") + 1
    out = []
    for i in order:
        x, y, w, h, a = (int(v) for v in st[i])
        out.append(RegionB(x, y, x + w - 1, y + h - 1, a))
    return out


@dataclass(frozen=True)
class StatsA:
    """One colour inside a box of label A. Axes are the full lengths of the equivalent shape:
    `axis_major`/`axis_minor` = 4·√λ (a disc's diameter, an ellipse's axes) and `length`/`width`
    = √(12·λ) (a rectangle's sides), λ the eigenvalues of the pixels' covariance."""

    area: int
    cx: float
    cy: float
    box: tuple[int, int, int, int]  # tight box of the colour's pixels (x0, y0, x1, y1), inclusive
    axis_major: float
    axis_minor: float
    length: float
    width: float
    orientation_rad: float  # angle of the major axis from the image's horizontal, 0 .. pi/2

    @property
    def box_area(self) -> int:
        x0, y0, x1, y1 = self.box
        return (x1 - x0 + 1) * (y1 - y0 + 1)


def stats_a(label_a: np.ndarray, bit: int, box: tuple[int, int, int, int]) -> StatsA | None:
    """Statistics of `bit` in label A within `box` (x0, y0, x1, y1 inclusive); None if no pixel has it."""
    x0, y0, x1, y1 = box
    sub = ((label_a[y0:y1 + 1, x0:x1 + 1] & bit) != 0).astype(np.uint8)
    m = cv2.moments(sub, binaryImage=True)
    area = int(round(m["m00"]))
    if area == 0:
        return None
    cols = np.flatnonzero(sub.any(axis=0))
    rows = np.flatnonzero(sub.any(axis=1))
    tight = (x0 + int(cols[0]), y0 + int(rows[0]), x0 + int(cols[-1]), y0 + int(rows[-1]))
    cx, cy = m["m10"] / area, m["m01"] / area
    a, b, c = m["mu20"] / area, m["mu11"] / area, m["mu02"] / area
    # a pixel is a unit square: add its own variance 1/12 along each axis
    a, c = a + 1 / 12, c + 1 / 12
    root = math.sqrt(max(0.0, ((a - c) / 2) ** 2 + b * b))
    lmax, lmin = (a + c) / 2 + root, max(0.0, (a + c) / 2 - root)
    angle = 0.5 * math.atan2(2 * b, a - c)  # major axis from the x axis (rows grow downwards: sign irrelevant)
    return StatsA(area, x0 + cx, y0 + cy, tight, 4 * math.sqrt(lmax), 4 * math.sqrt(lmin),
                  math.sqrt(12 * lmax), math.sqrt(12 * lmin), abs(angle))


def count_in_box(label_a: np.ndarray, bit: int, box: tuple[float, float, float, float]) -> tuple[int, int]:
    """(pixels with `bit`, pixels of the box inside the image) in the box (x0, y0, x1, y1 inclusive,
    rounded, clipped to the image)."""
    h, w = label_a.shape
    x0, y0 = max(0, int(round(box[0]))), max(0, int(round(box[1])))
    x1, y1 = min(w - 1, int(round(box[2]))), min(h - 1, int(round(box[3])))
    if x1 < x0 or y1 < y0:
        return 0, 0
    sub = label_a[y0:y1 + 1, x0:x1 + 1]
    return int(np.count_nonzero(sub & bit)), int(sub.size)
