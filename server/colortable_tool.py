"""The colortable tool behind the dashboard's Colortable panel: mark colours on frozen frames, train, save.

    ed = ColortableEditor(store)                    # store: the named tables (ColortableStore)
    ed.add_region(rec, x, y, threshold=12, label="orange")   # rec: a server.vision_debug.VisionRecord
    ed.add_rect(rec, (x0, y0, x1, y1), "field")
    ed.lut                                          # the table so far: (262144,) uint8
    ed.undo(); ed.redo()
    ed.save("lab_tuesday")                          # <dir>/lab_tuesday.raw + .toml, atomically, old ones as .bak

A *stroke* is one user action: the Y, U, V of the pixels it took and the class they get (a label, or
"clear" = background: no colour). The table is retrained from all strokes after each change with the
Gaussian-mixture / Bayes training of runtime/vision/train.py (its seeds grown by `grow_threshold`, a
mixture per class, every bin to the likeliest class), with a uniform prior: a click's pixel count says
how big a region was, not how common its colour is. Bins the training leaves unknown keep the value of
the table the edit started from (empty, or a loaded one), so marking one class on top of a loaded
table changes only the bins that class (or "clear") wins.

Region growing: from the clicked pixel, the 4-connected pixels whose Y, U and V each lie within
`threshold` of the clicked pixel's (cv2.floodFill with a fixed range on the per-pixel YUV image).
Both ways take at most MAX_STROKE_SAMPLES pixels (seeded subsample).

Names: a table is addressed by name only (NAME_PATTERN); it lives in the store's directory
(`TOUCHLINE_COLORTABLE_DIR`, else configs/vision). Anything wrong raises ToolError with one message and
changes nothing.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from runtime.vision.colortable import LUT_SIZE, Colortable, ColortableError
from runtime.vision.labels import BY_NAME, NAMES, label_to_rgb
from runtime.vision.train import train

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs" / "vision"
DIR_ENV = "TOUCHLINE_COLORTABLE_DIR"
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"
CLEAR = "clear"
CLASSES = tuple(NAMES.values()) + (CLEAR,)
MAX_STROKE_SAMPLES = 8_000
MAX_THRESHOLD = 64
HISTORY = 200  # strokes kept for undo
# runtime.vision.train.train keywords for interactive training (see the module doc)
TRAIN_OPTIONS = {"prior": "uniform", "components": 2, "grow_threshold": 8.0, "min_seed_count": 1,
                 "min_likelihood_ratio": 0.05, "max_samples": 2500}


class ToolError(ValueError):
    """A request the tool refuses; `status` is the HTTP status it maps to (404 or 422 or 409)."""

    def __init__(self, message: str, status: int = 422):
        super().__init__(message)
        self.status = status


def check_name(name: object) -> str:
    if not isinstance(name, str) or not re.match(NAME_PATTERN, name):
        raise ToolError(f"colortable name {name!r} is not allowed: tables are addressed by name only "
                        f"(1-64 letters, digits, _ or -, starting with a letter or digit; no path, no extension)")
    return name


class ColortableStore:
    """The named colortables in one directory: `<name>.raw` with its `.toml` side file."""

    def __init__(self, directory: str | Path | None = None):
        self.dir = Path(directory or os.environ.get(DIR_ENV) or CONFIG_DIR)

    def path(self, name: str) -> Path:
        return self.dir / f"{check_name(name)}.raw"

    def names(self) -> list[str]:
        return sorted(p.stem for p in self.dir.glob("*.raw") if re.match(NAME_PATTERN, p.stem))

    def read(self, name: str) -> Colortable:
        p = self.path(name)
        if not p.exists():
            raise ToolError(f"no colortable named {name!r}; tables: {', '.join(self.names()) or 'none'}", 404)
        try:
            return Colortable.read(p)
        except ColortableError as err:
            raise ToolError(f"colortable {name!r} cannot be loaded: {str(err).replace(str(self.dir) + os.sep, '')}") from None

    def write(self, name: str, table: Colortable, source: str) -> Path:
        p = self.path(name)
        self.dir.mkdir(parents=True, exist_ok=True)
        return table.write(p, source=source, keep_backup=True)


@dataclass(frozen=True)
class Stroke:
    label: str         # a label name, or "clear"
    kind: str          # "region" or "rect"
    where: str         # "blue1 frame 812 (320, 400) ±12"
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray

    @property
    def bit(self) -> int:
        return 0 if self.label == CLEAR else int(BY_NAME[self.label])


def yuv_image(yuyv: np.ndarray) -> np.ndarray:
    """(H, 2W) YUYV -> (H, W, 3) uint8 per-pixel Y, U, V (each pixel its own Y and the pair's U, V)."""
    h, w2 = yuyv.shape
    quad = yuyv.reshape(h, w2 // 4, 4)
    out = np.empty((h, w2 // 2, 3), np.uint8)
    out[:, 0::2, 0], out[:, 1::2, 0] = quad[:, :, 0], quad[:, :, 2]
    out[:, :, 1] = np.repeat(quad[:, :, 1], 2, axis=1)
    out[:, :, 2] = np.repeat(quad[:, :, 3], 2, axis=1)
    return out


def label_a_of(yuyv: np.ndarray, lut: np.ndarray) -> np.ndarray:
    from runtime.vision.label import label_a

    return label_a(yuyv, lut)


def label_png(label: np.ndarray) -> bytes:
    """A label image as a PNG in the labels' display colours (runtime/vision/labels.py COLORS)."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(label_to_rgb(label), cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


class ColortableEditor:
    """One editing session (module doc). Not thread-safe: the router serialises calls with a lock."""

    def __init__(self, store: ColortableStore):
        self.store = store
        self.new()

    # ------------------------------------------------------------ state
    def new(self, base: Colortable | None = None, base_name: str | None = None) -> None:
        self.base = base.lut.copy() if base is not None else np.zeros(LUT_SIZE, np.uint8)
        self.base_name = base_name
        self.strokes: list[Stroke] = []
        self.redo_stack: list[Stroke] = []
        self.lut = self.base.copy()
        self.version = getattr(self, "version", 0) + 1
        self.saved_as: str | None = None

    def state(self) -> dict:
        samples: dict[str, int] = {}
        for s in self.strokes:
            samples[s.label] = samples.get(s.label, 0) + int(s.y.size)
        entries = Colortable(self.lut).entries()
        return {"version": self.version, "base": self.base_name, "strokes": len(self.strokes),
                "undo": len(self.strokes), "redo": len(self.redo_stack), "samples": samples,
                "entries": entries, "empty_entries": int((self.lut == 0).sum()), "classes": list(CLASSES),
                "last": self.strokes[-1].where if self.strokes else None, "saved_as": self.saved_as}

    # ------------------------------------------------------------ strokes
    @staticmethod
    def _label(label: object) -> str:
        if label not in CLASSES:
            raise ToolError(f"unknown class {label!r}; classes: {', '.join(CLASSES)}")
        return str(label)

    @staticmethod
    def _inside(rec, x: object, y: object) -> tuple[int, int]:
        w, h = rec.width, rec.height
        if not (isinstance(x, int) and isinstance(y, int)) or not (0 <= x < w and 0 <= y < h):
            raise ToolError(f"pixel ({x}, {y}) is outside the {w}×{h} image of {rec.robot} frame {rec.seq} "
                            f"(x 0..{w - 1}, y 0..{h - 1})")
        return x, y

    def _take(self, label: str, kind: str, where: str, yuv: np.ndarray, mask: np.ndarray) -> Stroke:
        pts = yuv[mask]
        if len(pts) > MAX_STROKE_SAMPLES:
            rng = np.random.default_rng([len(self.strokes), len(pts)])
            pts = pts[rng.choice(len(pts), MAX_STROKE_SAMPLES, replace=False)]
        stroke = Stroke(label, kind, where, pts[:, 0].copy(), pts[:, 1].copy(), pts[:, 2].copy())
        self._apply(self.strokes + [stroke])
        self.redo_stack.clear()
        return stroke

    def add_region(self, rec, x: int, y: int, threshold: float, label: str) -> Stroke:
        label = self._label(label)
        x, y = self._inside(rec, x, y)
        if not isinstance(threshold, (int, float)) or not 0 <= threshold <= MAX_THRESHOLD:
            raise ToolError(f"threshold must be a number from 0 to {MAX_THRESHOLD} (8-bit Y, U, V), got {threshold!r}")
        yuv = yuv_image(rec.yuyv)
        h, w = yuv.shape[:2]
        mask = np.zeros((h + 2, w + 2), np.uint8)
        t = (int(threshold),) * 3
        cv2.floodFill(yuv.copy(), mask, (x, y), (0, 0, 0), t, t,
                      4 | cv2.FLOODFILL_FIXED_RANGE | cv2.FLOODFILL_MASK_ONLY | (1 << 8))
        region = mask[1:-1, 1:-1].astype(bool)
        where = f"{rec.robot} frame {rec.seq} ({x}, {y}) ±{int(threshold)}: {int(region.sum())} px"
        return self._take(label, "region", where, yuv, region)

    def add_rect(self, rec, box: tuple[int, int, int, int], label: str) -> Stroke:
        label = self._label(label)
        x0, y0, x1, y1 = box
        self._inside(rec, x0, y0)
        self._inside(rec, x1, y1)
        x0, x1 = sorted((x0, x1))
        y0, y1 = sorted((y0, y1))
        yuv = yuv_image(rec.yuyv)
        mask = np.zeros(yuv.shape[:2], bool)
        mask[y0:y1 + 1, x0:x1 + 1] = True
        where = f"{rec.robot} frame {rec.seq} box ({x0}, {y0})-({x1}, {y1}): {int(mask.sum())} px"
        return self._take(label, "rect", where, yuv, mask)

    def undo(self) -> Stroke:
        if not self.strokes:
            raise ToolError("nothing to undo", 409)
        last = self.strokes[-1]
        self._apply(self.strokes[:-1])
        self.redo_stack.append(last)
        return last

    def redo(self) -> Stroke:
        if not self.redo_stack:
            raise ToolError("nothing to redo", 409)
        stroke = self.redo_stack[-1]
        self._apply(self.strokes + [stroke])
        self.redo_stack.pop()
        return stroke

    def _apply(self, strokes: list[Stroke]) -> None:
        """Retrain from `strokes`; only on success does the editor take them (a failure changes nothing)."""
        lut = self.base.copy()
        if strokes:
            y = np.concatenate([s.y for s in strokes])
            u = np.concatenate([s.u for s in strokes])
            v = np.concatenate([s.v for s in strokes])
            c = np.concatenate([np.full(s.y.size, s.bit, np.int16) for s in strokes])
            bits = {b: b for b in np.unique(c).tolist()}
            if any(b != 0 for b in bits):
                result = train(y, u, v, c, bits, seed=0, **TRAIN_OPTIONS)
                lut[result.assigned] = result.colortable.lut[result.assigned]
            else:  # only "clear": the bins those pixels hit lose their colour
                from runtime.vision.colortable import lut_index

                lut[lut_index(y, u, v)] = 0
        self.strokes = strokes[-HISTORY:]
        self.lut = lut
        self.version += 1

    # ------------------------------------------------------------ files
    def load(self, name: str) -> None:
        table = self.store.read(name)  # ToolError before anything changes
        self.new(table, name)

    def save(self, name: str) -> Path:
        check_name(name)
        if not self.strokes and self.base_name is None:
            raise ToolError("the training set is empty: mark some pixels (click or drag on a frozen frame) "
                            "or load a table before saving")
        source = (f"colortable tool: {len(self.strokes)} strokes"
                  + (f" on top of {self.base_name}" if self.base_name else " from an empty table"))
        path = self.store.write(name, Colortable(self.lut.copy()), source)
        self.saved_as = name
        return path

    def table(self) -> Colortable:
        return Colortable(self.lut.copy())
