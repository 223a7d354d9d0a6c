"""The Vision module: one camera frame in, label images and percepts out, written to vcm.

    vision = Vision(load_vision_params())            # colortable and detectors from configs/vision/
    result = vision.process("top", t, yuyv, transform)   # VisionFrame + each table's values
    vision.publish(blackboard, result, select=0, count=n, headAngles=(yaw, pitch), ...)

What it does per frame (UPenn's Vision.update, reference §9): label A and B through the
colortable (`VisionFrame.make`), then every enabled detector of `DETECTORS`, each percept's
`to_vcm()` into its table. The cognition loop (runtime/cognition.py) captures the frame and calls
it; it never touches the ports itself.

Detectors plug in by name: `DETECTORS` maps a name to (module, detect function, params loader
names, tables); `vision.toml`'s `detectors` says which run. The contract (runtime/vision/frame.py):
`detect_x(frame, params) -> percept` with `percept.to_vcm()` giving exactly the fields of its
table (runtime/shm/tables.py lists them), or `percept.vcm_tables()` giving `{table: fields}` for a
detector of several tables (lines and corners).

Bad input never stops the loop:
- a detector that raises on a frame: its tables are cleared for that frame, `vcm.status.errors`
  counts it, `vcm.status.lastError` and the log say which detector and what, and the loop goes on;
- a colortable of the wrong size (or unreadable): `load_colortable` returns one message naming the
  file and vision keeps its previous table; a missing default table means an all-zero table (no
  colour: nothing is detected) and one warning;
- a truncated frame (not the camera's (H, 2W) uint8 shape): the frame is skipped with a message
  (`process` returns None and `vcm.status.skipped` counts it).

Percept tables are rewritten whole each frame (fields a percept does not give are 0), so a
reader never mixes two frames' detections.

Debug output only when someone looks: `on_result` (None unless a viewer attached one, e.g. the
dashboard's ring buffer, server/vision_debug.py) is called at the end of `publish` with the
frame's `VisionResult` (labels, percepts and their rejected candidates) and the image fields.
Rejected candidates cost the detectors one bounded list append each (frame.MAX_REJECTIONS).
"""
from __future__ import annotations

import importlib
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal, Mapping

import numpy as np
from pydantic import Field, field_validator

from runtime.config import ConfigError, Strict, load_config
from runtime.ports import CameraInfo
from runtime.shm.tables import get_table
from runtime.vision.colortable import LUT_SIZE, Colortable, ColortableError
from runtime.vision.frame import SCALE_B, VisionFrame
from runtime.vision.head_transform import HeadTransform
from runtime.vision.shm_image import publish_image

log = logging.getLogger(__name__)

READS: tuple[str, ...] = ()
PERCEPT_TABLES = ("vcm.ball", "vcm.goal", "vcm.line", "vcm.corner", "vcm.spot")
WRITES = ("vcm.image", "vcm.status") + PERCEPT_TABLES

VISION_DIR = Path(__file__).resolve().parents[2] / "configs" / "vision"
DEFAULT_PARAMS = VISION_DIR / "vision.toml"
_MISSING_WARNED: set[Path] = set()


@dataclass(frozen=True)
class DetectorSpec:
    """Where a detector lives: `module.function(frame, params)`, its params loader (the first of
    `loaders` the module has; called with no argument: the default file) and its tables."""

    module: str
    function: str
    loaders: tuple[str, ...]
    tables: tuple[str, ...]


# The detectors vision knows, in the order they run (UPenn: ball, goal, line, corner, spot).
DETECTORS: dict[str, DetectorSpec] = {
    "ball": DetectorSpec("runtime.vision.detect_ball", "detect_ball", ("load_ball_params",), ("vcm.ball",)),
    "goal": DetectorSpec("runtime.vision.detect_goal", "detect_goal", ("load_goal_params",), ("vcm.goal",)),
    "lines": DetectorSpec("runtime.vision.detect_lines", "detect_lines",
                          ("load_lines_params",), ("vcm.line", "vcm.corner")),
    "spot": DetectorSpec("runtime.vision.detect_spot", "detect_spot", ("load_spot_params",), ("vcm.spot",)),
}


class VisionParams(Strict):
    """configs/vision/vision.toml: the cognition loop's rate, camera alternation, colortable and detectors."""

    maxFPS: float = Field(30.0, ge=1.0, le=100.0, description=(
        "highest cognition rate (UPenn Config.vision.maxFPS); on the 10 ms tick grid the loop runs "
        "every round(100 / maxFPS) ticks: 30 -> every 3rd tick (33.3 Hz)"), json_schema_extra={"unit": "Hz"})
    switchFreq: int = Field(2, ge=1, le=100, description=(
        "with vcm.camera.command = -1 (automatic), frames processed on one camera before switching "
        "to the other (UPenn 2013: 2, i.e. top, top, bottom, bottom, ...)"), json_schema_extra={"unit": "frames"})
    cameraCommand: Literal[-1, 0, 1] = Field(-1, description=(
        "initial vcm.camera.command: -1 alternate top/bottom, 0 top only, 1 bottom only "
        "(behaviour or the dashboard may change it in shm at any time)"))
    colortable: str = Field("colortable.raw", description=(
        "colortable file (UPenn .raw, 262144 bytes), relative to configs/vision or absolute"))
    detectors: list[str] = Field(default_factory=lambda: list(DETECTORS), description=(
        f"detectors that run, in this order; known: {', '.join(DETECTORS)}"))
    perception: Literal["vision", "oracle"] = Field("vision", description=(
        "percept source of a cognition loop built without one: vision (detectors on the camera "
        "image) or oracle (ground truth; a scene's `perception` overrides this)"))

    @field_validator("detectors")
    @classmethod
    def _known(cls, v: list[str]) -> list[str]:
        bad = [d for d in v if d not in DETECTORS]
        if bad:
            raise ValueError(f"unknown detector {', '.join(map(repr, bad))}; detectors: {', '.join(DETECTORS)}")
        if len(set(v)) != len(v):
            raise ValueError("a detector is listed twice")
        return v

    @property
    def period_ticks(self) -> int:
        """Main-loop ticks (10 ms) between two cognition frames."""
        return max(1, round(100.0 / self.maxFPS))

    def colortable_path(self) -> Path:
        p = Path(self.colortable)
        return p if p.is_absolute() else VISION_DIR / p


def load_vision_params(path: str | Path = DEFAULT_PARAMS) -> VisionParams:
    return load_config(path, VisionParams)


def cleared(table: str) -> dict[str, Any]:
    """Every field of a percept table at 0 (nothing detected)."""
    schema = get_table(table)
    return {f.name: (np.zeros(f.shape) if f.shape else 0.0) for f in schema.fields}


@dataclass
class VisionResult:
    """One processed frame: the labelled frame and each percept table's values."""

    frame: VisionFrame
    tables: dict[str, dict[str, Any]]  # table -> field -> value (every field of every PERCEPT_TABLE)
    percepts: dict[str, Any] = field(default_factory=dict)  # detector name -> percept (rejections and all)
    errors: list[str] = field(default_factory=list)  # "ball: ValueError: ..." for detectors that raised


@dataclass
class _Detector:
    name: str
    spec: DetectorSpec
    fn: Callable[[VisionFrame, Any], Any]
    params: Any


class Vision:
    """Labels and detectors for one robot. Picklable state: the table, the params, the counters."""

    def __init__(self, params: VisionParams | None = None, colortable: Colortable | np.ndarray | None = None,
                 detectors: Mapping[str, tuple[Callable[[VisionFrame, Any], Any], Any]] | None = None):
        """`colortable`: a table to use instead of the params' file. `detectors`: name -> (function,
        params) to use instead of importing `DETECTORS` (tests; a name must be one of DETECTORS)."""
        self.params = params or VisionParams()
        self.frames = 0
        self.skipped = 0
        self.errors = 0
        self.last_error = ""
        self.message = ""
        self.colortable_name = "none (all-zero table)"
        self.lut = np.zeros(LUT_SIZE, np.uint8)
        self.on_result: Callable[[VisionResult, Mapping[str, Any]], None] | None = None  # a viewer's hook
        if colortable is not None:
            self.lut = colortable.lut if isinstance(colortable, Colortable) else self._checked_lut(colortable)
            self.colortable_name = str(getattr(colortable, "path", None) or "given table")
        else:
            path = self.params.colortable_path()
            if path.exists():
                msg = self.load_colortable(path)
                if msg:
                    self._warn(f"{msg}; vision runs with an all-zero table (no colour is seen)")
            else:
                self.message = (f"{path}: colortable file not found; vision runs with an all-zero table "
                                f"(no colour is seen) until one is trained (`touchline colortable train`)")
                if path not in _MISSING_WARNED:  # one warning per process, not one per robot
                    _MISSING_WARNED.add(path)
                    log.warning(self.message)
        self.detectors: list[_Detector] = []
        if detectors is not None:
            for name, (fn, p) in detectors.items():
                self.detectors.append(_Detector(name, DETECTORS[name], fn, p))
        else:
            for name in self.params.detectors:
                det = self._import(name, DETECTORS[name])
                if det is not None:
                    self.detectors.append(det)

    # ------------------------------------------------------------ set-up
    def _warn(self, msg: str) -> None:
        self.message = msg
        log.warning(msg)

    @staticmethod
    def _checked_lut(lut: np.ndarray) -> np.ndarray:
        arr = np.asarray(lut)
        if arr.dtype != np.uint8 or arr.size != LUT_SIZE:
            raise ColortableError(f"a colortable needs {LUT_SIZE} uint8 entries, got {arr.size} {arr.dtype}")
        return np.ascontiguousarray(arr.reshape(LUT_SIZE))

    def load_colortable(self, path: str | Path) -> str | None:
        """Use the colortable in `path`. On any problem (missing, wrong size, bad side file) return
        the one message naming the file and keep the previous table; None when loaded."""
        try:
            table = Colortable.read(path)
        except ColortableError as err:
            msg = f"{err}; vision keeps its previous colortable ({self.colortable_name})"
            self._warn(msg)
            return msg
        self.lut = table.lut
        self.colortable_name = str(path)
        return None

    def _import(self, name: str, spec: DetectorSpec) -> _Detector | None:
        module = importlib.import_module(spec.module)
        fn = getattr(module, spec.function, None)
        loader = next((getattr(module, n) for n in spec.loaders if hasattr(module, n)), None)
        if fn is None or loader is None:
            self._warn(f"vision: {spec.module} lacks {spec.function} or a params loader "
                       f"({' / '.join(spec.loaders)}); detector {name} is off")
            return None
        try:
            params = loader()
        except ConfigError as err:
            self._warn(f"vision: detector {name} is off: {err}")
            return None
        return _Detector(name, spec, fn, params)

    @property
    def detector_names(self) -> list[str]:
        return [d.name for d in self.detectors]

    # ------------------------------------------------------------ per frame
    def process(self, camera: CameraInfo | str, time_s: float, yuyv: np.ndarray,
                transform: HeadTransform) -> VisionResult | None:
        """Label one frame and run the detectors. None (and a message) for a frame that is not the
        camera's (H, 2W) uint8 image, e.g. a truncated one."""
        info = camera if isinstance(camera, CameraInfo) else transform.camera
        name = info.name
        want = (info.height, 2 * info.width)
        shape = getattr(yuyv, "shape", None)
        if not isinstance(yuyv, np.ndarray) or yuyv.dtype != np.uint8 or shape != want:
            got = f"{shape} {yuyv.dtype}" if isinstance(yuyv, np.ndarray) else type(yuyv).__name__
            self.skipped += 1
            self._warn(f"vision: {name} frame at t={time_s:.2f} s skipped: expected a {want} uint8 YUYV "
                       f"frame ({info.width}x{info.height}), got {got}")
            return None
        frame = VisionFrame.make(name, time_s, yuyv, self.lut, transform)
        tables = {t: cleared(t) for t in PERCEPT_TABLES}
        result = VisionResult(frame, tables)
        for det in self.detectors:
            try:
                percept = det.fn(frame, det.params)
                # a detector of several tables (lines and corners) says which fields go where
                out = percept.vcm_tables() if hasattr(percept, "vcm_tables") else percept.to_vcm()
                values = self._split(det, out)
            except Exception as err:  # noqa: BLE001 - one detector's bug must not stop vision
                for t in det.spec.tables:
                    tables[t] = cleared(t)
                msg = f"{det.name}: {type(err).__name__}: {err}"
                self.errors += 1
                self.last_error = f"t={time_s:.2f} s {name}: {msg}"
                result.errors.append(msg)
                log.warning("vision: detector %s raised on the %s frame at t=%.2f s (its tables are cleared "
                            "for this frame)", det.name, name, time_s, exc_info=True)
                continue
            result.percepts[det.name] = percept
            for t, v in values.items():
                tables[t].update(v)
        self.frames += 1
        return result

    @staticmethod
    def _split(det: _Detector, out: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
        """A percept's to_vcm() as table -> fields, checked against the tables' schemas."""
        if out and all(k in det.spec.tables for k in out):
            per_table = {k: dict(v) for k, v in out.items()}
        elif len(det.spec.tables) == 1:
            per_table = {det.spec.tables[0]: dict(out)}
        else:
            raise ValueError(f"to_vcm() of a detector of {', '.join(det.spec.tables)} must return "
                             f"{{table: fields}}, got fields {sorted(out)}")
        for t, v in per_table.items():
            schema = get_table(t)
            unknown = [k for k in v if k not in schema]
            if unknown:
                raise KeyError(f"{t} has no field {', '.join(unknown)}; fields: {', '.join(schema.field_names)}")
        return per_table

    # ------------------------------------------------------------ shared memory
    def status(self) -> dict[str, Any]:
        return {"frames": self.frames, "skipped": self.skipped, "errors": self.errors,
                "lastError": self.last_error[:256], "colortable": self.colortable_name[-256:],
                "message": self.message[:256]}

    def publish(self, blackboard, result: VisionResult | None, **image_fields: Any) -> None:
        """Write a processed frame to the blackboard: vcm.image (buffers + `image_fields`), every
        percept table, vcm.status. With `result` None (a skipped frame) only vcm.status changes."""
        if result is not None:
            f = result.frame
            publish_image(blackboard["vcm.image"], f.yuyv, f.label_a, f.label_b, SCALE_B, **image_fields)
            for t, values in result.tables.items():
                blackboard[t].write_many(values)
        blackboard["vcm.status"].write_many(dict(self.status(), oracle=0, source="vision",
                                                 **({"time": result.frame.time_s} if result else {})))
        hook = self.on_result
        if hook is not None and result is not None:
            hook(result, image_fields)
