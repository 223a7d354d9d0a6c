"""Robot processes killed at random points: every fault is detected, every robot can be restarted,
and nothing is left behind — no segment in /dev/shm, no process — on any exit path: SIGKILL and
SIGTERM of a robot process (also in the middle of a tick), a hang (SIGSTOP), a normal close, an
exception in the simulator, and the simulator itself killed with SIGKILL.

The 10-cycle run is in the normal suite; the 50-cycle run is `long` (pytest -m long)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

from runtime.shm import list_segments
from sim.procs.host import ProcessSoftware
from sim.world import World
from tests.sim.procs_helpers import alive, leftovers, scene

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _cycles(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    ns = f"tkill{os.getpid()}n{n}"
    pids: set[int] = set()
    kinds = {"SIGKILL": 0, "SIGTERM": 0, "mid-tick": 0, "hang": 0}
    with World(scene("default", ["blue1", "blue2"], "process")) as w:
        sw = ProcessSoftware(w, ns, hang_timeout_s=0.3)
        try:
            pids.update(p.pid for p in sw.values())
            for cycle in range(n):
                w.step(int(rng.integers(0, 6)))
                victim = ["blue1", "blue2"][int(rng.integers(2))]
                pid = sw[victim].pid
                kind = ("hang" if cycle % 10 == 9 else
                        ("SIGKILL", "SIGTERM", "mid-tick")[int(rng.integers(3))])
                kinds[kind] += 1
                faults = len(w.faults)
                if kind == "mid-tick":  # while the world steps: during a tick, a write, a handshake ...
                    threading.Timer(float(rng.uniform(0.0, 0.02)), os.kill, (pid, signal.SIGKILL)).start()
                else:
                    os.kill(pid, {"SIGKILL": signal.SIGKILL, "SIGTERM": signal.SIGTERM,
                                  "hang": signal.SIGSTOP}[kind])
                for _ in range(200):
                    w.step(1)
                    if len(w.faults) > faults:
                        break
                (_, rid, err, _), = w.faults[faults:]
                assert rid == victim, (cycle, kind, err)
                assert ("hung" in err) if kind == "hang" else ("died" in err), (cycle, kind, err)
                assert not alive(pid), (cycle, kind)
                mine = [s.name for s in list_segments(ns) if f".{victim}." in s.name]
                assert sorted(n.split(".", 3)[3] for n in mine) == ["dcm.host", "dcm.sensor"], (cycle, mine)
                other = "blue2" if victim == "blue1" else "blue1"
                assert sw.running(other), (cycle, kind)
                pids.add(sw.restart(victim).pid)
                assert sw.running(victim)
            w.step(3)
            assert all(s["fault"] is None for s in sw.stats().values())
        finally:
            sw.close()
    assert leftovers(ns, pids) == ([], []), kinds
    assert min(kinds.values()) >= 1, kinds


def test_kill_cycles_10():
    _cycles(10, seed=1)


@pytest.mark.long
def test_kill_cycles_50():
    _cycles(50, seed=2)


def test_exception_in_the_simulator_leaves_nothing():
    ns = f"tkill{os.getpid()}exc"
    pids = []
    with pytest.raises(ZeroDivisionError):
        with World(scene("default", ["blue1"], "process")) as w, ProcessSoftware(w, ns) as sw:
            pids = [p.pid for p in sw.values()]
            w.step(3)
            1 / 0
    assert pids and leftovers(ns, pids) == ([], [])


HOST = textwrap.dedent("""
    import sys, time
    from sim.procs.host import ProcessSoftware
    from sim.world import World
    from tests.sim.procs_helpers import scene
    if __name__ == "__main__":
        w = World(scene("default", ["blue1", "blue2"], "process"))
        sw = ProcessSoftware(w, sys.argv[1])
        w.step(5)
        print(" ".join(str(p.pid) for p in sw.values()), flush=True)
        if sys.argv[2] == "spin":
            while True:
                w.step(1)
        time.sleep(60)
""")


@pytest.mark.parametrize("how", ["idle", "spin"])
def test_the_simulator_killed_leaves_no_robot_process_and_no_segment(tmp_path, how):
    """SIGKILL of the simulator (between ticks, or while it steps): its robot processes notice
    (pipe EOF, parent-death watch), remove their segments and the dead simulator's, and exit."""
    ns = f"tkill{os.getpid()}{how}"
    script = tmp_path / "host.py"
    script.write_text(HOST)
    host = subprocess.Popen([sys.executable, str(script), ns, how], stdout=subprocess.PIPE, cwd=ROOT,
                            env={**os.environ, "PYTHONPATH": ROOT})
    try:
        pids = [int(p) for p in host.stdout.readline().split()]
        assert len(pids) == 2 and all(alive(p) for p in pids)
        assert len(list_segments(ns)) > 0
        host.kill()
        host.wait()
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and leftovers(ns, pids) != ([], []):
            time.sleep(0.05)
        assert leftovers(ns, pids) == ([], [])
    finally:
        if host.poll() is None:
            host.kill()
            host.wait()
