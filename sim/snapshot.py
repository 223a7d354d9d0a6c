"""Pickling a running game's Python objects without copying what must stay shared.

A robot's software is a graph of plain Python objects (motion, walk, the FSMs, filters, random
generators, numpy arrays) that also points at things that are not its state: the World and its
MuJoCo model and data, the SimRobot ports, the blackboard's segments, the UDP hub, the field map.
`GamePickler` pickles the graph with those as *persistent ids* (named references, e.g.
("robot", "blue1"), ("writer", "blue1", <table>)), so a snapshot is one bytes object: immutable
(restore it as often as you like), compact, and restorable into another Game of the same scene,
whose objects the names are resolved against (`GameUnpickler`).

*Anchors* keep their identity across a restore: their state (`__dict__`) is pickled, and restoring
writes it back into the live object (`restore_anchor`), so every reference held from outside (the
world's controllers, bound methods in hook lists, the dashboard's FSM debugger, the walk tuner)
still points at the object that runs. Objects below the anchors are rebuilt from the pickle.
Some attributes are wiring, not state (an FSM's listeners that the debugger hooked in): `KEEP`
names them; they are neither pickled nor touched by a restore.

An object of a kind that can never be part of a snapshot (a socket, a thread lock, server code
hooked into the software) raises SnapshotError naming it, not pickle's bare "cannot pickle".

This is sim code, not robot software: it reads and writes no blackboard table.
"""
from __future__ import annotations

import io
import mmap
import pickle
import socket
import threading
import zlib
from typing import Any

import numpy as np

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

PROTOCOL = pickle.HIGHEST_PROTOCOL


class SnapshotError(RuntimeError):
    """The game holds something a snapshot cannot carry (named in the message)."""


def _keep() -> dict[type, tuple[str, ...]]:
    from runtime.fsm import Fsm
    from runtime.vision.vision import Vision

    # hooks the dashboard puts in: the FSM debugger's listeners, the vision debugger's result hook
    return {Fsm: ("listeners",), Vision: ("on_result",)}


KEEP: dict[type, tuple[str, ...]] = {}

_FORBIDDEN = (socket.socket, mmap.mmap, memoryview, type(threading.Lock()), type(threading.RLock()),
              threading.Thread, threading.Event)


def _verdict(tp: type) -> str | None:
    """Why objects of this type cannot go into a snapshot unless they are shared (None: they can)."""
    if issubclass(tp, _FORBIDDEN):
        return f"a {tp.__module__}.{tp.__qualname__} (operating-system resource)"
    module = getattr(tp, "__module__", "") or ""
    if module.startswith("server.") or module == "server":
        return f"a {module}.{tp.__qualname__} (dashboard code hooked into the game)"
    if module.startswith("mujoco"):
        return f"a {module}.{tp.__qualname__} (MuJoCo object that is not the world's model or data)"
    return None


class GamePickler(pickle.Pickler):
    """Pickles with `shared` (id(obj) -> name) as named references; refuses the unpicklable kinds.
    `reducer_override` (not `persistent_id`) because pickle skips it for ints, floats, strings and
    plain containers: a robot's state is ~10^5 such objects, and a Python call each tripled the cost."""

    def __init__(self, file, shared: dict[int, tuple]):
        super().__init__(file, protocol=PROTOCOL)
        self._shared = shared
        self._verdicts: dict[type, str | None] = {}

    def reducer_override(self, obj: Any):
        name = self._shared.get(id(obj))
        if name is not None:
            return _shared_ref, (name,)
        tp = type(obj)
        if tp is np.ndarray and obj.base is not None:
            base = obj.base
            while isinstance(base, np.ndarray) and base.base is not None:
                base = base.base
            if isinstance(base, memoryview):
                base = base.obj  # arrays a pickle made are views of its bytearrays: those are fine
            if isinstance(base, mmap.mmap):
                raise SnapshotError("cannot snapshot the game: its state holds a numpy view of shared memory "
                                    f"that is not a table field's view (writer.view): shape {obj.shape}, "
                                    f"dtype {obj.dtype}")
        try:
            why = self._verdicts[tp]
        except KeyError:
            why = self._verdicts[tp] = _verdict(tp)
        if why is not None:
            raise SnapshotError(f"cannot snapshot the game: its state holds {why}: {obj!r:.120}")
        return NotImplemented


def _shared_ref(name: tuple) -> Any:
    """Stands for a shared object in the pickle; GameUnpickler swaps in its own lookup."""
    raise SnapshotError(f"a game snapshot refers to {name!r}: load it with sim.snapshot.loads")


class GameUnpickler(pickle.Unpickler):
    """Resolves the named references against `objects` (the target game's shared objects)."""

    def __init__(self, file, objects: dict[tuple, Any]):
        super().__init__(file)
        self._objects = objects

    def find_class(self, module: str, name: str):
        if module == __name__ and name == "_shared_ref":
            return self._resolve
        return super().find_class(module, name)

    def _resolve(self, name: tuple) -> Any:
        try:
            return self._objects[name]
        except KeyError:
            raise KeyError(f"the snapshot refers to {name!r}, which this game does not have") from None


def dumps(obj: Any, shared: dict[tuple, Any], level: int = 1) -> bytes:
    """The pickle of `obj` with `shared` (name -> object) as references, zlib-compressed at `level`
    (1: ~3x smaller for ~25% more time; 0: none)."""
    buf = io.BytesIO()
    try:
        GamePickler(buf, {id(o): name for name, o in shared.items()}).dump(obj)
    except SnapshotError:
        raise
    except (pickle.PicklingError, TypeError, AttributeError, RecursionError) as err:
        # e.g. a closure someone put into a robot's software: one error type, saying what it was
        raise SnapshotError(f"cannot snapshot the game: {type(err).__name__}: {err}") from err
    raw = buf.getvalue()
    return zlib.compress(raw, level) if level else b"raw:" + raw


def loads(data: bytes, shared: dict[tuple, Any]) -> Any:
    raw = data[4:] if data[:4] == b"raw:" else zlib.decompress(data)
    return GameUnpickler(io.BytesIO(raw), shared).load()


def _kept(obj: Any) -> tuple[str, ...]:
    if not KEEP:
        KEEP.update(_keep())
    for tp, names in KEEP.items():
        if isinstance(obj, tp):  # subclasses too (the behaviour's machines are Fsm subclasses)
            return names
    return ()


def anchor_state(obj: Any) -> dict[str, Any]:
    """What of an anchor goes into the snapshot: its attributes but the wiring ones."""
    keep = _kept(obj)
    state = vars(obj)
    return {k: v for k, v in state.items() if k not in keep} if keep else state


def restore_anchor(obj: Any, state: dict[str, Any]) -> None:
    """Write a pickled state back into the live object (its wiring attributes stay as they are)."""
    keep = _kept(obj)
    live = vars(obj)
    kept = {k: live[k] for k in keep if k in live}
    live.clear()
    live.update(state)
    live.update(kept)
