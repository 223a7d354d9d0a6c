"""Keyframe motions: the file format, its schema, load/save and interpolation.

One TOML file per motion in `keyframes/`. Joints by name, angles in degrees, one table per frame:

    name = "stand"
    description = "from anywhere upright to the walk-ready stance"
    stiffness = 1.0                       # optional default for every frame (0..1; 1 if left out)

    [[frames]]
    duration_s = 0.8                      # time to reach this frame from the previous one
    interpolation = "cosine"              # "linear" or "cosine" (smooth start and stop)
    note = "bend the knees"               # optional, free text (TOML comments are not kept)
    stiffness = { all = 1.0, larm = 0.4 } # optional: a number, or all / limb groups / joints
    [frames.angles_deg]
    LKneePitch = 40.0
    ...

A frame may leave joints out: they keep the previous frame's target (in the first frame, the
position measured when the motion starts). Stiffness keys are `all`, the limb groups of
`runtime.nao.GROUPS` (head, larm, lleg, rleg, rarm) or joint names; a joint beats its group and
a group beats `all`. A frame without stiffness keeps the previous frame's.

`load_motion`/`save_motion` validate through the pydantic models below (`MotionSchema`, a list of
`FrameSchema`) and `runtime.config.problems_of`, the path of every other parameter file: every
problem is one line naming the file, the frame (1-based, as the editor shows it), the joint or
key and the allowed range, e.g.

    wave.toml: frame 2: joint RKneePitch: Input should be less than or equal to 121.04 (got 150.0)
        — allowed range [-5.29, 121.04]; unit deg; RKneePitch angle

`dumps_motion` writes a canonical layout, so loading and saving a file written by Touchline gives
the same bytes.
"""
from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args

import numpy as np
from pydantic import Discriminator, Field, Tag, ValidationError, create_model

from runtime.config import (ConfigError, Problem, Strict, joint_angles_model, problems_of, set_fields,
                            write_atomic)
from runtime.nao import GROUPS, JOINT_INDEX, JOINT_NAMES, NUM_JOINTS

PROJECT_ROOT = Path(__file__).resolve().parent.parent.parent
KEYFRAMES_DIR = PROJECT_ROOT / "keyframes"
Interpolation = Literal["linear", "cosine"]
INTERPOLATIONS: tuple[str, ...] = get_args(Interpolation)
STIFFNESS_KEYS = ("all", *GROUPS)
MAX_DURATION_S = 60.0
_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


class KeyframeError(ConfigError):
    """A motion file or motion dict is invalid; `str()` lists every problem, one per line.

    `problems` are those lines; `details` the same problems for the editor, each a dict with the
    `message`, the `frame` (1-based, or None), the `joint` and the frame's `key` it concerns.
    """

    def __init__(self, problems: list[str], details: list[dict[str, Any]] | None = None):
        self.problems = problems
        self.details = details if details is not None else [
            {"message": p, "frame": None, "joint": None, "key": None} for p in problems]
        super().__init__("\n".join(problems))


@dataclass
class Frame:
    duration_s: float
    angles_deg: dict[str, float]
    interpolation: str = "linear"
    stiffness: float | dict[str, float] | None = None
    note: str = ""


@dataclass
class KeyframeMotion:
    name: str
    frames: list[Frame]
    description: str = ""
    stiffness: float | None = None  # default for frames until one sets its own

    @property
    def duration_s(self) -> float:
        return float(sum(f.duration_s for f in self.frames))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        if self.stiffness is not None:
            out["stiffness"] = self.stiffness
        frames = []
        for f in self.frames:
            d: dict[str, Any] = {"duration_s": f.duration_s, "interpolation": f.interpolation}
            if f.note:
                d["note"] = f.note
            if f.stiffness is not None:
                d["stiffness"] = dict(f.stiffness) if isinstance(f.stiffness, dict) else f.stiffness
            d["angles_deg"] = dict(f.angles_deg)
            frames.append(d)
        out["frames"] = frames
        return out

    # ------------------------------------------------------------ compiled form for the player
    def targets_rad(self, start_rad: np.ndarray) -> np.ndarray:
        """(n_frames, 22) targets, joints left out holding the previous target."""
        q = np.asarray(start_rad, float).copy()
        out = np.zeros((len(self.frames), NUM_JOINTS))
        for k, f in enumerate(self.frames):
            for name, deg in f.angles_deg.items():
                q[JOINT_INDEX[name]] = math.radians(deg)
            out[k] = q
        return out

    def stiffness_per_frame(self) -> np.ndarray:
        """(n_frames, 22) stiffness in effect during each frame (1.0 until something says else)."""
        s = np.full(NUM_JOINTS, 1.0 if self.stiffness is None else self.stiffness)
        out = np.zeros((len(self.frames), NUM_JOINTS))
        for k, f in enumerate(self.frames):
            if f.stiffness is not None:
                s = stiffness_vector(f.stiffness, s)
            out[k] = s
        return out


def stiffness_vector(spec: float | dict[str, float], base: np.ndarray) -> np.ndarray:
    """22 stiffnesses from a frame's spec: a number, or {all, group, joint: value} (joint wins)."""
    s = np.asarray(base, float).copy()
    if not isinstance(spec, dict):
        s[:] = float(spec)
        return s
    if "all" in spec:
        s[:] = spec["all"]
    for key, value in spec.items():
        if key in GROUPS:
            start, n = GROUPS[key]
            s[start:start + n] = value
    for key, value in spec.items():
        if key in JOINT_INDEX:
            s[JOINT_INDEX[key]] = value
    return s


def blend(h: float, interpolation: str) -> float:
    """Fraction of the way from the previous target at phase h (0..1) of a frame."""
    h = min(max(h, 0.0), 1.0)
    if interpolation == "cosine":
        return 0.5 - 0.5 * math.cos(math.pi * h)
    return h


# ---------------------------------------------------------------- validation (the file's schema)
_GROUP_TITLES = {"head": "the head", "larm": "the left arm", "lleg": "the left leg", "rleg": "the right leg",
                 "rarm": "the right arm"}
_UNIT_INTERVAL = {"ge": 0, "le": 1, "strict": True, "allow_inf_nan": False}

AnglesDeg = joint_angles_model("AnglesDeg", strict=True)

StiffnessTable = create_model(
    "StiffnessTable", __base__=Strict,
    __doc__="A frame's stiffness by all / limb group / joint (a joint beats its group, a group beats all).",
    **{key: (float | None, Field(None, **_UNIT_INTERVAL, description=f"stiffness of {title}"))
       for key, title in [("all", "every joint"), *_GROUP_TITLES.items(), *((j, j) for j in JOINT_NAMES)]})


def _stiffness_kind(value: Any) -> str | None:
    if isinstance(value, (dict, StiffnessTable)):
        return "table"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return "number"
    return None


FrameStiffness = Annotated[
    Union[Annotated[float, Field(**_UNIT_INTERVAL), Tag("number")], Annotated[StiffnessTable, Tag("table")]],
    Discriminator(_stiffness_kind, custom_error_type="stiffness_type",
                  custom_error_message="Input should be a number in [0, 1] or a table of them")]


class FrameSchema(Strict):
    """One [[frames]] table."""

    duration_s: float = Field(..., gt=0.0, le=MAX_DURATION_S, strict=True, allow_inf_nan=False,
                              description="seconds to reach this frame from the previous one",
                              json_schema_extra={"unit": "s"})
    interpolation: Interpolation = Field("linear", description="linear, or cosine (smooth start and stop)")
    note: str = Field("", strict=True, description="free text, kept on save")
    stiffness: FrameStiffness | None = Field(
        None, description="a number in [0, 1], or a table by all / head, larm, lleg, rleg, rarm / joint name; "
                          "left out: the previous frame's")
    angles_deg: AnglesDeg = Field(..., description="a table of joint: degrees; joints left out keep their target",
                                  json_schema_extra={"item": "joint"})


class MotionSchema(Strict):
    """A motion file (or the editor's JSON)."""

    name: str = Field(..., pattern=_NAME.pattern, strict=True,
                      description="1-64 letters, digits, _ or - (the file name without .toml)")
    description: str = Field("", strict=True, description="what the motion does, shown in the editor")
    stiffness: float | None = Field(None, **_UNIT_INTERVAL,
                                    description="default stiffness until a frame sets its own (1 if left out)")
    frames: list[FrameSchema] = Field(..., min_length=1, description="the [[frames]] tables, in order",
                                      json_schema_extra={"item": "frame"})


def _details(problem: Problem) -> dict[str, Any]:
    """Where a problem is, for the editor: the frame (1-based), the frame's key and the joint."""
    loc = problem.loc
    frame = loc[1] + 1 if len(loc) > 1 and loc[0] == "frames" and isinstance(loc[1], int) else None
    key = loc[2] if frame is not None and len(loc) > 2 and loc[2] in FrameSchema.model_fields else None
    joint = next((p for p in reversed(loc[3:]) if p in JOINT_INDEX), None) if key else None
    return {"message": problem.message, "frame": frame, "joint": joint, "key": key}


def motion_from_dict(data: dict[str, Any], source: str = "<motion>") -> KeyframeMotion:
    """Validate a motion given as plain data (a parsed file, or the editor's JSON)."""
    try:
        m = MotionSchema.model_validate(data)
    except ValidationError as err:
        problems = problems_of(err, MotionSchema, source)
        raise KeyframeError([p.message for p in problems], [_details(p) for p in problems]) from None
    frames = [Frame(f.duration_s, set_fields(f.angles_deg), f.interpolation,
                    f.stiffness if f.stiffness is None or isinstance(f.stiffness, float) else set_fields(f.stiffness),
                    f.note) for f in m.frames]
    return KeyframeMotion(m.name, frames, m.description, m.stiffness)


# ---------------------------------------------------------------- files
def motion_path(name: str, directory: str | os.PathLike[str] | None = None) -> Path:
    if not _NAME.match(name):
        raise KeyframeError([f"motion name {name!r} must be 1-64 letters, digits, _ or -"])
    return Path(directory or KEYFRAMES_DIR) / f"{name}.toml"


def list_motions(directory: str | os.PathLike[str] | None = None) -> list[str]:
    return sorted(p.stem for p in Path(directory or KEYFRAMES_DIR).glob("*.toml"))


def load_motion(name_or_path: str | os.PathLike[str], directory: str | os.PathLike[str] | None = None) -> KeyframeMotion:
    """A motion by name (from `keyframes/`) or by path; any problem raises KeyframeError."""
    s = str(name_or_path)
    p = Path(s) if (s.endswith(".toml") or os.sep in s) else motion_path(s, directory)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        known = ", ".join(list_motions(p.parent)) or "(none)"
        raise KeyframeError([f"{p}: file not found; motions in {p.parent}: {known}"]) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise KeyframeError([f"{p}: not valid TOML: {err}"]) from None
    motion = motion_from_dict(data, str(p))
    if motion.name != p.stem:
        raise KeyframeError([f"{p}: name {motion.name!r} differs from the file name {p.stem!r}"])
    return motion


def save_motion(motion: KeyframeMotion | dict[str, Any], directory: str | os.PathLike[str] | None = None,
                path: str | os.PathLike[str] | None = None) -> Path:
    """Validate and write atomically (temp file + rename, previous version kept as .bak)."""
    p = Path(path) if path is not None else None
    source = str(p) if p else str(motion_path(motion["name"] if isinstance(motion, dict) else motion.name, directory))
    m = motion_from_dict(motion.to_dict() if isinstance(motion, KeyframeMotion) else motion, source)
    p = p or motion_path(m.name, directory)
    write_atomic(p, dumps_motion(m))
    return p


def _num(x: float) -> str:
    return repr(float(x))


def _text(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def dumps_motion(motion: KeyframeMotion) -> str:
    """Canonical TOML: fixed key order, joints in UPenn order, shortest exact float repr."""
    lines = [f"name = {_text(motion.name)}", f"description = {_text(motion.description)}"]
    if motion.stiffness is not None:
        lines.append(f"stiffness = {_num(motion.stiffness)}")
    for f in motion.frames:
        lines += ["", "[[frames]]", f"duration_s = {_num(f.duration_s)}",
                  f"interpolation = {_text(f.interpolation)}"]
        if f.note:
            lines.append(f"note = {_text(f.note)}")
        if f.stiffness is not None:
            if isinstance(f.stiffness, dict):
                order = [k for k in STIFFNESS_KEYS if k in f.stiffness] + \
                        [k for k in JOINT_NAMES if k in f.stiffness]
                body = ", ".join(f"{k} = {_num(f.stiffness[k])}" for k in order)
                lines.append(f"stiffness = {{ {body} }}")
            else:
                lines.append(f"stiffness = {_num(f.stiffness)}")
        lines.append("[frames.angles_deg]")
        lines += [f"{j} = {_num(v)}" for j, v in f.angles_deg.items()]
    return "\n".join(lines) + "\n"


def mirror_motion(motion: KeyframeMotion, name: str, description: str | None = None) -> KeyframeMotion:
    """The left-right mirror image: joints swap sides; roll and yaw angles change sign."""
    def mirror_angles(angles: dict[str, float]) -> dict[str, float]:
        out = {}
        for j, v in angles.items():
            m = j if j.startswith("Head") else ("R" + j[1:] if j[0] == "L" else "L" + j[1:])
            flip = ("Roll" in j or "Yaw" in j) and "YawPitch" not in j
            out[m] = -v if flip else v
        return {n: out[n] for n in JOINT_NAMES if n in out}

    def mirror_stiffness(s):
        if not isinstance(s, dict):
            return s
        swap = {"larm": "rarm", "rarm": "larm", "lleg": "rleg", "rleg": "lleg"}
        return {swap.get(k, k if k in STIFFNESS_KEYS or k.startswith("Head") else
                         ("R" + k[1:] if k[0] == "L" else "L" + k[1:])): v for k, v in s.items()}

    frames = [Frame(f.duration_s, mirror_angles(f.angles_deg), f.interpolation, mirror_stiffness(f.stiffness),
                    f.note) for f in motion.frames]
    return KeyframeMotion(name, frames, description if description is not None else motion.description,
                          motion.stiffness)
