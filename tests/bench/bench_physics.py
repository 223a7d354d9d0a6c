"""Physics speed: physics steps per second and real-time factor, 1 and 10 robots, what
shared-memory publishing and a reader process in another terminal cost, and 10 robots walking
with their software.

Idle: the robots stand at stiffness 1 and run no software (servos, sensors and FSRs computed
every tick). Walking: every robot runs its software (`sim.software.install_software` with a
namespace, beside a `ShmPublisher`, as `touchline serve` does), asked to walk forward at
`walk_vx` m/s (slow enough that the facing robots of the default scene do not meet in the
default 13 s); the ball is put aside. The walking figure is measured after `walk_warmup_s` (the
stand motion and the blend into the walk's stance come first); the bench checks on the ground
truth that the robots moved forward and counts their falls (the state machine's fall count, and
the robots not upright at the end).

Summary: `physics rtf_1= rtf_10= (idle) rtf_10_shm= rtf_10_shm_reader= (idle, publishing shm,
without and with a reader process) rtf_10_walking= (walking with their software)
walking_moved=<robots that moved forward>/10 walking_falls=<falls detected by their software>`.
"""
import math
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

from harness import bench_world
from sim.publish import ShmPublisher
from sim.software import install_software
from sim.world import TICK_S

QUICK = {"seconds": 0.5, "walk_warmup_s": 0.5}  # options of a quick run (tests/server/test_bench_faults.py)
MOVED_M = 0.02  # forward travel (ground truth) that counts as having walked

READER = """
import sys, time
from runtime.shm import attach
r = attach('blue1', 'dcm.sensor', sys.argv[1])
while True:
    r.read(); time.sleep(0.01)
"""


def _namespace() -> str:
    return f"bench{uuid.uuid4().hex[:6]}"


def measure(scene: str, seconds: float, namespace: str | None = None) -> tuple[float, float, int]:
    """(physics steps/s, real-time factor, robots) of idle standing robots."""
    with bench_world(scene) as world:
        publisher = ShmPublisher(world, namespace) if namespace else None
        world.step(10)  # warm up
        ticks = round(seconds / TICK_S)
        t0 = time.perf_counter()
        world.step(ticks)
        wall = time.perf_counter() - t0
        if publisher is not None:
            publisher.close()
        return ticks * world.substeps / wall, ticks * TICK_S / wall, len(world.robots)


def measure_reader(seconds: float) -> float:
    """Real-time factor of the idle 10-robot world publishing shm while another process reads it."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    reader = None
    ns = _namespace()
    try:
        with bench_world("default") as world:
            publisher = ShmPublisher(world, ns)
            try:
                world.step(10)
                reader = subprocess.Popen([sys.executable, "-c", READER, ns], env=env)
                time.sleep(0.5)
                ticks = round(seconds / TICK_S)
                t0 = time.perf_counter()
                world.step(ticks)
                return ticks * TICK_S / (time.perf_counter() - t0)
            finally:
                publisher.close()
    finally:
        if reader is not None:
            reader.kill()
            reader.wait()


def measure_walking(seconds: float, warmup_s: float, vx: float) -> dict:
    """The 10-robot world with every robot's software walking it forward, publishing shm."""
    ns = _namespace()
    with bench_world("default") as world:
        publisher = ShmPublisher(world, ns)
        try:
            with install_software(world, ns) as software:
                world.move_ball(0.0, -2.8)  # out of the robots' way
                start = {rid: world.torso_pose(rid) for rid in world.robot_ids}
                for sw in software.values():
                    sw.motion.request("walk")
                    sw.motion.set_velocity(vx, 0.0, 0.0)
                world.step(round(warmup_s / TICK_S))
                ticks = round(seconds / TICK_S)
                t0 = time.perf_counter()
                world.step(ticks)
                wall = time.perf_counter() - t0
                forward = {}
                for rid, (x0, y0, yaw0) in start.items():
                    x, y, _ = world.torso_pose(rid)
                    forward[rid] = (x - x0) * math.cos(yaw0) + (y - y0) * math.sin(yaw0)
                falls = {rid: sw.motion.fall_count for rid, sw in software.items()}
                down = [rid for rid in world.robot_ids if world.torso_upright(rid) < math.cos(math.radians(50))]
                running = sum(software.running(rid) for rid in software)
                substeps = world.substeps
        finally:
            publisher.close()
    return {"rtf": ticks * TICK_S / wall, "steps_s": ticks * substeps / wall, "forward": forward,
            "falls": falls, "down": down, "running": running, "sim_s": warmup_s + seconds}


def run(seconds: float = 10.0, walk_warmup_s: float = 3.0, walk_vx: float = 0.08) -> str:
    """Steps per second and real-time factor of a 1-robot and a 10-robot world (idle, with shm
    costs) and of 10 robots walking with their software."""
    out = {}
    for scene in ("single", "default"):
        steps_s, rtf, n = measure(scene, seconds)
        print(f"physics {n:2d} robot(s) idle (standing, servos on, no software): {steps_s:8.0f} physics steps/s, "
              f"real-time factor {rtf:6.2f}")
        out[n] = rtf
    _, rtf_shm, _ = measure("default", seconds, _namespace())
    print(f"physics 10 robots idle, publishing shm: real-time factor {rtf_shm:6.2f}")
    rtf_read = measure_reader(seconds)
    print(f"physics 10 robots idle, publishing shm, a reader at 100 Hz in another process: "
          f"real-time factor {rtf_read:6.2f}")
    w = measure_walking(seconds, walk_warmup_s, walk_vx)
    fwd = np.array(list(w["forward"].values()))
    moved = int((fwd > MOVED_M).sum())
    falls = sum(w["falls"].values())
    print(f"physics 10 robots walking with their software (motion + walk at {walk_vx:g} m/s, publishing shm "
          f"as touchline serve): {w['steps_s']:8.0f} physics steps/s, real-time factor {w['rtf']:6.2f}")
    print(f"physics walking: {moved}/{len(fwd)} robots moved forward (ground truth, more than {MOVED_M * 100:g} cm "
          f"in {w['sim_s']:g} s: mean {fwd.mean():.2f} m, min {fwd.min():.2f} m); falls detected by their "
          f"software {falls}" + (f" ({', '.join(f'{r} {n}' for r, n in w['falls'].items() if n)})" if falls else "")
          + f"; not upright at the end {len(w['down'])}" + (f" ({', '.join(w['down'])})" if w["down"] else "")
          + f"; software still running on {w['running']}/{len(fwd)}")
    return (f"physics rtf_1={out[1]:.2f} rtf_10={out[10]:.2f} rtf_10_shm={rtf_shm:.2f} "
            f"rtf_10_shm_reader={rtf_read:.2f} rtf_10_walking={w['rtf']:.2f} "
            f"walking_moved={moved}/{len(fwd)} walking_falls={falls}")


if __name__ == "__main__":
    print(run())
