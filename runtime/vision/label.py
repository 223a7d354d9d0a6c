"""Label images A and B from a YUYV frame and a colortable (the paper's §3, reference §9 and §12).

- `label_a(yuyv, lut)`: one label per YUYV macropixel (horizontal pixel pair, looked up with its
  first Y, its U and its V), every other row skipped (rows 0, 2, 4, ...): 640×480 → 320×240,
  320×240 → 160×120.
- `label_b(label_a, scale=4)`: bitwise OR over scale×scale blocks: 320×240 → 80×60, 160×120 →
  40×30. UPenn's code ORs (`block_bitor`); the paper says XOR (reference §12); we follow the code.
- `color_count(label_a)`: pixels per label bit, for the detectors' pre-checks.

All vectorised: a 640×480 frame's label A is a handful of whole-array integer operations and one
gather (`np.take`); label B ORs four rows, then the four bytes of each 32-bit word.
"""
from __future__ import annotations

import threading
from typing import Union

import numpy as np

from .colortable import LUT_SIZE, Colortable
from .labels import LABELS, Label

LutLike = Union[Colortable, np.ndarray]


def _lut_array(lut: LutLike) -> np.ndarray:
    arr = lut.lut if isinstance(lut, Colortable) else np.asarray(lut)
    if arr.dtype != np.uint8 or arr.size != LUT_SIZE:
        raise ValueError(f"a colortable needs {LUT_SIZE} uint8 entries, got {arr.size} {arr.dtype}")
    return arr.reshape(LUT_SIZE)


def check_yuyv(yuyv: np.ndarray) -> tuple[int, int]:
    """(width, height) in pixels of a packed YUYV frame (H, 2W) uint8; ValueError if it is not one."""
    if not isinstance(yuyv, np.ndarray) or yuyv.dtype != np.uint8 or yuyv.ndim != 2:
        got = f"{yuyv.shape} {yuyv.dtype}" if isinstance(yuyv, np.ndarray) else type(yuyv).__name__
        raise ValueError(f"a YUYV frame is an (H, 2W) uint8 array, got {got}")
    h, w2 = yuyv.shape
    if w2 % 4 or h % 2:
        raise ValueError(f"a YUYV frame needs 4-byte pixel pairs and an even number of rows, got shape {yuyv.shape}")
    return w2 // 2, h


_local = threading.local()


def _scratch(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-thread work buffers for one frame size: fresh 300 KB temporaries each frame would cost
    more in page faults (glibc maps large blocks anew) than the arithmetic itself."""
    cache = getattr(_local, "bufs", None)
    if cache is None:
        cache = _local.bufs = {}
    bufs = cache.get(shape)
    if bufs is None:
        h, w2 = shape
        rows = np.empty((h // 2, w2), np.uint8)
        bufs = cache[shape] = (rows, np.empty((h // 2, w2 // 4), np.uint32), np.empty((h // 2, w2 // 4), np.uint32))
    return bufs


def label_a(yuyv: np.ndarray, lut: LutLike, out: np.ndarray | None = None) -> np.ndarray:
    """Label image A, (H/2, W/2) uint8, of a YUYV frame (H, 2W) uint8 (see the module doc).

    `out` (optional) receives the result, e.g. a view of a shared-memory buffer."""
    w, h = check_yuyv(yuyv)
    table = _lut_array(lut)
    rows, idx, t = _scratch(yuyv.shape)
    # Every other row, copied contiguous (whole-array integer ops on a strided view are ~5x slower).
    np.copyto(rows, yuyv[::2])
    # One little-endian 32-bit word per pixel pair: Y0 bits 0-7, U 8-15, Y1 16-23, V 24-31.
    words = rows.view("<u4")
    np.right_shift(words, 26, out=idx)  # V >> 2  -> index bits 0..5
    np.bitwise_and(words, 0xFC, out=t)
    t <<= 10
    idx |= t                            # Y0 >> 2 -> bits 12..17
    np.right_shift(words, 4, out=t)
    t &= 0xFC0
    idx |= t                            # U >> 2  -> bits 6..11
    if out is None:
        return np.take(table, idx)
    if out.shape != idx.shape or out.dtype != np.uint8:
        raise ValueError(f"label_a out must be {idx.shape} uint8, got {out.shape} {out.dtype}")
    np.take(table, idx, out=out)
    return out


def label_b(label_a: np.ndarray, scale: int = 4, out: np.ndarray | None = None) -> np.ndarray:
    """Label image B: bitwise OR of `label_a` over scale×scale blocks, (H/scale, W/scale) uint8.

    Rows and columns that do not fill a whole block at the bottom/right edge are dropped."""
    a = np.asarray(label_a)
    if a.dtype != np.uint8 or a.ndim != 2:
        raise ValueError(f"label A is an (H, W) uint8 array, got {a.shape} {a.dtype}")
    if scale < 1:
        raise ValueError(f"scale must be >= 1, got {scale}")
    hb, wb = a.shape[0] // scale, a.shape[1] // scale
    a = a[:hb * scale, :wb * scale]
    if scale == 4 and a.flags.c_contiguous:
        # OR the four rows of each block as 32-bit words (4 labels each), then the word's 4 bytes.
        words = a.view("<u4").reshape(hb, 4, wb)
        w = words[:, 0] | words[:, 1]
        w |= words[:, 2]
        w |= words[:, 3]
        w |= w >> 16
        w |= w >> 8
        res = (w & 0xFF).astype(np.uint8)
    else:
        res = np.bitwise_or.reduce(a.reshape(hb, scale, wb, scale), axis=(1, 3))
    if out is None:
        return res
    if out.shape != res.shape or out.dtype != np.uint8:
        raise ValueError(f"label_b out must be {res.shape} uint8, got {out.shape} {out.dtype}")
    out[...] = res
    return out


def color_count(label: np.ndarray) -> dict[Label, int]:
    """Per label bit the number of pixels that have it set (a pixel with two bits counts for both).

    `color_count(a)[ORANGE]` is UPenn's orange pre-check count."""
    hist = np.bincount(np.asarray(label, np.uint8).ravel(), minlength=256)
    values = np.arange(256)
    return {lb: int(hist[(values & lb) != 0].sum()) for lb in LABELS}
