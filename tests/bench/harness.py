"""What every benchmark shares: worlds whose robot faults are collected, so a crashed robot's
software fails the benchmark instead of passing as "did not fall".

    from harness import bench_world
    with bench_world("single") as world:   # a sim.world.World; its faults are kept at exit
        ...

`touchline bench` (server/cli_bench.py) clears the log before a benchmark, and afterwards prints
every fault, appends `faults=N` to the summary line and exits non-zero when N > 0. A benchmark
that makes worlds some other way registers them with `watch(world)`; one whose robots run in
another process reports their faults with `LOG.add(t, robot, error)`.

Fault injection, for the test that shows a crashed robot fails every benchmark:
TOUCHLINE_BENCH_FAULT=<seconds> makes the controller of every robot of every benchmark world
raise once that much simulated time has passed (the controller is wrapped when it first runs
after that time, so it also hits software installed after the world was made).
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

from sim.world import World

FAULT_ENV = "TOUCHLINE_BENCH_FAULT"


class FaultLog:
    def __init__(self) -> None:
        self.faults: list[tuple[float, str, str]] = []  # (sim time, robot, error)
        self._worlds: list[World] = []

    def clear(self) -> None:
        self.faults.clear()
        self._worlds.clear()

    def watch(self, world: World) -> World:
        self._worlds.append(world)
        inject_at = os.environ.get(FAULT_ENV)
        if inject_at:
            world.tick_listeners.append(_Injector(float(inject_at)))
        return world

    def collect(self, world: World) -> None:
        """Keep the faults of a world that is about to close."""
        if world in self._worlds:
            self._worlds.remove(world)
            self.faults.extend((t, rid, err) for t, rid, err, _ in world.faults)

    def add(self, t: float, rid: str, err: str) -> None:
        """A fault seen outside this process's worlds, e.g. reported by a server the benchmark
        started (bench_stream reads them from the server's /api/events)."""
        self.faults.append((t, rid, err))

    def all(self) -> list[tuple[float, str, str]]:
        """The faults of closed worlds and of those still open."""
        return self.faults + [(t, rid, err) for w in self._worlds for t, rid, err, _ in w.faults]


class _Injector:
    """A tick listener that makes every robot's controller raise from `at_s` of sim time on."""

    def __init__(self, at_s: float):
        self.at_s = at_s

    def __call__(self, world: World) -> None:
        if world.time_s < self.at_s:
            return
        for rid, controller in list(world.controllers.items()):
            if not getattr(controller, "injected_fault", False):
                world.controllers[rid] = _raising(rid)


def _raising(rid: str):
    def controller() -> None:
        raise RuntimeError(f"fault injected into {rid}'s software ({FAULT_ENV})")

    controller.injected_fault = True
    return controller


LOG = FaultLog()


@contextlib.contextmanager
def bench_world(scene="single") -> Iterator[World]:
    """A World (scene name, path or SceneConfig) whose robot faults count against the benchmark."""
    world = World(scene)
    LOG.watch(world)
    try:
        yield world
    finally:
        LOG.collect(world)
        world.close()


def watch(world: World) -> World:
    return LOG.watch(world)


def to_playing(game, ready_s: float) -> None:
    """A game from initial to playing: `ready_s` of ready (the robots walk to their kick-off
    positions), a moment of set, then the whistle."""
    from sim.world import TICK_S

    game.step(10)
    game.gc.set_state("ready")
    game.step(round(ready_s / TICK_S))
    game.gc.set_state("set")
    game.step(10)
    game.gc.set_state("playing")


@contextlib.contextmanager
def physics_and_oracle_cpu() -> Iterator[dict[str, float]]:
    """CPU seconds spent in `mujoco.mj_step` and in the oracle's percepts while the block runs
    ({"physics": s, "oracle": s}; set them to 0 to count anew). Enter before making the game: the
    robots' software binds its percept source when it is installed."""
    import time

    import mujoco
    from sim.oracle import OracleSource

    spent = {"physics": 0.0, "oracle": 0.0}
    step, percepts = mujoco.mj_step, OracleSource.percepts

    def timed(key, fn):
        def wrapper(*args, **kw):
            t = time.process_time()
            try:
                return fn(*args, **kw)
            finally:
                spent[key] += time.process_time() - t
        return wrapper

    mujoco.mj_step, OracleSource.percepts = timed("physics", step), timed("oracle", percepts)
    try:
        yield spent
    finally:
        mujoco.mj_step, OracleSource.percepts = step, percepts
