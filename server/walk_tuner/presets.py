"""Walk presets: the parameter files of one folder (configs/walk/), addressed by name only, never a path.

Reads:  <folder>/<name>.toml, validated through the schema (runtime.motion.walk_params.load_walk_params).
Writes: <folder>/<name>.toml, atomically with runtime.config.write_atomic, which keeps the previous
        version as <name>.toml.bak. Saving over a file replaces the values of its `key = value` lines
        and keeps its comments and layout; a new file gets a header comment and the groups in schema order.
"""
from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from runtime.config import write_atomic
from runtime.motion.walk_params import DEFAULT_WALK_CONFIG, WalkParams, load_walk_params

PRESETS_DIR = DEFAULT_WALK_CONFIG.parent
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
HEADER = "Walk parameters (schema, units and ranges: runtime/motion/walk_params.py), saved by the walk tuner"


class PresetError(ValueError):
    """A bad preset name (422), a missing preset (404) or one that exists (409); `str()` is the message."""

    def __init__(self, message: str, status: int = 422):
        super().__init__(message)
        self.status = status


class Presets:
    """The walk parameter files of one folder."""

    def __init__(self, folder: Path = PRESETS_DIR):
        self.folder = Path(folder).resolve()

    def path(self, name: str) -> Path:
        if not isinstance(name, str) or not NAME_RE.match(name):
            raise PresetError(f"bad preset name {name!r}: use 1-64 letters, digits, '_' or '-' "
                              f"(a file in configs/walk/, without .toml)")
        p = (self.folder / f"{name}.toml").resolve()
        if p.parent != self.folder:  # belt and braces: the pattern already excludes separators
            raise PresetError(f"preset {name!r} is outside configs/walk/")
        return p

    def names(self) -> list[dict[str, Any]]:
        out = []
        for p in sorted(self.folder.glob("*.toml")):
            if NAME_RE.match(p.stem):
                out.append({"name": p.stem, "modified_s": p.stat().st_mtime,
                            "has_backup": p.with_name(p.name + ".bak").exists()})
        return out

    def load(self, name: str) -> WalkParams:
        p = self.path(name)
        if not p.exists():
            raise PresetError(f"no preset {name!r} in configs/walk/; presets: "
                              f"{', '.join(x['name'] for x in self.names()) or '(none)'}", 404)
        return load_walk_params(p)  # ConfigError names the file, key and range

    def save(self, name: str, params: WalkParams, overwrite: bool, note: str = "") -> Path:
        """Write `params` as <folder>/<name>.toml atomically (the previous file stays as .bak).
        Over an existing file, its comments and layout are kept and only the values change."""
        p = self.path(name)
        if p.exists() and not overwrite:
            raise PresetError(f"preset {name!r} exists; save over it, or choose another name", 409)
        values = params.model_dump()
        text = None
        if p.exists():
            text = _replace_values(p.read_text("utf-8"), values)
        if text is None:
            text = f"# {HEADER}" + (f" {note}" if note else "") + ".\n\n" + tomli_w.dumps(values)
        write_atomic(p, text)
        return p


_LINE = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=\s*)([^#\n]*?)(\s*(#.*)?)$")
_SECTION = re.compile(r"^\s*\[([A-Za-z_][A-Za-z0-9_]*)\]\s*(#.*)?$")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v))


def _replace_values(text: str, values: dict[str, dict[str, Any]]) -> str | None:
    """`text` with each `key = value` replaced by values[section][key], comments kept; None if the
    result would not hold exactly `values` (an unusual layout: then the file is written afresh)."""
    section = None
    out = []
    for line in text.splitlines(keepends=True):
        body = line.rstrip("\n")
        m = _SECTION.match(body)
        if m:
            section = m.group(1)
        else:
            m = _LINE.match(body)
            if m and section in values and m.group(2) in values[section]:
                v = _toml_value(values[section][m.group(2)])
                line = f"{m.group(1)}{m.group(2)}{m.group(3)}{v}{m.group(5)}" + ("\n" if line.endswith("\n") else "")
        out.append(line)
    result = "".join(out)
    try:
        if tomllib.loads(result) != values:
            return None
    except tomllib.TOMLDecodeError:
        return None
    return result


# ---------------------------------------------------------------- comparing flat parameter dicts
def same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


def diff(active: dict[str, Any], file: dict[str, Any]) -> list[dict[str, Any]]:
    """The parameters whose values differ from (or are missing in) the file's, in `active`'s order."""
    return [{"key": k, "active": v, "file": file.get(k)} for k, v in active.items()
            if k not in file or not same(v, file[k])]
