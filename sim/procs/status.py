"""The simulator's process status on the blackboard (robot name "sim", table pcm.procs), for
`touchline top`: per robot its process's pid, ticks answered and missed, the last answer's lag,
cognition frames, tick and frame rates, its process's CPU use and state (ok / late / hung /
crashed), and the simulator's own tick rate, real-time factor and CPU use. Written about once a
second from the tick (cheap: a few /proc reads), so a reader sees how the game runs now.

Writes: pcm.procs (this process owns it; it goes with the simulator).
"""
from __future__ import annotations

import os
import time

from runtime.shm import Blackboard
from runtime.shm.tables import PCM_MAX_ROBOTS
from sim.world import TICK_S

READS = ()
WRITES = ("pcm.procs",)
STATUS_ROBOT = "sim"
INTERVAL_S = 1.0
LATE_S = 0.5          # no answer for this long: "late" (the hang timeout makes it "hung")
OK, LATE, HUNG, CRASHED = 0, 1, 2, 3
_CLK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process (Linux /proc; nan when it is gone)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            rest = f.read().rsplit(b")", 1)[1].split()
        return (int(rest[11]) + int(rest[12])) / _CLK
    except (OSError, IndexError, ValueError):
        return float("nan")


class StatusWriter:
    """pcm.procs of one ProcessSoftware; `update()` from every tick writes it once an interval."""

    def __init__(self, software, interval_s: float = INTERVAL_S):
        self.software = software
        self.interval_s = interval_s
        self.board = Blackboard(STATUS_ROBOT, software.ns, WRITES, reclaim=False)
        self.table = self.board["pcm.procs"]
        self._last = None   # (wall monotonic, tick, own cpu, {rid: (ticks, frames)}, {pid: cpu})
        self.update(force=True)

    def update(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and self._last is not None and now - self._last[0] < self.interval_s:
            return
        sw = self.software
        robots = list(sw._robots.values())[:PCM_MAX_ROBOTS]
        tick = sw.world.tick
        own = cpu_seconds(os.getpid())
        pids = {p.pid for p in robots if p.pid}
        cpus = {pid: cpu_seconds(pid) for pid in pids}
        counts = {p.robot_id: (p.ticks, p.frames) for p in robots}
        n = PCM_MAX_ROBOTS
        row = {k: [0.0] * n for k in ("pid", "ticks", "misses", "lag", "frames", "fps", "tps", "cpuPct", "state")}
        last = self._last
        dt = now - last[0] if last is not None else 0.0
        for k, p in enumerate(robots):
            row["pid"][k] = float(p.pid)
            row["ticks"][k] = float(p.ticks)
            row["misses"][k] = float(p.misses)
            row["lag"][k] = p.lag
            row["frames"][k] = float(p.frames)
            row["state"][k] = float(_state(p, now))
            if dt > 0:
                t0, f0 = last[3].get(p.robot_id, (p.ticks, p.frames))
                row["tps"][k] = (p.ticks - t0) / dt
                row["fps"][k] = (p.frames - f0) / dt
                c0 = last[4].get(p.pid)
                if c0 is not None and p.pid in cpus:
                    row["cpuPct"][k] = 100.0 * (cpus[p.pid] - c0) / dt
        tick_rate = (tick - last[1]) / dt if dt > 0 else 0.0
        values = dict(row, time=time.time(), tick=float(tick), tickRate=tick_rate,
                      rtf=tick_rate * TICK_S,
                      cpu=100.0 * (own - last[2]) / dt if dt > 0 else 0.0, nRobots=float(len(robots)),
                      robots=",".join(p.robot_id for p in robots))
        self.table.write(**values)
        self._last = (now, tick, own, counts, cpus)

    def close(self) -> None:
        self.board.close()


def _state(p, now: float) -> int:
    if p.fault is not None:
        return HUNG if "hung" in p.fault else CRASHED
    wk = p.worker
    if wk is None or not wk.alive:
        return CRASHED
    if wk.busy is not None and now - wk.released_at > LATE_S:
        return LATE
    return OK
