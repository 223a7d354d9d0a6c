"""Table schemas: declared once in Python, introspectable, and stored as JSON inside each segment.

A table is `module.name` (e.g. `dcm.sensor`) plus an ordered tuple of fields. Each field has a
numpy dtype, a shape, a unit string, a one-line description and, optionally, element labels (one
name per index of the first dimension, e.g. the joint names of a 22-joint array). The byte layout of the data block
follows from the field order alone (each field 8-byte aligned), so a reader that has only the
JSON can rebuild the same layout and check it against the offsets stored next to it.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# Little-endian only: segments never leave the machine, but a fixed byte order keeps the stored
# JSON unambiguous. Bytes strings ('S<n>') are fixed-width, NUL padded.
ALLOWED_DTYPES = ("<f8", "<f4", "<i4", "<i8", "|u1", "<u4")
FIELD_ALIGN = 8
# A uint8 array at least this long is a byte buffer (an image): tools summarise it instead of printing it.
BUFFER_MIN_BYTES = 1024

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class SchemaError(ValueError):
    """A schema declaration or a stored schema is invalid."""


def _normalise_dtype(dtype: Any) -> str:
    dt = np.dtype(dtype)
    if dt.kind == "S":
        if dt.itemsize < 1:
            raise SchemaError("bytes fields need a width, e.g. 'S32'")
        return dt.str  # '|S32'
    if dt.kind in "fiu" and dt.byteorder == ">":
        raise SchemaError(f"big-endian dtype {dt.str!r} not allowed")
    s = dt.newbyteorder("<").str if dt.itemsize > 1 else dt.str
    if s not in ALLOWED_DTYPES:
        raise SchemaError(f"dtype {dt.str!r} not allowed; use one of {', '.join(ALLOWED_DTYPES)} or 'S<n>'")
    return s


@dataclass(frozen=True)
class Field:
    """One named array in a table. `shape == ()` is a scalar. `labels` (optional) names each index
    of the first dimension, e.g. the joint names of a per-joint array; labels do not change the
    byte layout, so segments written without them (older code) read the same."""

    name: str
    dtype: str = "<f8"
    shape: tuple[int, ...] = ()
    unit: str = ""
    desc: str = ""
    labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not _IDENT.match(self.name):
            raise SchemaError(f"bad field name {self.name!r}: use letters, digits and _")
        object.__setattr__(self, "dtype", _normalise_dtype(self.dtype))
        shape = (self.shape,) if isinstance(self.shape, int) else tuple(int(n) for n in self.shape)
        if any(n < 1 for n in shape):
            raise SchemaError(f"field {self.name!r}: every dimension must be >= 1, got {shape}")
        object.__setattr__(self, "shape", shape)
        if "\n" in self.desc or "\n" in self.unit:
            raise SchemaError(f"field {self.name!r}: unit and description must be one line")
        if isinstance(self.labels, str):
            raise SchemaError(f"field {self.name!r}: labels must be a sequence of strings, not one string")
        labels = tuple(self.labels)
        if labels:
            if not shape:
                raise SchemaError(f"field {self.name!r}: a scalar has no element labels")
            if len(labels) != shape[0]:
                raise SchemaError(f"field {self.name!r}: {len(labels)} labels for {shape[0]} elements "
                                  f"(one label per index of the first dimension)")
            bad = [lb for lb in labels if not isinstance(lb, str) or not lb or "\n" in lb]
            if bad:
                raise SchemaError(f"field {self.name!r}: labels must be non-empty one-line strings, got {bad[0]!r}")
        object.__setattr__(self, "labels", labels)

    @property
    def np_dtype(self) -> np.dtype:
        return np.dtype(self.dtype)

    @property
    def count(self) -> int:
        """Number of elements (1 for a scalar)."""
        return math.prod(self.shape)

    @property
    def nbytes(self) -> int:
        return self.count * self.np_dtype.itemsize

    @property
    def type_name(self) -> str:
        """'float64', 'int32', 'uint8', 'S32', ..."""
        dt = self.np_dtype
        return f"S{dt.itemsize}" if dt.kind == "S" else dt.name

    @property
    def is_text(self) -> bool:
        return self.np_dtype.kind == "S"

    @property
    def is_buffer(self) -> bool:
        """A raw byte buffer (image), e.g. vcm.image.yuyv: uint8 with >= BUFFER_MIN_BYTES elements."""
        return self.dtype == "|u1" and self.count >= BUFFER_MIN_BYTES

    def summary(self) -> str:
        """'uint8[614400]': what a tool prints instead of a byte buffer's content."""
        return f"{self.type_name}[{'x'.join(map(str, self.shape))}], {self.nbytes} bytes"

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "dtype": self.dtype, "shape": list(self.shape),
                             "unit": self.unit, "desc": self.desc}
        if self.labels:  # only when present: unlabelled fields store exactly what older code stored
            d["labels"] = list(self.labels)
        return d


def scalar(name: str, unit: str = "", desc: str = "", dtype: Any = "<f8") -> Field:
    return Field(name, dtype, (), unit, desc)


def array(name: str, shape: int | tuple[int, ...], unit: str = "", desc: str = "", dtype: Any = "<f8",
          labels: tuple[str, ...] = ()) -> Field:
    return Field(name, dtype, shape if isinstance(shape, tuple) else (shape,), unit, desc, labels)


def buffer(name: str, nbytes: int, desc: str = "") -> Field:
    """A raw byte buffer (uint8[nbytes]), e.g. an image; tools show its size, not its bytes."""
    return Field(name, "|u1", (nbytes,), "bytes", desc)


def text(name: str, width: int = 32, desc: str = "") -> Field:
    """A fixed-width UTF-8 string (stored NUL padded, read back as `str`)."""
    return Field(name, f"S{width}", (), "", desc)


def _layout(fields: tuple[Field, ...]) -> tuple[dict[str, int], int]:
    offsets: dict[str, int] = {}
    pos = 0
    for f in fields:
        pos = -(-pos // FIELD_ALIGN) * FIELD_ALIGN
        offsets[f.name] = pos
        pos += f.nbytes
    return offsets, -(-pos // FIELD_ALIGN) * FIELD_ALIGN


@dataclass(frozen=True)
class TableSchema:
    """An ordered set of fields, published as one segment per robot."""

    module: str
    name: str
    fields: tuple[Field, ...]
    desc: str = ""
    offsets: dict[str, int] = field(init=False, repr=False, compare=False)
    data_size: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for part, what in ((self.module, "module"), (self.name, "table")):
            if not _IDENT.match(part):
                raise SchemaError(f"bad {what} name {part!r}: use letters, digits and _")
        object.__setattr__(self, "fields", tuple(self.fields))
        if not self.fields:
            raise SchemaError(f"table {self.key} has no fields")
        names = [f.name for f in self.fields]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise SchemaError(f"table {self.key}: duplicate fields {', '.join(dupes)}")
        offsets, size = _layout(self.fields)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "data_size", size)

    @property
    def key(self) -> str:
        return f"{self.module}.{self.name}"

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def field(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"table {self.key} has no field {name!r}; fields: {', '.join(self.field_names)}")

    def __contains__(self, name: object) -> bool:
        return name in self.offsets

    @property
    def dtype(self) -> np.dtype:
        """A structured dtype matching the data block, for `np.frombuffer(raw, schema.dtype)`."""
        return np.dtype({
            "names": list(self.field_names),
            "formats": [(f.dtype, f.shape) if f.shape else f.dtype for f in self.fields],
            "offsets": [self.offsets[f.name] for f in self.fields],
            "itemsize": self.data_size,
        })

    def to_dict(self) -> dict[str, Any]:
        return {
            "module": self.module, "name": self.name, "desc": self.desc,
            "data_size": self.data_size,
            "fields": [dict(f.to_dict(), offset=self.offsets[f.name]) for f in self.fields],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TableSchema:
        try:
            # "labels" is optional: segments written before labels existed have none
            fields = tuple(Field(f["name"], f["dtype"], tuple(f["shape"]), f.get("unit", ""), f.get("desc", ""),
                                 tuple(f.get("labels") or ()))
                           for f in d["fields"])
            schema = cls(d["module"], d["name"], fields, d.get("desc", ""))
        except (KeyError, TypeError) as err:
            raise SchemaError(f"stored schema is malformed: {err!r}") from None
        # The stored offsets must match ours, or the writer used a different layout rule.
        stored = {f["name"]: f.get("offset") for f in d["fields"]}
        if stored != schema.offsets or d.get("data_size") != schema.data_size:
            raise SchemaError(f"stored layout of {schema.key} does not match this reader's layout rules")
        return schema

    @classmethod
    def from_json(cls, text_: str | bytes) -> TableSchema:
        try:
            d = json.loads(text_)
        except (ValueError, UnicodeDecodeError) as err:
            raise SchemaError(f"stored schema is not valid JSON: {err}") from None
        return cls.from_dict(d)

    def describe(self) -> str:
        """A human-readable field list (name, dtype, shape, unit, description)."""
        lines = [f"{self.key}" + (f" — {self.desc}" if self.desc else "")]
        for f in self.fields:
            shape = "[" + "x".join(map(str, f.shape)) + "]" if f.shape else ""
            lines.append(f"  {f.name + shape:<22} {f.type_name:<8} {f.unit:<10} {f.desc}")
            if f.labels:
                lines.append(f"  {'':<22} labels: {', '.join(f.labels)}")
        return "\n".join(lines)
