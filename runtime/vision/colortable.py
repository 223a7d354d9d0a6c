"""The colour look-up table (colortable): UPenn's layout and `.raw` files, plus a TOML side file.

Layout (shared/reference/upenn-runtime.md §9): 2^18 one-byte entries, one per 6-bit (Y, U, V)
bin, index = (Y>>2)<<12 | (U>>2)<<6 | (V>>2) with the first Y of each YUYV pair. Each entry is a
bitwise OR of `labels.Label` bits (0: no colour). A `.raw` file is exactly these 262144 bytes in
index order, no header, so UPenn's own tables load unchanged and ours load in their tools.

Beside `<name>.raw` lives `<name>.toml` (optional when reading): which classes the table holds,
where it came from, when, and how many entries each class has, e.g.

    classes = ["orange", "yellow", "field", "white"]
    source = "trained from sim ground truth, scenes train-000..train-049"
    date = 2024-05-01T12:00:00Z
    [entries]
    orange = 1450
    ...

Every problem with either file raises `ColortableError` (a `ConfigError`) naming the file.
"""
from __future__ import annotations

import datetime as dt
import os
from pathlib import Path
from typing import Any, Optional

import numpy as np
import tomlkit
from pydantic import Field, field_validator, model_validator

from runtime.config import ConfigError, Strict, load_config, write_atomic

from .labels import BY_NAME, LABELS, NAMES

LUT_BITS = 18
LUT_SIZE = 1 << LUT_BITS  # 262144


class ColortableError(ConfigError):
    """A colortable or its side file is missing, of the wrong size or invalid."""


class ColortableMeta(Strict):
    """The side file `<name>.toml` of a colortable `<name>.raw`."""

    classes: list[str] = Field(description="label names the table holds, e.g. orange, field, white")
    source: str = Field("", description="where the table came from, e.g. 'trained from sim ground truth, scenes ...'")
    date: dt.datetime = Field(description="when the table was made (TOML date-time)")
    entries: dict[str, int] = Field(default_factory=dict,
                                    description="per class the number of table entries with its bit set")

    @field_validator("classes")
    @classmethod
    def _known_classes(cls, v: list[str]) -> list[str]:
        bad = [c for c in v if c not in BY_NAME]
        if bad:
            raise ValueError(f"unknown label {', '.join(map(repr, bad))}; labels: {', '.join(BY_NAME)}")
        if len(set(v)) != len(v):
            raise ValueError("a class is listed twice")
        return v

    @field_validator("entries")
    @classmethod
    def _entry_counts(cls, v: dict[str, int]) -> dict[str, int]:
        for name, n in v.items():
            if name not in BY_NAME:
                raise ValueError(f"unknown label {name!r}; labels: {', '.join(BY_NAME)}")
            if not 0 <= n <= LUT_SIZE:
                raise ValueError(f"{name}: {n} entries is outside 0 .. {LUT_SIZE}")
        return v

    @model_validator(mode="after")
    def _entries_of_listed_classes(self) -> ColortableMeta:
        extra = [n for n in self.entries if n not in self.classes]
        if extra:
            raise ValueError(f"entries given for {', '.join(extra)}, which classes does not list")
        return self


def side_file(path: str | os.PathLike[str]) -> Path:
    """`lut.raw` -> `lut.toml`."""
    return Path(path).with_suffix(".toml")


def lut_index(y: Any, u: Any, v: Any) -> np.ndarray:
    """Table index of 8-bit Y, U, V values (arrays broadcast): (Y>>2)<<12 | (U>>2)<<6 | (V>>2)."""
    y, u, v = (np.asarray(a).astype(np.uint32, copy=False) for a in (y, u, v))
    return ((y >> 2) << 12) | ((u >> 2) << 6) | (v >> 2)


def bin_centres() -> np.ndarray:
    """(262144, 3) float: the 8-bit (Y, U, V) at the centre of every table bin, in index order."""
    i = np.arange(LUT_SIZE, dtype=np.uint32)
    bins = np.stack([(i >> 12) & 63, (i >> 6) & 63, i & 63], axis=1)
    return bins * 4.0 + 1.5


class Colortable:
    """A colortable: `lut` is a (262144,) uint8 array of label bits; `meta` its side-file data (or None)."""

    def __init__(self, lut: Optional[np.ndarray] = None, meta: Optional[ColortableMeta] = None,
                 path: Optional[Path] = None):
        if lut is None:
            lut = np.zeros(LUT_SIZE, np.uint8)
        lut = np.asarray(lut)
        if lut.dtype != np.uint8 or lut.size != LUT_SIZE:
            raise ColortableError(f"a colortable needs {LUT_SIZE} uint8 entries, got {lut.size} {lut.dtype}")
        self.lut = np.ascontiguousarray(lut.reshape(LUT_SIZE))
        self.meta = meta
        self.path = path  # the file it was read from or last written to

    # -- use ---------------------------------------------------------------------------------------

    def lookup(self, y: Any, u: Any, v: Any) -> np.ndarray:
        """Labels of 8-bit Y, U, V values (arrays of any broadcastable shape) -> uint8 array."""
        return self.lut[lut_index(y, u, v)]

    def entries(self) -> dict[str, int]:
        """Per label name the number of entries with its bit set (labels with none left out)."""
        hist = np.bincount(self.lut, minlength=256)
        values = np.arange(256)
        out = {NAMES[lb]: int(hist[(values & lb) != 0].sum()) for lb in LABELS}
        return {k: n for k, n in out.items() if n}

    def classes(self) -> list[str]:
        return list(self.entries())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Colortable) and np.array_equal(self.lut, other.lut)

    def __repr__(self) -> str:
        where = f" from {self.path}" if self.path else ""
        return f"Colortable({', '.join(f'{k}={n}' for k, n in self.entries().items()) or 'empty'}{where})"

    # -- files -------------------------------------------------------------------------------------

    @classmethod
    def read(cls, path: str | os.PathLike[str], side: bool = True) -> Colortable:
        """Read a UPenn `.raw` table and, if present (and `side`), its `.toml` side file.

        The side file must agree with the table: its per-class entry counts are checked."""
        p = Path(path)
        try:
            raw = p.read_bytes()
        except FileNotFoundError:
            raise ColortableError(f"{p}: colortable file not found") from None
        except OSError as err:
            raise ColortableError(f"{p}: cannot read colortable: {err.strerror}") from None
        if len(raw) != LUT_SIZE:
            what = "truncated" if len(raw) < LUT_SIZE else "too long"
            raise ColortableError(f"{p}: colortable file is {len(raw)} bytes, expected {LUT_SIZE} "
                                  f"(2^18 one-byte entries, UPenn .raw layout); the file is {what}")
        table = cls(np.frombuffer(raw, np.uint8).copy(), None, p)
        sp = side_file(p)
        if side and sp.exists():
            table.meta = read_meta(sp)
            table.check_meta(sp)
        return table

    def check_meta(self, where: str | os.PathLike[str] = "side file") -> None:
        """ColortableError if `meta`'s entry counts differ from the table's."""
        if self.meta is None:
            return
        have = self.entries()
        wrong = [f"{name} {n} (table has {have.get(name, 0)})" for name, n in self.meta.entries.items()
                 if have.get(name, 0) != n]
        missing = [name for name in have if name not in self.meta.entries]
        if wrong or missing:
            parts = []
            if wrong:
                parts.append("entries " + ", ".join(wrong))
            if missing:
                parts.append(f"no entry count for {', '.join(missing)}, which the table holds")
            raise ColortableError(f"{where}: does not describe its table: {'; '.join(parts)} "
                                  f"(was the .raw file replaced without its side file?)")

    def write(self, path: str | os.PathLike[str], source: Optional[str] = None,
              date: Optional[dt.datetime] = None, keep_backup: bool = True) -> Path:
        """Write `<path>` (.raw, byte for byte) and its `.toml` side file, each atomically.

        The side file gets the table's classes and entry counts; `source` and `date` default to the
        current meta's (or '' and now)."""
        p = Path(path)
        entries = self.entries()
        old = self.meta
        listed = set(entries) | set(old.classes if old else ())  # a trained class may have 0 entries
        classes = [n for n in NAMES.values() if n in listed]
        meta = ColortableMeta(
            classes=classes,
            source=source if source is not None else (old.source if old else ""),
            date=date or dt.datetime.now(dt.timezone.utc).replace(microsecond=0),
            entries={n: entries.get(n, 0) for n in classes},
        )
        write_atomic(p, self.lut.tobytes(), keep_backup=keep_backup)
        write_atomic(side_file(p), dump_meta(meta), keep_backup=keep_backup)
        self.meta, self.path = meta, p
        return p


def read_meta(path: str | os.PathLike[str]) -> ColortableMeta:
    """Load and validate a side file; every problem is a ColortableError naming the file and key."""
    try:
        return load_config(path, ColortableMeta)
    except ColortableError:
        raise
    except ConfigError as err:
        raise ColortableError(str(err)) from None


def dump_meta(meta: ColortableMeta) -> str:
    doc = tomlkit.document()
    doc.add(tomlkit.comment("Side file of a colortable (.raw beside it): see runtime/vision/colortable.py"))
    doc["classes"] = meta.classes
    doc["source"] = meta.source
    doc["date"] = meta.date
    entries = tomlkit.table()
    for name, n in meta.entries.items():
        entries[name] = n
    doc["entries"] = entries
    return tomlkit.dumps(doc)

