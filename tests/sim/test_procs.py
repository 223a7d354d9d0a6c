"""Process mode (sim/procs): each robot's software in its own spawned OS process, in lockstep with
the simulator through its shared-memory blackboard. Real processes, real shm, real UDP (the game's
hub, the GameController), real signals; nothing of the mechanism is replaced.

Kept short: spawning a robot process costs about a second of CPU on this machine."""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from tests.sim.procs_helpers import alive, leftovers, scene
from runtime.shm import attach
from sim.game import Game
from sim.procs.host import ProcessSoftware, RobotProcessFault
from sim.scene import load_scene
from sim.software import install_software
from sim.world import World

PLAYERS = ["blue1", "blue2", "red2"]  # two team-mates (team messages) and an opponent, all on oracle percepts


def _game_run(mode: str, ticks: int, ns: str | None = None, stall=None, **info):
    with Game(scene("game", PLAYERS, mode, **info), ns, seed=11, ready_s=30.0) as g:
        g.step(5)
        g.gc.set_state("ready")
        for t in range(ticks):
            if stall is not None and t == 40:
                stall(g)
            g.step(1)
        events = [(e.time_s, e.kind, e.message) for e in g.events]
        sent = {c: t["messages"] for c, t in (g.result()["team_messages"] or {}).items()}
        return (g.world.data.qpos.copy(), g.world.sensors.q.copy(), g.world.servo.command.copy(), events,
                g.result()["score"], sent, [f[:3] for f in g.world.faults],
                g.software.stats() if mode == "process" else None, g.result()["stats"],
                {rid: float(g.software[rid].blackboard["gcm.team"].view("role")) for rid in PLAYERS})


@pytest.mark.parametrize("groups, processes", [(2, 2), (3, 3)])
def test_game_in_process_mode_is_the_same_game_bit_for_bit(groups, processes):
    """Oracle percepts (computed in the robot processes), behaviour, team messages over the hub and
    the GameController: the same seed gives the same poses, sensor readings, commands, events and
    messages in both modes, with two robots in one process and with one process per robot."""
    a = _game_run("inprocess", 150)
    b = _game_run("process", 150, robot_groups=groups)
    assert len({s["pid"] for s in b[7].values()}) == processes
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])
    assert a[3] == b[3] and a[4] == b[4]
    assert a[5] == b[5] and a[5]["blue"] > 0, "the team-mates sent team messages, the same number in both modes"
    assert a[6] == b[6] == []
    # the game statistics read the robots' own tables (gcm.team roles, wcm.team): from their processes too
    assert a[8] == b[8] and a[9] == b[9] and set(a[9].values()) != {0.0}, (a[9], b[9])
    stats = b[7]
    assert all(s["ticks"] == 155 and s["misses"] == 0 for s in stats.values()), stats


def test_wait_policy_waits_for_a_stalled_robot_and_stays_deterministic():
    """A robot process stopped (SIGSTOP) for 0.3 s under "wait": the simulator waits for it; the game
    is still the in-process game."""
    def stall(g):
        pid = g.software["blue2"].pid
        os.kill(pid, signal.SIGSTOP)
        # the next tick blocks until the robot answers: let it go 0.3 s later from another process
        import subprocess
        subprocess.Popen(["sh", "-c", f"sleep 0.3; kill -CONT {pid}"])

    ref = _game_run("inprocess", 60)
    got = _game_run("process", 60, stall=stall)
    assert np.array_equal(ref[0], got[0]) and ref[3] == got[3]
    assert all(s["misses"] == 0 and s["fault"] is None for s in got[7].values())


def test_skip_policy_counts_the_ticks_a_stalled_robot_misses():
    """Under "skip" a robot stopped for 0.2 s misses ticks (counted, in the game result), the others
    go on, and it plays on after it resumes (no fault). The 30 ms deadline is slack for the healthy
    robot (its own oracle percepts run in its tick) on a loaded two-core machine."""
    with Game(scene("game", ["blue1", "red2"], "process", slow_robot="skip", robot_deadline_ms=30.0),
              seed=3, ready_s=30.0) as g:
        g.gc.set_state("ready")
        g.step(20)
        pid = g.software["blue1"].pid
        os.kill(pid, signal.SIGSTOP)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.2:
            g.step(1)
        os.kill(pid, signal.SIGCONT)
        g.step(30)
        stats = g.result()["robot_processes"]
        assert stats["blue1"]["misses"] >= 3, stats
        assert stats["red2"]["misses"] == 0 and stats["blue1"]["fault"] is None
        assert g.world.faults == [] and g.software.running("blue1")
        answered = stats["blue1"]["ticks"]
        g.step(10)
        assert g.software.stats()["blue1"]["ticks"] >= answered + 9  # it answers ticks again


def test_crash_is_a_fault_the_referee_penalises_and_restart_brings_the_robot_back():
    ns = f"tprocs{os.getpid()}a"
    with Game(scene("game", ["blue1", "red2"], "process"), ns, seed=5, ready_s=30.0) as g:
        g.gc.set_state("ready")
        g.step(10)
        old = g.software["blue1"].pid
        os.kill(old, signal.SIGKILL)
        g.step(3)
        assert [(rid, "killed by signal 9" in err) for _, rid, err, _ in g.world.faults] == [("blue1", True)]
        assert not g.software.running("blue1") and g.software.running("red2")
        g.step(2)
        assert "blue1" in g.referee.status()["crashed"]
        # its segments went with it; the simulator's own (dcm.sensor, dcm.host) stay for the restart
        names = {n.split(".", 3)[3] for n in leftovers(ns, [])[0] if ".blue1." in n}
        assert names == {"dcm.sensor", "dcm.host"}, names
        new = g.software.restart("blue1")
        assert new.pid != old and not alive(old)
        g.step(20)
        assert g.software.running("blue1") and g.software.stats()["blue1"]["ticks"] >= 20
        assert attach("blue1", "dcm.actuator", ns).owner_pid == new.pid
        pids = [new.pid, g.software["red2"].pid]
    assert leftovers(ns, pids) == ([], [])


def test_hang_is_detected_within_the_timeout_and_the_process_is_killed():
    with Game(scene("game", ["blue1"], "process"), seed=5, ready_s=30.0) as g:
        g.step(5)
        pid = g.software["blue1"].pid
        os.kill(pid, signal.SIGSTOP)
        g.step(2)
        (t, rid, err, _), = g.world.faults
        assert rid == "blue1" and "hung" in err and "within 1 s" in err and t == pytest.approx(0.05)
        assert not alive(pid)


def test_an_exception_in_the_robot_process_is_the_worlds_fault_with_its_traceback():
    """The simulator delivers the percepts of the wrong camera: the robot's cognition refuses them
    (the lockstep lost a frame), and its error and traceback come back as the world's fault. (The
    simulator computes the percepts here: oracle_in = "simulator".)"""
    with Game(scene("game", ["blue1"], "process", oracle_in="simulator"), seed=5, ready_s=30.0) as g:
        g.step(3)  # ticks 0-2; the next cognition tick is tick 3
        p = g.software["blue1"]
        p.next_camera = 1 - p.next_camera
        g.step(2)
        (t, rid, err, trace), = g.world.faults
        assert rid == "blue1" and err.startswith("RuntimeError: percepts for the") and "tick 3" in err
        assert "cognition.py" in trace and t == pytest.approx(0.03)


def test_a_robot_that_fails_to_start_is_one_clear_error_and_nothing_stays():
    ns = f"tprocs{os.getpid()}b"
    w = World(scene("single", ["blue1"], "process"))
    try:
        with pytest.raises(RobotProcessFault, match="(?s)blue1.s process failed to start: AttributeError.*runtime/motion/walk.py"):
            ProcessSoftware(w, ns, walk_params=object())  # not WalkParams: the robot's Walk refuses it
        assert w.controllers == {} and leftovers(ns, [])[0] == []
    finally:
        w.close()


def test_scene_option_and_default():
    assert load_scene("default").scene.robots == "inprocess"
    with World(scene("single", ["blue1"], "inprocess")) as w:
        sw = install_software(w)
        assert not isinstance(sw, ProcessSoftware) and w.overlap is None
        sw.close()
    with pytest.raises(ValueError, match='no camera frames yet .*blue1 would run perception "vision"'):
        Game(scene("game", ["blue1"], "process"), perception="vision", network=False, gamecontroller=False)
    with pytest.raises(ValueError, match="robots must be inprocess or process"):
        Game("game", robots="threads", network=False, gamecontroller=False)


def test_touchline_run_with_robot_processes(tmp_path):
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ns = f"tprocs{os.getpid()}cli"
    env = {**os.environ, "PYTHONPATH": root}
    cmd = [sys.executable, "-c", "from server.cli import main; main()", "run", "--scene", "single",
           "--no-realtime", "--ns", ns]
    done = subprocess.run(cmd + ["--seconds", "1.0", "--robots", "process"], capture_output=True, text=True,
                          env=env, cwd=root, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "real-time factor" in done.stdout and "stopped:" not in done.stderr
    assert leftovers(ns, [])[0] == []
    bad = subprocess.run(cmd + ["--seconds", "0.1", "--robots", "threads"], capture_output=True, text=True,
                         env=env, cwd=root, timeout=120)
    assert bad.returncode == 2 and "--robots must be inprocess or process, got 'threads'" in bad.stderr


def test_a_robot_process_oracle_sees_what_the_simulator_sees():
    """oracle_in = "robot": OracleSource on a robot process's MirrorWorld (a model copy with only the
    kinematics of dcm.world copied in) gives the simulator's percepts bit for bit, for every robot and
    camera, through the ready phase of the 10-robot game (at tick 491 blue2's top camera once saw two
    lines more when the bodies' xipos, which mj_ray culls by, were not copied)."""
    import copy

    from sim.oracle import OracleSource
    from sim.procs.child import MirrorWorld
    from sim.procs.link import KINEMATICS

    with Game(load_scene("game"), seed=2013) as g:
        w = g.world
        mirror = MirrorWorld({"model": copy.deepcopy(w.model), "field": w.field, "seed": w.scene.scene.seed,
                              "robot_ids": list(w.robot_ids), "robot_geom_ids": w.robot_geom_ids,
                              "torso_ids": w.torso_ids, "camera_ids": w.camera_ids, "ball_body": w.ball_body,
                              "cameras": {rid: {c: w.robots[rid].info(c) for c in ("top", "bottom")}
                                          for rid in w.robot_ids}}, "unused")
        g.step(10)
        g.gc.set_state("ready")
        g.step(470)
        compared = seen = 0
        for t in range(40):
            g.step(1)
            if w.tick % 3:
                continue
            for name in KINEMATICS:
                getattr(mirror.data, name)[...] = getattr(w.data, name)
            for rid in w.robot_ids:
                for cam in ("top", "bottom"):
                    a = OracleSource(w, rid, rng=np.random.default_rng(t)).percepts(cam)
                    b = OracleSource(mirror, rid, rng=np.random.default_rng(t)).percepts(cam)
                    for key in a:
                        for f in a[key]:
                            assert np.array_equal(np.asarray(a[key][f]), np.asarray(b[key][f])), (w.tick, rid, cam, key, f)
                    compared += 1
                    seen += int(a["vcm.line"]["detect"])
        assert compared == 20 * 13 and seen > 0


def test_in_a_shared_process_one_robots_exception_stops_only_that_robot():
    """All three robots in one process (robot_groups = 1): blue1's software raises (the simulator,
    computing the percepts here, delivers the wrong camera's); blue1 is the world's fault with its
    traceback, its segments go, the two others play on in the same process; restart gives blue1 a
    process of its own; nothing is left behind."""
    ns = f"tprocs{os.getpid()}g"
    with Game(scene("game", PLAYERS, "process", robot_groups=1, oracle_in="simulator"), ns, seed=5,
              ready_s=30.0) as g:
        g.step(3)
        shared = g.software["blue1"].pid
        assert {g.software[rid].pid for rid in PLAYERS} == {shared}
        p = g.software["blue1"]
        p.next_camera = 1 - p.next_camera
        g.step(2)
        (t, rid, err, trace), = g.world.faults
        assert rid == "blue1" and err.startswith("RuntimeError: percepts for the") and "cognition.py" in trace
        assert alive(shared) and g.software.running("blue2") and g.software.running("red2")
        names = {n.split(".", 3)[3] for n in leftovers(ns, [])[0] if ".blue1." in n}
        assert names == {"dcm.sensor", "dcm.host"}, names
        before = g.software.stats()["blue2"]["ticks"]
        new = g.software.restart("blue1")
        assert new.pid not in (0, shared) and g.software["red2"].pid == shared
        g.step(10)
        stats = g.software.stats()
        assert stats["blue2"]["ticks"] == before + 10 and stats["blue1"]["ticks"] >= 10 and stats["blue1"]["fault"] is None
        assert attach("blue1", "dcm.actuator", ns).owner_pid == new.pid
        pids = [new.pid, shared]
    assert leftovers(ns, pids) == ([], [])


def test_killing_a_shared_process_faults_all_its_robots_and_each_restarts_alone():
    ns = f"tprocs{os.getpid()}k"
    with Game(scene("game", ["blue1", "blue2", "red2"], "process", robot_groups=2), ns, seed=5, ready_s=30.0) as g:
        g.gc.set_state("ready")
        g.step(5)
        shared = g.software["blue1"].pid
        assert g.software["blue2"].pid == shared != g.software["red2"].pid
        os.kill(shared, signal.SIGKILL)
        g.step(3)
        assert sorted((rid, "killed by signal 9" in err) for _, rid, err, _ in g.world.faults) == [
            ("blue1", True), ("blue2", True)]
        assert g.software.running("red2")
        pids = [g.software.restart(rid).pid for rid in ("blue1", "blue2")]
        assert len(set(pids)) == 2 and shared not in pids
        g.step(10)
        assert all(s["fault"] is None and s["alive"] for s in g.software.stats().values())
        pids.append(g.software["red2"].pid)
    assert leftovers(ns, pids + [shared]) == ([], [])


def test_a_robot_process_oracle_sees_the_simulators_lines_at_tick_1911_of_the_bench_game():
    """The poses of tick 1911 of the 10-robot bench game (seed 2013; qpos and mocap recorded just
    before that tick's step, so mj_forward gives its kinematics): blue1's top camera saw other lines
    on the MirrorWorld than in the simulator while the bodies' ximat (which mj_ray's culling reads
    with xipos) was not copied into dcm.world, and the bench's two games parted there."""
    import copy

    import mujoco

    from sim.oracle import OracleSource
    from sim.procs.child import MirrorWorld
    from sim.procs.link import KINEMATICS

    rec = np.load(os.path.join(os.path.dirname(__file__), "data", "procs_bench_tick1911.npz"))
    with Game(load_scene("game"), seed=2013) as g:
        w = g.world
        w.data.qpos[:], w.data.mocap_pos[:], w.data.mocap_quat[:] = rec["qpos"], rec["mocap_pos"], rec["mocap_quat"]
        mujoco.mj_forward(w.model, w.data)
        mirror = MirrorWorld({"model": copy.deepcopy(w.model), "field": w.field, "seed": w.scene.scene.seed,
                              "robot_ids": list(w.robot_ids), "robot_geom_ids": w.robot_geom_ids,
                              "torso_ids": w.torso_ids, "camera_ids": w.camera_ids, "ball_body": w.ball_body,
                              "cameras": {rid: {c: w.robots[rid].info(c) for c in ("top", "bottom")}
                                          for rid in w.robot_ids}}, "unused")
        for name in KINEMATICS:
            getattr(mirror.data, name)[...] = getattr(w.data, name)
        lines = 0
        for seed in range(8):  # the noise draws decide which lines are kept; the ray casts do not depend on them
            a = OracleSource(w, "blue1", rng=np.random.default_rng(seed)).percepts("top")
            b = OracleSource(mirror, "blue1", rng=np.random.default_rng(seed)).percepts("top")
            for key in a:
                for f in a[key]:
                    assert np.array_equal(np.asarray(a[key][f]), np.asarray(b[key][f])), (seed, key, f)
            lines += int(a["vcm.line"]["detect"])
        assert lines > 0
