"""One POSIX shared-memory segment per robot and table: layout, ownership, seqlock writer and reader.

Segments are files in /dev/shm opened with os.open + mmap. We do not use
multiprocessing.shared_memory: its resource tracker unlinks a segment when any process that
attached to it exits, so a reader could destroy the writer's table.

Name: `tl.<namespace>.<robot>.<module>.<table>`, e.g. /dev/shm/tl.default.blue1.dcm.sensor.

Layout (little-endian):

    0    magic "TLSHM\\0\\0\\0"         written last by the creator: a reader never sees half a header
    8    u32 layout version, u32 header size
    16   u64 seq                      seqlock: odd while a write is in progress
    24   u64 owner pid
    32   u64 owner start time         clock ticks since boot, /proc/<pid>/stat field 22 (pid reuse)
    40   u64 write count              completed write sections
    48   u64 schema offset, u64 schema size   (schema = TableSchema JSON, so readers need nothing else)
    64   u64 data offset,   u64 data size     (data block 64-byte aligned)
    ...  reserved to HEADER_SIZE

Memory ordering: the seqlock relies on stores and loads becoming visible in program order, which
holds on x86-64 (the NAO's Atom and our dev machines); each seq/data access below is one
interpreter step, so Python does not reorder them either.

Liveness is "the owner pid runs and has the recorded start time" (Linux /proc): it survives pid
reuse and SIGKILL. A writer in another pid namespace sharing /dev/shm would look dead.
"""
from __future__ import annotations

import fcntl
import mmap
import os
import re
import struct
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .schema import Field, TableSchema

SHM_DIR = "/dev/shm"
PREFIX = "tl"
MAGIC = b"TLSHM\x00\x00\x00"
LAYOUT_VERSION = 1
HEADER_SIZE = 128
DATA_ALIGN = 64
SEGMENT_MODE = 0o644  # other users may read, only the owner writes

# u64 slots of the header (index = byte offset / 8)
_SEQ, _PID, _START, _WRITES, _SCHEMA_OFF, _SCHEMA_SIZE, _DATA_OFF, _DATA_SIZE = range(2, 10)
_HEADER = struct.Struct("<8sII8Q")

# A segment whose header is still invalid after this long was abandoned mid-creation.
_INCOMPLETE_GRACE_S = 2.0

_PART = re.compile(r"^[A-Za-z0-9_-]+$")


class ShmError(RuntimeError):
    """Base class for blackboard errors; `str()` is a one-line user-facing message."""


class SegmentOwnedError(ShmError):
    """Another live process owns the segment name we want to create."""


class SegmentNotFound(ShmError):
    """No segment with that name exists."""


class SegmentBusy(ShmError):
    """No consistent read within the timeout (writer stuck or died mid-write)."""


# ---- names ----------------------------------------------------------------------------------------

def check_part(value: str, what: str) -> str:
    if not _PART.match(value or ""):
        raise ValueError(f"bad {what} {value!r}: use letters, digits, '_' and '-' (no dots)")
    return value


def segment_name(namespace: str, robot: str, table_key: str) -> str:
    check_part(namespace, "namespace")
    check_part(robot, "robot name")
    module, _, table = table_key.partition(".")
    check_part(module, "module name")
    check_part(table, "table name")
    return f"{PREFIX}.{namespace}.{robot}.{module}.{table}"


def parse_segment_name(name: str) -> tuple[str, str, str] | None:
    """(namespace, robot, 'module.table') for one of our names, else None."""
    parts = name.split(".")
    if len(parts) != 5 or parts[0] != PREFIX or not all(_PART.match(p) for p in parts[1:]):
        return None
    return parts[1], parts[2], f"{parts[3]}.{parts[4]}"


def segment_path(name: str) -> str:
    return os.path.join(SHM_DIR, name)


# ---- process identity -----------------------------------------------------------------------------

def proc_start_ticks(pid: int) -> int | None:
    """Start time of a running (non-zombie) process in clock ticks since boot, or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return None
    rest = stat[stat.rindex(b")") + 2:].split()  # comm may contain spaces and parentheses
    if rest[0] in (b"Z", b"X"):  # killed but not yet reaped: already dead for our purposes
        return None
    return int(rest[19])  # field 22; rest starts at field 3


_SELF: tuple[int, int] | None = None


def self_identity() -> tuple[int, int]:
    """(pid, start ticks) of this process; recomputed after fork."""
    global _SELF
    pid = os.getpid()
    if _SELF is None or _SELF[0] != pid:
        _SELF = (pid, proc_start_ticks(pid) or 0)
    return _SELF


def owner_alive(pid: int, start_ticks: int) -> bool:
    """True if `pid` runs and is the same process that recorded `start_ticks` (not a reused pid)."""
    return pid > 0 and proc_start_ticks(pid) == start_ticks


# ---- header ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Header:
    version: int
    seq: int
    owner_pid: int
    owner_start: int
    write_count: int
    schema_offset: int
    schema_size: int
    data_offset: int
    data_size: int

    @property
    def owner_alive(self) -> bool:
        return owner_alive(self.owner_pid, self.owner_start)


def _parse_header(raw: bytes, file_size: int) -> Header | None:
    """The header, or None if the segment is not (yet) a complete segment of our layout."""
    if len(raw) < _HEADER.size:
        return None
    magic, version, header_size, *q = _HEADER.unpack_from(raw)
    if magic != MAGIC or version != LAYOUT_VERSION or header_size != HEADER_SIZE:
        return None
    h = Header(version, q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7])
    if h.schema_offset + h.schema_size > file_size or h.data_offset + h.data_size > file_size:
        return None
    return h


def read_header(path: str) -> tuple[Header | None, os.stat_result]:
    """Header and stat of a segment file without mapping it (raises FileNotFoundError)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        st = os.fstat(fd)
        return _parse_header(os.pread(fd, _HEADER.size, 0), st.st_size), st
    finally:
        os.close(fd)


def _is_stale(header: Header | None, st: os.stat_result) -> bool:
    if header is None:
        return time.time() - st.st_mtime > _INCOMPLETE_GRACE_S
    return not header.owner_alive


def remove_if_stale(path: str) -> bool:
    """Unlink `path` if its owner is dead (or it was abandoned mid-creation).

    Returns True if the name is now free. A flock on the old file serialises concurrent
    reclaimers, and the inode check makes sure we unlink the file we inspected, not a fresh one.
    """
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        st = os.fstat(fd)
        try:
            now = os.stat(path)
        except FileNotFoundError:
            return True
        if (now.st_ino, now.st_dev) != (st.st_ino, st.st_dev):
            return False  # replaced meanwhile; the caller looks again
        header = _parse_header(os.pread(fd, _HEADER.size, 0), st.st_size)
        if not _is_stale(header, st):
            return False
        os.unlink(path)
        return True
    finally:
        os.close(fd)


# ---- writer ---------------------------------------------------------------------------------------

def _encode(f: Field, value: Any) -> Any:
    """Text fields take str (UTF-8); refuse values that would be silently truncated."""
    if isinstance(value, str):
        value = value.encode("utf-8")
    if isinstance(value, bytes) and len(value) > f.np_dtype.itemsize:
        raise ValueError(f"field {f.name!r} holds at most {f.np_dtype.itemsize} bytes, got {len(value)}")
    return value


class _Decoder:
    """Turns a copied data block into {field: value} with one frombuffer per dtype and cheap slices
    (per-field frombuffer calls cost ~3 us each; this keeps a 50-field read near 10 us)."""

    def __init__(self, schema: TableSchema):
        # (name, dtype or None for text, start index, end index, reshape-to or None, field)
        self.plan: list[tuple[str, str | None, int, int, tuple[int, ...] | None, Field]] = []
        self.dtypes = sorted({f.dtype for f in schema.fields if not f.is_text})
        for f in schema.fields:
            off = schema.offsets[f.name]
            if f.is_text:
                self.plan.append((f.name, None, off, off, None, f))
            else:
                start = off // f.np_dtype.itemsize  # fields are 8-byte aligned: exact
                self.plan.append((f.name, f.dtype, start, start + f.count,
                                  f.shape if len(f.shape) > 1 else None, f))

    def __call__(self, block: bytearray) -> dict[str, Any]:
        bases = {dt: np.frombuffer(block, dt) for dt in self.dtypes}
        out: dict[str, Any] = {}
        for name, dt, start, end, reshape, f in self.plan:
            if dt is None:
                out[name] = _decode_text(f, block, start)
            elif not f.shape:
                out[name] = bases[dt][start]
            elif reshape is None:
                out[name] = bases[dt][start:end]
            else:
                out[name] = bases[dt][start:end].reshape(reshape)
        return out

    @staticmethod
    def field(f: Field, raw: bytearray) -> Any:
        if f.is_text:
            return _decode_text(f, raw, 0)
        a = np.frombuffer(raw, f.np_dtype, f.count)
        return a.reshape(f.shape) if f.shape else a[0]


def _decode_text(f: Field, block: bytearray, off: int) -> Any:
    """Text scalars read back as str; text arrays as numpy bytes arrays."""
    if f.shape:
        return np.frombuffer(block, f.np_dtype, f.count, off).reshape(f.shape)
    return bytes(block[off:off + f.nbytes]).rstrip(b"\0").decode("utf-8", errors="replace")


class _Section:
    """Context manager for TableWriter.section() (a class: half the cost of @contextmanager)."""

    __slots__ = ("_w",)

    def __init__(self, writer: TableWriter):
        self._w = writer

    def __enter__(self) -> TableWriter:
        self._w._begin()
        return self._w

    def __exit__(self, *exc: object) -> None:
        self._w._end()


class TableWriter:
    """The single writer of one segment. Create it through `Blackboard` (or `TableWriter.create`)."""

    def __init__(self, name: str, schema: TableSchema, mm: mmap.mmap, ino: tuple[int, int], owner: tuple[int, int]):
        self.name = name
        self.schema = schema
        self.path = segment_path(name)
        self._mm = mm
        self._ino = ino
        self._owner = owner
        self._hdr = memoryview(mm)[:HEADER_SIZE].cast("Q")
        self._seq = self._hdr[_SEQ]
        data_off = self._hdr[_DATA_OFF]
        self._data = memoryview(mm)[data_off:data_off + schema.data_size]
        self._views: dict[str, np.ndarray] = {
            f.name: np.ndarray(f.shape, f.np_dtype, buffer=mm, offset=data_off + schema.offsets[f.name])
            for f in schema.fields
        }
        self._fields = {f.name: f for f in schema.fields}
        self._text = frozenset(f.name for f in schema.fields if f.is_text)  # precomputed: hot path
        # float64 scalars are most of what the 100 Hz loop writes: a float goes straight into the block
        # as a double (half the cost of a numpy 0-d assignment); fields are 8-byte aligned
        self._doubles = self._data[:len(self._data) // 8 * 8].cast("d")
        self._f8_index = {f.name: schema.offsets[f.name] // 8 for f in schema.fields
                          if f.dtype == "<f8" and not f.shape and sys.byteorder == "little"}  # "d" is native
        # short float64 vectors given as tuples or lists (poses, velocities) go in element by element
        # (a third of numpy's cost for 2-4 elements): (first index, length) of every 1-D one
        self._f8_vectors = {f.name: (schema.offsets[f.name] // 8, f.shape[0]) for f in schema.fields
                            if f.dtype == "<f8" and len(f.shape) == 1 and sys.byteorder == "little"}
        # the text last written to each text field by write_many: the same text again is not
        # re-encoded and re-written (state names repeat every tick). write_raw forgets it; a field
        # whose view() was handed out is never skipped (its holder may have written to it)
        self._text_last: dict[str, str] = {}
        self._text_viewed: set[str] = set()
        self._decode = _Decoder(schema)
        self._depth = 0
        self._section = _Section(self)
        self.closed = False

    # -- creation ----------------------------------------------------------------------------------

    @classmethod
    def create(cls, namespace: str, robot: str, schema: TableSchema, timeout_s: float = 3.0) -> TableWriter:
        """Create the segment, reclaiming a stale one; SegmentOwnedError if a live process owns it."""
        name = segment_name(namespace, robot, schema.key)
        path = segment_path(name)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, SEGMENT_MODE)
                break
            except FileExistsError:
                pass
            try:
                if remove_if_stale(path):
                    continue
            except PermissionError:
                raise ShmError(f"shm segment {name} is a stale segment of another user; "
                               f"remove {path} or use another namespace") from None
            try:
                header, _ = read_header(path)
            except FileNotFoundError:
                continue
            if header is not None and header.owner_alive:
                if (header.owner_pid, header.owner_start) == self_identity():
                    raise SegmentOwnedError(f"shm segment {name} is owned by this process (pid {header.owner_pid}); "
                                            f"close the other Blackboard first")
                raise SegmentOwnedError(f"shm segment {name} is owned by live process (pid {header.owner_pid}); "
                                        f"stop it or use another namespace (TOUCHLINE_SHM_NS)")
            if time.monotonic() > deadline:
                raise SegmentOwnedError(f"shm segment {name} exists and is still being created by another process")
            time.sleep(0.01)  # someone is creating it right now; look again
        try:
            return cls._initialise(fd, name, schema)
        except BaseException:
            os.unlink(path)
            raise
        finally:
            os.close(fd)

    @classmethod
    def _initialise(cls, fd: int, name: str, schema: TableSchema) -> TableWriter:
        schema_bytes = schema.to_json().encode("utf-8")
        data_off = -(-(HEADER_SIZE + len(schema_bytes)) // DATA_ALIGN) * DATA_ALIGN
        total = -(-(data_off + schema.data_size) // DATA_ALIGN) * DATA_ALIGN
        os.ftruncate(fd, total)  # zero-filled
        mm = mmap.mmap(fd, total, flags=mmap.MAP_SHARED, prot=mmap.PROT_READ | mmap.PROT_WRITE)
        owner = self_identity()
        mm[HEADER_SIZE:HEADER_SIZE + len(schema_bytes)] = schema_bytes
        mm[:_HEADER.size] = _HEADER.pack(b"\0" * 8, LAYOUT_VERSION, HEADER_SIZE, 0, owner[0], owner[1], 0,
                                         HEADER_SIZE, len(schema_bytes), data_off, schema.data_size)
        mm[:8] = MAGIC  # last: the segment is now complete
        st = os.fstat(fd)
        return cls(name, schema, mm, (st.st_ino, st.st_dev), owner)

    # -- writing -----------------------------------------------------------------------------------

    def _begin(self) -> None:
        if self.closed:
            raise ShmError(f"writer of {self.name} is closed")
        if self._depth == 0:
            self._seq += 1
            self._hdr[_SEQ] = self._seq  # odd: write in progress
        self._depth += 1

    def _end(self) -> None:
        if self.closed:
            return  # closed mid-section (e.g. by the SIGTERM handler): the header is gone
        self._depth -= 1
        if self._depth == 0:
            self._hdr[_WRITES] += 1
            self._seq += 1
            self._hdr[_SEQ] = self._seq  # even: consistent again

    def section(self) -> _Section:
        """`with writer.section():` is one seqlock write section: readers retry until it ends.
        Nested sections count as one. Use it around writes through `view()`;
        `write`/`write_many` open their own."""
        return self._section

    def write_many(self, values: dict[str, Any]) -> None:
        """Write several fields in one seqlock section (missing fields keep their values).

        Values broadcast like numpy assignment; a value numpy rejects (wrong shape) raises after
        the fields before it in `values` were written."""
        if self.closed:
            raise ShmError(f"writer of {self.name} is closed")
        views, fields, text, doubles, f8 = self._views, self._fields, self._text, self._doubles, self._f8_index
        vectors, text_last = self._f8_vectors, self._text_last
        if not values.keys() <= views.keys():  # one set operation; the loop names the first unknown field
            for key in values:
                if key not in views:
                    raise KeyError(f"table {self.schema.key} has no field {key!r}; "
                                   f"fields: {', '.join(self.schema.field_names)}")
        self._begin()
        try:
            for key, value in values.items():
                kind = type(value)
                if kind is float:
                    i = f8.get(key)
                    if i is not None:
                        doubles[i] = value
                        continue
                elif kind is tuple or kind is list:
                    vec = vectors.get(key)
                    if vec is not None and len(value) == vec[1]:
                        try:
                            for i, v in enumerate(value, vec[0]):
                                doubles[i] = v
                            continue
                        except TypeError:
                            pass  # not all numbers: numpy converts or names the problem
                elif kind is str and key in text:
                    if text_last.get(key) == value:
                        continue
                    views[key][...] = _encode(fields[key], value)
                    if key not in self._text_viewed:
                        text_last[key] = value
                    continue
                if key in text:
                    text_last.pop(key, None)
                    value = _encode(fields[key], value)
                views[key][...] = value
        finally:
            self._end()

    def write(self, **values: Any) -> None:
        self.write_many(values)

    def view(self, name: str, *, writes: bool = True) -> np.ndarray:
        """A writable numpy view of one field in shared memory, for hot paths.

        Mutate it inside `with writer.section():` so readers see the change atomically.
        `writes=False`: the caller only reads it (an in-process reader such as the behaviour's
        WorldView), so write_many may go on skipping a text field's repeated text.
        """
        try:
            view = self._views[name]
        except KeyError:
            raise KeyError(f"table {self.schema.key} has no field {name!r}; "
                           f"fields: {', '.join(self.schema.field_names)}") from None
        if writes and name in self._text:
            self._text_viewed.add(name)
            self._text_last.pop(name, None)
        return view

    def float64_block(self) -> tuple[memoryview, dict[str, int]]:
        """The data block as float64s (a memoryview) and the first index in it of every float64
        field: a hot path reads a scalar as a plain float (`d[i]`, `d[i + 1]` for a vector's next
        element) at a third of the cost of numpy's 0-d indexing. Only little-endian hosts ("d" is
        native); elsewhere the dict is empty. Read it before anything else writes in the same thread."""
        index = {f.name: self.schema.offsets[f.name] // 8 for f in self.schema.fields
                 if f.dtype == "<f8" and sys.byteorder == "little"}
        return self._doubles, index

    def numeric_views(self) -> dict[str, np.ndarray]:
        """Views of every numeric (non-string) field, by name: what a hot path reads each tick
        without a copy (read them before anything else writes in the same thread)."""
        return {f.name: self._views[f.name] for f in self.schema.fields if not f.dtype.startswith("|S")}

    def read(self) -> dict[str, Any]:
        """Copies of all fields (the writer's own data needs no seqlock)."""
        return self._decode(bytearray(self._data))

    def read_raw(self) -> bytes:
        return bytes(self._data)

    def write_raw(self, block: bytes) -> None:
        """Replace the whole data block (restoring a snapshot); sizes must match."""
        if len(block) != len(self._data):
            raise ValueError(f"{self.schema.key}: raw block is {len(block)} bytes, expected {len(self._data)}")
        with self.section():
            self._data[:] = block
            self._text_last.clear()

    @property
    def write_count(self) -> int:
        return self._hdr[_WRITES]

    # -- teardown ----------------------------------------------------------------------------------

    def close(self, unlink: bool = True) -> None:
        """Unmap and (by default) unlink. Only the creating process unlinks (not a forked child),
        and only if the name still refers to our file (it may have been reclaimed)."""
        if self.closed:
            return
        self.closed = True
        if unlink and os.getpid() == self._owner[0]:
            try:
                st = os.stat(self.path)
                if (st.st_ino, st.st_dev) == self._ino:
                    os.unlink(self.path)
            except FileNotFoundError:
                pass
        self._views.clear()
        self._doubles.release()
        self._hdr.release()
        self._data.release()
        try:
            self._mm.close()
        except BufferError:
            pass  # a caller still holds a view(); the mapping goes when that view does

    def __enter__(self) -> TableWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"TableWriter({self.name!r})"


# ---- reader ---------------------------------------------------------------------------------------

class TableReader:
    """Read-only view of a segment: O_RDONLY + PROT_READ, so it cannot modify or delete anything."""

    def __init__(self, name: str, attach_timeout_s: float = 0.5):
        self.name = name
        self.path = segment_path(name)
        parsed = parse_segment_name(name)
        self.namespace, self.robot, self.key = parsed if parsed else ("", "", "")
        deadline = time.monotonic() + attach_timeout_s
        while True:
            try:
                fd = os.open(self.path, os.O_RDONLY)
            except FileNotFoundError:
                raise SegmentNotFound(f"no shm segment {name}") from None
            try:
                st = os.fstat(fd)
                header = _parse_header(os.pread(fd, _HEADER.size, 0), st.st_size)
                if header is not None:
                    mm = mmap.mmap(fd, st.st_size, flags=mmap.MAP_SHARED, prot=mmap.PROT_READ)
                    break
            finally:
                os.close(fd)
            if time.monotonic() > deadline:
                raise ShmError(f"shm segment {name} is not a complete Touchline segment")
            time.sleep(0.005)  # being created right now
        self._mm = mm
        self._ino = (st.st_ino, st.st_dev)
        self.size_bytes = st.st_size
        self._hdr = memoryview(mm)[:HEADER_SIZE].cast("Q")
        self.schema = TableSchema.from_json(mm[header.schema_offset:header.schema_offset + header.schema_size])
        self._data = memoryview(mm)[header.data_offset:header.data_offset + header.data_size]
        self._decode = _Decoder(self.schema)
        self.closed = False

    @classmethod
    def attach(cls, namespace: str, robot: str, table_key: str) -> TableReader:
        return cls(segment_name(namespace, robot, table_key))

    # -- reading -----------------------------------------------------------------------------------

    def _consistent(self, copy: Any, timeout_s: float) -> Any:
        hdr = self._hdr
        deadline = None
        spins = 0
        while True:
            s1 = hdr[_SEQ]
            if not s1 & 1:
                out = copy()
                if hdr[_SEQ] == s1:
                    return out
            spins += 1
            if spins > 100:  # the writer is slow or gone: stop burning the CPU it needs
                now = time.monotonic()
                if deadline is None:
                    deadline = now + timeout_s
                elif now > deadline:
                    pid = hdr[_PID]
                    why = "it died mid-write" if not self.owner_alive else "the writer is stuck mid-write"
                    raise SegmentBusy(f"no consistent read of {self.name} within {timeout_s} s: {why} (pid {pid})")
                time.sleep(0.0001)

    def read(self, timeout_s: float = 0.5) -> dict[str, Any]:
        """A consistent snapshot: {field: numpy copy}; scalars are numpy scalars, text is str."""
        data = self._data
        return self._decode(self._consistent(lambda: bytearray(data), timeout_s))

    def read_field(self, name: str, timeout_s: float = 0.5) -> Any:
        f = self.schema.field(name)
        off = self.schema.offsets[name]
        part = self._data[off:off + f.nbytes]
        try:
            raw = self._consistent(lambda: bytearray(part), timeout_s)
        finally:
            part.release()
        return _Decoder.field(f, raw)

    def read_raw(self, timeout_s: float = 0.5) -> bytes:
        """The consistent data block as bytes (`np.frombuffer(raw, reader.schema.dtype)`)."""
        data = self._data
        return self._consistent(lambda: bytes(data), timeout_s)

    def read_with(self, copy, timeout_s: float = 0.5) -> Any:
        """`copy(block)` on the data block (a read-only memoryview), retried until no write overlapped
        it: for a hot path that copies only part of a large table (e.g. a length field, then that
        many payload bytes). `copy` must copy what it keeps (the view changes under it)."""
        data = self._data
        return self._consistent(lambda: copy(data), timeout_s)

    # -- status ------------------------------------------------------------------------------------

    @property
    def write_count(self) -> int:
        return self._hdr[_WRITES]

    @property
    def owner_pid(self) -> int:
        return self._hdr[_PID]

    @property
    def owner_alive(self) -> bool:
        return owner_alive(self._hdr[_PID], self._hdr[_START])

    def is_current(self) -> bool:
        """False once the segment was unlinked or replaced by a new writer (then attach again)."""
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            return False
        return (st.st_ino, st.st_dev) == self._ino

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self._hdr.release()
        self._data.release()
        self._mm.close()

    def __enter__(self) -> TableReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"TableReader({self.name!r})"


# ---- discovery ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SegmentInfo:
    name: str
    namespace: str
    robot: str
    table: str
    owner_pid: int
    alive: bool
    size_bytes: int
    write_count: int
    complete: bool  # False: not (yet) a valid segment

    @property
    def path(self) -> str:
        return segment_path(self.name)


def list_segments(namespace: str | None = None) -> list[SegmentInfo]:
    """Our segments in /dev/shm (optionally of one namespace), sorted by name. Reads headers only."""
    out = []
    try:
        names = os.listdir(SHM_DIR)
    except FileNotFoundError:
        return []
    for name in sorted(names):
        parsed = parse_segment_name(name)
        if parsed is None or (namespace is not None and parsed[0] != namespace):
            continue
        try:
            header, st = read_header(segment_path(name))
        except (FileNotFoundError, PermissionError):
            continue
        if header is None:
            out.append(SegmentInfo(name, *parsed, 0, False, st.st_size, 0, False))
        else:
            out.append(SegmentInfo(name, *parsed, header.owner_pid, header.owner_alive, st.st_size,
                                   header.write_count, True))
    return out


def reclaim_stale(namespace: str) -> list[str]:
    """Unlink the segments of `namespace` whose owner is dead or whose pid was reused; returns their names."""
    check_part(namespace, "namespace")
    removed = []
    for info in list_segments(namespace):
        if not info.alive:
            try:
                if remove_if_stale(info.path):
                    removed.append(info.name)
            except PermissionError:
                pass  # another user's segment: not ours to remove
    return removed
