"""Physics speed: physics steps per second and real-time factor, 1 and 10 robots, and what
shared-memory publishing and a reader process in another terminal cost.

Robots stand at stiffness 1 (servos, sensors and FSRs computed every tick).
"""
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

from sim.publish import ShmPublisher
from sim.world import TICK_S, World

READER = """
import sys, time
from runtime.shm import attach
r = attach('blue1', 'dcm.sensor', sys.argv[1])
while True:
    r.read(); time.sleep(0.01)
"""


def measure(scene: str, seconds: float, namespace: str | None = None) -> tuple[float, float, int]:
    with World(scene) as world:
        publisher = ShmPublisher(world, namespace) if namespace else None
        world.step(10)  # warm up
        ticks = round(seconds / TICK_S)
        t0 = time.perf_counter()
        world.step(ticks)
        wall = time.perf_counter() - t0
        if publisher is not None:
            publisher.close()
        return ticks * world.substeps / wall, ticks * TICK_S / wall, len(world.robots)


def run(seconds: float = 10.0) -> str:
    """Steps per second and real-time factor of a 1-robot and a 10-robot world, with shm costs."""
    out = {}
    for scene in ("single", "default"):
        steps_s, rtf, n = measure(scene, seconds)
        print(f"physics {n:2d} robot(s): {steps_s:8.0f} physics steps/s, real-time factor {rtf:6.2f}")
        out[n] = rtf
    ns = f"bench{uuid.uuid4().hex[:6]}"
    _, rtf_shm, _ = measure("default", seconds, ns)
    print(f"physics 10 robot(s) publishing shm: real-time factor {rtf_shm:6.2f}")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    reader = None
    try:
        ns2 = f"bench{uuid.uuid4().hex[:6]}"
        world = World("default")
        publisher = ShmPublisher(world, ns2)
        world.step(10)
        reader = subprocess.Popen([sys.executable, "-c", READER, ns2], env=env)
        time.sleep(0.5)
        ticks = round(seconds / TICK_S)
        t0 = time.perf_counter()
        world.step(ticks)
        rtf_read = ticks * TICK_S / (time.perf_counter() - t0)
        publisher.close()
        world.close()
    finally:
        if reader is not None:
            reader.kill()
            reader.wait()
    print(f"physics 10 robot(s) publishing shm, a reader at 100 Hz in another process: real-time factor {rtf_read:6.2f}")
    return f"physics rtf_1={out[1]:.2f} rtf_10={out[10]:.2f} rtf_10_shm={rtf_shm:.2f} rtf_10_shm_reader={rtf_read:.2f}"


if __name__ == "__main__":
    print(run())
