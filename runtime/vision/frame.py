"""What every detector gets and gives back: one labelled camera frame, and rejected candidates.

    frame = VisionFrame.make("top", time_s, yuyv, lut, transform)   # labels A and B, colour counts
    percept = detect_ball(frame, params.ball)                      # runtime/vision/detect_*.py
    percept.rejected                                               # [Rejection("fill rate", 0.21, ">=", 0.35, box)]

Coordinates: label A pixels are (column, row) from the top-left, one per YUYV pixel pair on
every other row (`SCALE_A` = 2 image pixels per label A pixel); label B pixels are `SCALE_B` = 4
label A pixels wide and high. `transform` (runtime/vision/head_transform.py) projects pixels
with `scale=SCALE_A` for label A and `scale=SCALE_A * SCALE_B` for label B. Positions of
percepts are in the robot's ground frame (below the torso, x forward, y left, z up, metres), as
UPenn's vcm `v` vectors.

A detector never raises on a bad frame: the vision module catches, logs and clears that
detector's percept for the frame (issue: a detector that raises on one frame logs it and the
loop goes on).
"""
from __future__ import annotations

import dataclasses
import math
import operator

import numpy as np

from runtime.vision.head_transform import HeadTransform
from runtime.vision.label import color_count, label_a, label_b
from runtime.vision.labels import Label

SCALE_A = 2  # image pixels per label A pixel (and rows: every other row)
SCALE_B = 4  # label A pixels per label B pixel

MAX_REJECTIONS = 32  # per detector and frame: a noisy frame cannot make a detector's list (and the stream) grow

_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq,
        "in": None}


@dataclasses.dataclass(frozen=True)
class Rejection:
    """A candidate a check turned down: which check, its value and the limit it had to meet.

    `need` is the comparison the value had to pass (`value need limit`, e.g. fill rate >= 0.35;
    for a range, `need` is "in" and `limit` a (low, high) pair). `box` is the candidate's bounding
    box in label A pixels (x0, y0, x1, y1), for drawing.
    """

    detector: str  # "ball", "goal", "line", "corner", "spot"
    check: str  # "fill rate", "area", "aspect ratio", ...
    value: float
    need: str
    limit: float | tuple[float, float]
    box: tuple[float, float, float, float]

    def text(self) -> str:
        """e.g. "fill rate 0.21 < 0.35" (what the dashboard shows on hover)."""
        if self.need == "in":
            lo, hi = self.limit
            return f"{self.check} {self.value:.3g} outside [{lo:.3g}, {hi:.3g}]"
        failed = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "==": "!="}[self.need]
        return f"{self.check} {self.value:.3g} {failed} {self.limit:.3g}"


def check(rejected: list[Rejection], detector: str, name: str, value: float, need: str,
          limit: float | tuple[float, float], box) -> bool:
    """Apply one check; on failure record it in `rejected` (the first MAX_REJECTIONS of a list)
    and return False.

        if not check(out, "ball", "fill rate", fill, ">=", p.min_fill, box): continue
    """
    value = float(value)
    if need == "in":
        lo, hi = limit
        ok = lo <= value <= hi
    else:
        ok = _OPS[need](value, limit)
    if not ok or math.isnan(value):
        if len(rejected) < MAX_REJECTIONS:
            rejected.append(Rejection(detector, name, value, need, limit, tuple(float(b) for b in box)))
        return False
    return True


@dataclasses.dataclass
class VisionFrame:
    camera: str  # "top" or "bottom"
    time_s: float  # capture time (Body clock)
    yuyv: np.ndarray  # (H, 2W) uint8
    label_a: np.ndarray  # (H/2, W/2) uint8 label bits
    label_b: np.ndarray  # (H/8, W/8) uint8, OR of 4x4 label A blocks
    transform: HeadTransform
    counts: dict[Label, int]  # label A pixels per label bit

    @classmethod
    def make(cls, camera: str, time_s: float, yuyv: np.ndarray, lut, transform: HeadTransform) -> "VisionFrame":
        a = label_a(yuyv, lut)
        b = label_b(a, SCALE_B)
        return cls(camera, time_s, yuyv, a, b, transform, color_count(a))

    def below_horizon(self, margin_px: float = 0.0) -> np.ndarray:
        """(H/2, W/2) bool: label A pixels more than `margin_px` rows below the horizon (the ground)."""
        h, w = self.label_a.shape
        horizon = self.transform.horizon_row(np.arange(w, dtype=float), SCALE_A)
        with np.errstate(invalid="ignore"):
            return np.arange(h, dtype=float)[:, None] > horizon[None, :] + margin_px

    @property
    def size_a(self) -> tuple[int, int]:
        """(width, height) of label A."""
        return self.label_a.shape[1], self.label_a.shape[0]
