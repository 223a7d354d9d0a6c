"""The server's read-only view of the shared-memory blackboard, generic from each segment's schema.

Readers attach read-only (`TableReader`), so the dashboard can never change or remove a table.
Tables that other modules add later show up here without any change: the schema (field names,
dtypes, shapes, units, descriptions, element labels) is read from the segment itself.
"""
from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from runtime.shm import SegmentNotFound, ShmError, TableReader, list_segments, segment_name


class NotFound(KeyError):
    """An unknown robot or table; `str()` names what is missing and what exists."""

    def __str__(self) -> str:
        return str(self.args[0])


def jsonable(value: Any) -> Any:
    """numpy values -> JSON-ready Python (non-finite floats become None)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            return [jsonable(v) for v in value.tolist()] if value.ndim else jsonable(float(value))
        if value.dtype.kind == "S":
            return [b.decode("utf-8", "replace").rstrip("\0") for b in value.ravel().tolist()]
        return value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list):
        return [jsonable(v) for v in value]
    return value


class ShmView:
    def __init__(self, namespace: str):
        self.namespace = namespace
        self._readers: dict[tuple[str, str], TableReader] = {}
        self._lock = threading.Lock()

    def segments(self) -> dict[str, list[str]]:
        """{robot: [table keys]} of the live segments in our namespace."""
        out: dict[str, list[str]] = {}
        for info in list_segments(self.namespace):
            if info.complete and info.alive:
                out.setdefault(info.robot, []).append(info.table)
        return out

    def reader(self, robot: str, table: str) -> TableReader:
        key = (robot, table)
        with self._lock:
            r = self._readers.get(key)
            if r is not None and r.is_current():
                return r
            if r is not None:
                r.close()
                del self._readers[key]
            try:
                name = segment_name(self.namespace, robot, table)
            except ValueError as err:
                raise NotFound(f"bad shared-memory table {robot}/{table}: {err}") from None
            try:
                r = TableReader(name)
            except SegmentNotFound:
                segs = self.segments()
                if robot not in segs:
                    raise NotFound(f"no robot {robot!r} in shared memory namespace {self.namespace!r}; "
                                   f"robots: {', '.join(sorted(segs)) or '(none)'}") from None
                raise NotFound(f"robot {robot} has no table {table!r}; tables: {', '.join(segs[robot])}") from None
            self._readers[key] = r
            return r

    def schema(self, robot: str, table: str) -> dict[str, Any]:
        r = self.reader(robot, table)
        return {"robot": robot, "table": table, "desc": r.schema.desc,
                "fields": [{"name": f.name, "type": f.type_name, "shape": list(f.shape), "unit": f.unit,
                            "desc": f.desc, "labels": list(f.labels)} for f in r.schema.fields]}

    def read(self, robot: str, table: str) -> dict[str, Any]:
        r = self.reader(robot, table)
        try:
            values = r.read()
        except ShmError as err:
            raise NotFound(str(err)) from None
        fields = {f.name: f for f in r.schema.fields}
        # Byte buffers (camera images, label images) are not sent as numbers: their size stands in.
        return {"robot": robot, "table": table, "write_count": r.write_count,
                "values": {k: f"<{fields[k].summary()}>" if fields[k].is_buffer else jsonable(v)
                           for k, v in values.items()}}

    def close(self) -> None:
        with self._lock:
            for r in self._readers.values():
                r.close()
            self._readers.clear()
