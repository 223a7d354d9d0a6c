"""`touchline top`: the process-mode simulator's pcm.procs status, read by a real `touchline top
--once` subprocess from the real shared memory of a small running game."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.sim.procs_helpers import alive, leftovers, scene
from runtime.shm import attach
from sim.game import Game

ROOT = Path(__file__).resolve().parents[2]
PLAYERS = ["blue1", "blue2", "red2"]
ROW = re.compile(r"^\s*[│|]?\s*(\d+)\s*[│|]\s*([a-z0-9,]+)\s*[│|]\s*(\w+)\s*[│|]\s*([\d.]+|-)\s*[│|]\s*([\d.]+)\s*[│|]"
                 r"\s*([\d.]+)\s*[│|]\s*(\d+)\s*[│|]\s*([\d.]+)\s*[│|]\s*(\d+)", re.M)


def _top(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="160")
    env.pop("TOUCHLINE_SHM_NS", None)
    return subprocess.run([sys.executable, "-m", "server.cli", "top", "--once", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)


def _rows(out: str) -> dict[str, tuple]:
    """ROBOTS -> (pid, state, cpu, ticks/s, lag ms, missed, fps, ticks) from the printed table."""
    return {m[1]: (int(m[0]), m[2], float(m[3].replace("-", "nan")), float(m[4]), float(m[5]), int(m[6]), float(m[7]), int(m[8]))
            for m in ROW.findall(out)}


def _step_until_published(g: Game, ns: str) -> None:
    """Play until the simulator wrote a new status (about once a wall second)."""
    reader = attach("sim", "pcm.procs", ns)
    try:
        count = reader.write_count
        while reader.write_count == count:
            g.step(5)
    finally:
        reader.close()


def test_top_lists_the_robot_processes_of_a_running_game():
    ns = f"top{os.getpid()}"
    with Game(scene("game", PLAYERS, "process", robot_groups=2), ns, seed=3, ready_s=30.0) as g:
        g.step(5)
        g.gc.set_state("ready")
        _step_until_published(g, ns)   # the first may come at once (starting the processes took a second)
        _step_until_published(g, ns)
        first = _top("--ns", ns)
        assert first.returncode == 0, first.stderr
        assert f"simulator pid {os.getpid()}" in first.stdout and f"ns {ns}" in first.stdout, first.stdout
        rows = _rows(first.stdout)
        pids = {rid: s["pid"] for rid, s in g.software.stats().items()}
        # two processes: blue1+blue2 in one, red2 in the other (robot_groups = 2)
        assert set(rows) == {"blue1,blue2", "red2"}, first.stdout
        for robots, (pid, state, cpu, tps, lag, missed, fps, ticks) in rows.items():
            assert pid == pids[robots.split(",")[0]] and alive(pid), (robots, pid, pids)
            assert state == "ok" and missed == 0
            assert 0 < ticks <= g.world.tick and tps > 0 and 0 < cpu < 400 and 0 < lag < 1000
            assert fps > 0  # oracle cognition frames reach the robots
        _step_until_published(g, ns)
        second = _rows(_top("--ns", ns).stdout)
        assert set(second) == set(rows)
        for robots in rows:
            assert second[robots][0] == rows[robots][0], "the same processes"
            assert second[robots][7] > rows[robots][7], (robots, rows[robots], second[robots])
        # without --ns every simulator is listed, this one too
        assert f"ns {ns}" in _top().stdout
        # a robot process killed: the simulator records the fault, top shows it crashed, the others ok
        os.kill(pids["red2"], signal.SIGKILL)
        _step_until_published(g, ns)   # due at once (top took a second): written before the death was seen
        _step_until_published(g, ns)
        third = _rows(_top("--ns", ns).stdout)
        assert third["red2"][1] == "crashed" and third["blue1,blue2"][1] == "ok", third
        assert third["blue1,blue2"][7] > second["blue1,blue2"][7] and third["red2"][3] == 0
    segs, running = leftovers(ns, pids.values())
    assert segs == [] and running == [], (segs, running)


def test_top_without_a_simulator_says_so_and_exits_1():
    r = _top("--ns", f"nosuch{os.getpid()}")
    assert r.returncode == 1
    assert r.stderr.strip().startswith("no simulator running in namespace 'nosuch"), r.stderr
    assert r.stderr.count("\n") == 1 and r.stdout == ""
