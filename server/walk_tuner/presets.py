"""Walk presets: the parameter files of one folder (configs/walk/), addressed by name only, never a path.

Reads:  <folder>/<name>.toml, validated through the schema (runtime.motion.walk_params.load_walk_params).
Writes: <folder>/<name>.toml, atomically with runtime.config.write_atomic, which keeps the previous
        version as <name>.toml.bak. Saving over a file edits it as a tomlkit document: only the values
        that changed are replaced (keys the schema lacks are dropped, keys the file lacks are added), so
        its comments (block and inline), key order and layout stay. A new file gets a header comment and
        the groups in schema order.
"""
from __future__ import annotations

import errno
import hashlib
import math
import re
import threading
import tomllib
from pathlib import Path
from typing import Any

import tomlkit
from tomlkit.exceptions import TOMLKitError

from runtime.config import write_atomic
from runtime.motion.walk_params import DEFAULT_WALK_CONFIG, GROUPS, WalkParams, load_walk_params

PRESETS_DIR = DEFAULT_WALK_CONFIG.parent
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
_save_lock = threading.Lock()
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
                out.append({"name": p.stem, "modified_s": p.stat().st_mtime, "version": self.version(p.stem),
                            "has_backup": p.with_name(p.name + ".bak").exists()})
        return out

    def load(self, name: str) -> WalkParams:
        p = self.path(name)
        if not p.exists():
            raise PresetError(f"no preset {name!r} in configs/walk/; presets: "
                              f"{', '.join(x['name'] for x in self.names()) or '(none)'}", 404)
        return load_walk_params(p)  # ConfigError names the file, key and range

    def version(self, name: str) -> str | None:
        """A hash of the file's bytes (any change, by a tab or on disk, is a new version); None: no file."""
        try:
            return hashlib.sha256(self.path(name).read_bytes()).hexdigest()[:16]
        except FileNotFoundError:
            return None

    def save(self, name: str, params: WalkParams, overwrite: bool, note: str = "",
             base_version: str | None = None, force: bool = False) -> Path:
        """Write `params` as <folder>/<name>.toml atomically (the previous file stays as .bak).
        Over an existing file, its comments and layout are kept and only the changed values are rewritten.
        With `base_version` (what the tab loaded), a file changed since is a 409 unless `force`."""
        p = self.path(name)
        with _save_lock:
            if p.exists() and not overwrite:
                raise PresetError(f"preset {name!r} exists; save over it, or choose another name", 409)
            if base_version is not None and not force and base_version != self.version(name):
                raise PresetError(f"preset {name!r} changed since you loaded it (another tab or on disk); "
                                  f"load it again, or save anyway to replace it", 409)
            values = _values(params)
            text = edited(p.read_text("utf-8"), values) if p.exists() else None
            if text is None:
                text = fresh(values, note)
            try:
                write_atomic(p, text)
            except OSError as err:
                full = err.errno in (errno.ENOSPC, errno.EDQUOT)
                raise PresetError(f"{p.name} not saved: " + (f"no space left on the disk of {p.parent}" if full else
                                  f"cannot write to {p.parent} ({err.strerror or err})") +
                                  "; the previous version is unchanged", 507 if full else 403) from None
        return p


def _values(params: WalkParams) -> dict[str, dict[str, Any]]:
    """The parameters by group, floats as floats (a float field holding 1 is written `1.0`)."""
    data = params.model_dump()
    return {g: {k: v if isinstance(v, bool) else float(v) for k, v in data[g].items()} for g in GROUPS}


def fresh(values: dict[str, dict[str, Any]], note: str = "") -> str:
    """A new preset file: a header comment, then one table per group in schema order."""
    doc = tomlkit.document()
    doc.add(tomlkit.comment(HEADER + (f" {note}" if note else "") + "."))
    doc.add(tomlkit.nl())
    for group, fields in values.items():
        table = tomlkit.table()
        for key, v in fields.items():
            table.add(key, v)
        doc.add(group, table)
    return tomlkit.dumps(doc)


def edited(text: str, values: dict[str, dict[str, Any]]) -> str | None:
    """`text` with its values set to `values` in place (comments, order and layout kept); None if
    it is not TOML or the result would not hold exactly `values` (then the file is written afresh)."""
    try:
        doc = tomlkit.parse(text)
        old = tomllib.loads(text)
    except (TOMLKitError, tomllib.TOMLDecodeError):
        return None
    try:
        for key in [k for k in doc if k not in values]:
            del doc[key]
        for group, fields in values.items():
            if group not in doc:
                doc[group] = tomlkit.table()  # appended after the file's last table
                before = {}
            else:
                before = old.get(group)
                if not isinstance(before, dict):
                    return None
            table = doc[group]
            for key in [k for k in table if k not in fields]:
                del table[key]
            for key, v in fields.items():
                if key not in before or not _identical(before[key], v):
                    table[key] = v  # tomlkit keeps the line's indent and inline comment
        result = doc.as_string()
        if tomllib.loads(result) != values:
            return None
    except (TOMLKitError, tomllib.TOMLDecodeError, TypeError, KeyError):
        return None
    return result


def _identical(a: Any, b: Any) -> bool:
    """The file's value already is `b` (0 for 0.0 counts: the file keeps its spelling)."""
    return isinstance(a, bool) == isinstance(b, bool) and a == b


# ---------------------------------------------------------------- comparing flat parameter dicts
def same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


def diff(active: dict[str, Any], file: dict[str, Any]) -> list[dict[str, Any]]:
    """The parameters whose values differ from (or are missing in) the file's, in `active`'s order."""
    return [{"key": k, "active": v, "file": file.get(k)} for k, v in active.items()
            if k not in file or not same(v, file[k])]
