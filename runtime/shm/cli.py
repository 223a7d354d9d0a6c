"""`touchline shm`: list, read and watch the blackboard of running robots.

Read-only by construction: everything here goes through TableReader (O_RDONLY, PROT_READ) or
header reads, so inspecting a robot never slows its writer (no locks) or removes a segment.
Bad robot/table/field names print one line naming the problem and what exists, and exit 2.
"""
from __future__ import annotations

import json
import math
import sys
import time
from typing import Any, NoReturn, Optional

import numpy as np
import typer

from .blackboard import NAMESPACE_ENV
from .segment import SegmentNotFound, ShmError, TableReader, list_segments, segment_name
from .tables import TABLES

app = typer.Typer(
    help="Inspect the shared-memory blackboard of running robots (read-only).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

USAGE_ERROR = 2

_NS_HELP = (f"Namespace of the segments (default: ${NAMESPACE_ENV}, else the only namespace with a running "
            f"writer; `touchline shm ls` lists them).")
NsOption = typer.Option(None, "--ns", envvar=NAMESPACE_ENV, help=_NS_HELP, show_default=False)
JsonOption = typer.Option(False, "--json", help="Machine-readable JSON output.")
FullOption = typer.Option(False, "--full", help="Print byte buffers (images such as vcm.image.yuyv) in full "
                                                "instead of their size.")
TARGET_HELP = "MODULE.TABLE or MODULE.TABLE.FIELD, e.g. dcm.sensor or dcm.sensor.position."


def _fail(message: str, code: int = USAGE_ERROR) -> NoReturn:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


# ---- resolving ROBOT TABLE[.FIELD] ----------------------------------------------------------------

def _resolve_namespace(namespace: Optional[str]) -> str:
    """The namespace asked for, or (none asked) the only one with a live writer: one `touchline serve`
    or robot runs under a namespace of its own, so a newcomer need not know its name."""
    if namespace:
        return namespace
    active: dict[str, set[str]] = {}
    for s in list_segments():
        if s.complete and s.alive:
            active.setdefault(s.namespace, set()).add(s.robot)
    if len(active) == 1:
        return next(iter(active))
    if not active:
        stale = sorted({s.namespace for s in list_segments()})
        hint = f" (namespaces with stale segments only: {', '.join(stale)})" if stale else ""
        _fail(f"no namespace has a running writer{hint}; is a robot running? (touchline shm ls)")
    listing = "; ".join(f"{ns} (robots {', '.join(sorted(robots))})" for ns, robots in sorted(active.items()))
    _fail(f"{len(active)} namespaces have running writers: {listing}; choose one with --ns NAME "
          f"or ${NAMESPACE_ENV}")


def _open(namespace: Optional[str], robot: str, target: str) -> tuple[TableReader, Optional[str]]:
    """Attach to the robot's table; every wrong name becomes one clear error line."""
    parts = target.split(".")
    if len(parts) not in (2, 3) or not all(parts):
        _fail(f"{target!r} is not {TARGET_HELP}")
    namespace = _resolve_namespace(namespace)
    key, field = ".".join(parts[:2]), (parts[2] if len(parts) == 3 else None)
    segments = [s for s in list_segments(namespace) if s.complete]
    robots = sorted({s.robot for s in segments})
    if not robots:
        others = sorted({s.namespace for s in list_segments()})
        hint = f"; namespaces with segments: {', '.join(others)}" if others else "; is a robot running?"
        _fail(f"no robots in namespace {namespace!r}{hint}")
    if robot not in robots:
        _fail(f"no robot {robot!r} in namespace {namespace!r}; robots: {', '.join(robots)}")
    tables = sorted(s.table for s in segments if s.robot == robot)
    if key not in tables:
        _fail(f"robot {robot!r} has no table {key!r}; tables: {', '.join(tables)}")
    try:
        reader = TableReader(segment_name(namespace, robot, key))
    except SegmentNotFound:
        _fail(f"table {key!r} of robot {robot!r} disappeared (its writer exited)", 1)
    except (ShmError, ValueError) as err:
        _fail(str(err), 1)
    if field is not None and field not in reader.schema:
        names = ", ".join(reader.schema.field_names)
        reader.close()
        _fail(f"table {key!r} has no field {field!r}; fields: {names}")
    return reader, field


def _reattach(name: str, wait_s: float, poll_s: float) -> TableReader:
    """Attach to the segment again after its writer exited or restarted, waiting up to `wait_s`."""
    deadline = time.monotonic() + wait_s
    said = False
    while True:
        try:
            return TableReader(name)
        except SegmentNotFound:
            if time.monotonic() > deadline:
                _fail(f"segment {name} disappeared (its writer exited) and did not come back within {wait_s:g} s", 1)
            if not said:
                typer.echo(f"waiting for {name} (its writer exited) ...", err=True)
                said = True
            time.sleep(poll_s)
        except ShmError as err:
            _fail(str(err), 1)


def _sample(reader: TableReader, field: Optional[str]) -> dict[str, Any]:
    if field is None:
        return reader.read()
    return {field: reader.read_field(field)}


# ---- formatting -----------------------------------------------------------------------------------

def _fmt_value(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "S":
            return str([v.decode("utf-8", "replace") for v in value.ravel()])
        return np.array2string(value.ravel() if value.ndim > 1 else value, precision=4, suppress_small=True,
                               separator=" ", max_line_width=10**9, threshold=10**9)
    if isinstance(value, (np.floating, float)):
        return f"{float(value):.6g}"
    return str(value)


def _fmt_block(reader: TableReader, values: dict[str, Any], header: bool, full: bool = False) -> str:
    schema = reader.schema
    labels = {n: n + (f"[{'x'.join(map(str, schema.field(n).shape))}]" if schema.field(n).shape else "")
              for n in values}
    width = max(map(len, labels.values()))
    lines = []
    if header:
        alive = "alive" if reader.owner_alive else "DEAD"
        lines.append(f"{reader.robot} {reader.key}  (ns {reader.namespace}, writer pid {reader.owner_pid} "
                     f"{alive}, {reader.write_count} writes)")
    for name, value in values.items():
        f = schema.field(name)
        if f.is_buffer and not full:
            lines.append(f"  {labels[name]:<{width}}  <{f.summary()}; --full prints them>")
            continue
        lines.append(f"  {labels[name]:<{width}}  {_fmt_value(value)}" + (f"  {f.unit}" if f.unit else ""))
    return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "S":
            return [v.decode("utf-8", "replace") for v in value.ravel()]
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, list):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None  # JSON has no NaN/inf
    return value


def _buffer_summary(reader: TableReader, name: str) -> dict[str, Any]:
    f = reader.schema.field(name)
    return {"buffer": True, "dtype": f.type_name, "shape": list(f.shape), "bytes": f.nbytes}


def _json_doc(reader: TableReader, values: dict[str, Any], full: bool = False) -> dict[str, Any]:
    """The JSON document of a sample; byte buffers become {"buffer": true, dtype, shape, bytes} unless `full`."""
    schema = reader.schema
    return {
        "namespace": reader.namespace, "robot": reader.robot, "table": reader.key,
        "owner_pid": reader.owner_pid, "alive": reader.owner_alive, "write_count": reader.write_count,
        "fields": {n: _buffer_summary(reader, n) if schema.field(n).is_buffer and not full else _jsonable(v)
                   for n, v in values.items()},
        "units": {n: reader.schema.field(n).unit for n in values},
        "labels": {n: list(reader.schema.field(n).labels) for n in values if reader.schema.field(n).labels},
    }


# ---- commands -------------------------------------------------------------------------------------

@app.command("ls")
def ls(
    ns: Optional[str] = typer.Option(None, "--ns", help="Only this namespace (default: all)."),
    as_json: bool = JsonOption,
) -> None:
    """List blackboard segments: namespace, robot, table, owner pid, alive, size, write count."""
    segs = list_segments(ns)
    if as_json:
        typer.echo(json.dumps([{
            "name": s.name, "namespace": s.namespace, "robot": s.robot, "table": s.table,
            "owner_pid": s.owner_pid, "alive": s.alive, "size_bytes": s.size_bytes,
            "write_count": s.write_count, "complete": s.complete} for s in segs]))
        return
    if not segs:
        typer.echo("no segments" + (f" in namespace {ns!r}" if ns else ""))
        return
    rows = [("NAMESPACE", "ROBOT", "TABLE", "PID", "ALIVE", "SIZE", "WRITES")]
    rows += [(s.namespace, s.robot, s.table, str(s.owner_pid),
              ("yes" if s.alive else "no") if s.complete else "incomplete",
              str(s.size_bytes), str(s.write_count)) for s in segs]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        typer.echo("  ".join(c.ljust(w) if i < 5 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip())


@app.command("get")
def get(
    robot: str = typer.Argument(..., help="Robot name, e.g. blue1."),
    target: str = typer.Argument(..., metavar="TABLE[.FIELD]", help=TARGET_HELP),
    ns: Optional[str] = NsOption,
    as_json: bool = JsonOption,
    full: bool = FullOption,
) -> None:
    """Print a table (or one field) of a robot, each field with its unit; byte buffers as their size."""
    reader, field = _open(ns, robot, target)
    with reader:
        values = _read_or_fail(reader, field)
        if as_json:
            typer.echo(json.dumps(_json_doc(reader, values, full)))
        else:
            typer.echo(_fmt_block(reader, values, header=field is None, full=full))


@app.command("watch")
def watch(
    robot: str = typer.Argument(..., help="Robot name, e.g. blue1."),
    target: str = typer.Argument(..., metavar="TABLE[.FIELD]", help=TARGET_HELP),
    hz: float = typer.Option(10.0, "--hz", min=0.1, max=1000.0, help="Refresh rate."),
    count: int = typer.Option(0, "--count", "-n", min=0, help="Stop after N samples (0: until Ctrl-C)."),
    wait: float = typer.Option(10.0, "--wait", min=0.0, help="Seconds to wait for an exited writer to come back."),
    ns: Optional[str] = NsOption,
    as_json: bool = typer.Option(False, "--json", help="One JSON document per line."),
    full: bool = FullOption,
) -> None:
    """Reprint a table (or one field) at a fixed rate, read-only; follows a restarted writer."""
    reader, field = _open(ns, robot, target)
    clear = sys.stdout.isatty() and not as_json
    period = 1.0 / hz
    n = 0
    try:
        next_t = time.monotonic()
        while True:
            if not reader.is_current():  # writer restarted (or exited): follow the new segment
                reader.close()
                reader = _reattach(reader.name, wait, min(period, 0.1))
            values = _read_or_fail(reader, field)
            if as_json:
                typer.echo(json.dumps(_json_doc(reader, values, full)))
            else:
                block = _fmt_block(reader, values, header=True, full=full)
                typer.echo(("\x1b[H\x1b[J" + block) if clear else block + "\n")
            n += 1
            if count and n >= count:
                break
            next_t = max(next_t + period, time.monotonic())  # after a stall, no catch-up burst
            time.sleep(max(0.0, next_t - time.monotonic()))
    except KeyboardInterrupt:
        pass
    finally:
        reader.close()


@app.command("schema")
def schema(
    table: Optional[str] = typer.Argument(None, metavar="[TABLE]", help="MODULE.TABLE; default: list all tables."),
) -> None:
    """Show declared table schemas: fields with dtype, shape, unit and description."""
    if table is None:
        for key, s in TABLES.items():
            typer.echo(f"{key:<14} {len(s.fields):>3} fields  {s.desc}")
        return
    if table not in TABLES:
        _fail(f"unknown table {table!r}; tables: {', '.join(TABLES)}")
    typer.echo(TABLES[table].describe())


def _read_or_fail(reader: TableReader, field: Optional[str]) -> dict[str, Any]:
    try:
        return _sample(reader, field)
    except ShmError as err:
        _fail(str(err), 1)
