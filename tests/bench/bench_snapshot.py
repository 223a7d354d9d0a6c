"""Timeline benchmark (issue 16 item 6): what a game snapshot costs.

World: the game scene (5 v 5, every robot's whole software on oracle percepts, the built-in
GameController over real UDP), taken to playing; then `snapshots` snapshots, one every `every_s`
seconds of play, and as many restores.

Figures (medians over the snapshots, wall time with time.perf_counter):
- snapshot_ms: Game.snapshot() (world state, every robot's software pickled, blackboards, GC,
  hub queues, events; zlib level 1).
- restore_ms: Game.restore() of the last one.
- snapshot_kb: the snapshot's size in memory (what the server's ring holds per snapshot).
- overhead_pct: snapshot_ms over the wall time of the `every_s` of play between two snapshots
  (what the dashboard's timeline costs at that interval).

Summary line: `snapshot ms=… restore_ms=… kb=… overhead_pct=… robots=…`
"""
from __future__ import annotations

import statistics
import time

from harness import LOG, watch
from sim.game import Game

QUICK = {"snapshots": 1, "every_s": 0.5}  # options of a quick run (tests/server/test_bench_faults.py)


def run(snapshots: int = 5, every_s: float = 1.0, scene: str = "game") -> str:
    """Snapshot and restore cost of a playing game."""
    with Game(scene) as game:
        watch(game.world)  # a robot whose software raises fails the benchmark
        if game.gc is not None:
            game.gc.set_state("ready")
            game.step(30)
            game.gc.set_state("set")
            game.step(10)
            game.gc.set_state("playing")
        snap_ms, sizes, play_ms, restore_ms = [], [], [], []
        snap = None
        for _ in range(snapshots):
            t0 = time.perf_counter()
            game.run_for(every_s)
            play_ms.append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            snap = game.snapshot()
            snap_ms.append((time.perf_counter() - t0) * 1e3)
            sizes.append(snap.size_bytes / 1024)
        for _ in range(3):
            t0 = time.perf_counter()
            game.restore(snap)
            restore_ms.append((time.perf_counter() - t0) * 1e3)
        robots = len(game.world.robot_ids)
        LOG.collect(game.world)
    s, r, kb = statistics.median(snap_ms), statistics.median(restore_ms), statistics.median(sizes)
    overhead = 100 * s / statistics.median(play_ms)
    print(f"snapshot: {robots} robots, every {every_s:g} s of play: snapshot {s:.1f} ms "
          f"(min {min(snap_ms):.1f}, max {max(snap_ms):.1f}), restore {r:.1f} ms, {kb:.0f} KiB per snapshot; "
          f"{every_s:g} s of play took {statistics.median(play_ms):.0f} ms")
    return f"snapshot ms={s:.1f} restore_ms={r:.1f} kb={kb:.0f} overhead_pct={overhead:.1f} robots={robots}"
