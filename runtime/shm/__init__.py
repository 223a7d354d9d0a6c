"""The shared-memory blackboard: typed tables, one POSIX segment per robot and table.

Writers:  `Blackboard(robot, namespace, tables)` -> `bb["dcm.sensor"].write(time=..., position=...)`
Readers:  `attach(robot, "dcm.sensor").read()` (read-only; never modifies or removes a segment)
Discover: `list_segments(namespace)`; clean up after crashes: `reclaim_stale(namespace)`.
Schemas:  `TABLES` (key -> TableSchema); add tables with `register(TableSchema(...))`.
"""
from .blackboard import NAMESPACE_ENV, Blackboard, attach, close_all, default_namespace
from .schema import Field, SchemaError, TableSchema, array, buffer, scalar, text
from .segment import (
    SHM_DIR,
    SegmentBusy,
    SegmentInfo,
    SegmentNotFound,
    SegmentOwnedError,
    ShmError,
    TableReader,
    TableWriter,
    list_segments,
    parse_segment_name,
    reclaim_stale,
    segment_name,
    segment_path,
)
from .tables import ROBOT_TABLES, TABLES, get_table, register

__all__ = [
    "NAMESPACE_ENV", "Blackboard", "attach", "close_all", "default_namespace",
    "Field", "SchemaError", "TableSchema", "array", "buffer", "scalar", "text",
    "SHM_DIR", "SegmentBusy", "SegmentInfo", "SegmentNotFound", "SegmentOwnedError", "ShmError",
    "TableReader", "TableWriter", "list_segments", "parse_segment_name", "reclaim_stale",
    "segment_name", "segment_path",
    "ROBOT_TABLES", "TABLES", "get_table", "register",
]
