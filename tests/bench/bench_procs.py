"""Robot processes: the 10-robot 5 v 5 game on oracle percepts, in-process vs process mode (issue #17).

Each mode: a fresh game (seed `seed`), `ready_s` of ready, a moment of set, then `seconds` of
playing timed. Figures per mode: rtf (simulated / wall seconds: with robot processes the CPU of
two cores counts, so wall time is the figure that shows the gain; on a shared machine it also
measures the neighbours, so the load average is printed with it), the simulator process's CPU
per tick and its split (physics, oracle percepts, the rest: sensors out, handshake, commands in),
the robot processes' CPU per tick, and process mode's start-up time (spawning ten interpreters).

The handshake alone (one `T`/`D` round trip over a multiprocessing pipe with a spawned process,
the mechanism sim/procs uses) is timed with an echo process: `handshake_us`.

Both modes must end in the same state (the same seed, `slow_robot = "wait"`): `same=1` says the
final qpos and the events were identical.

Summary: `procs rtf_oracle_inproc= rtf_oracle_proc= speedup= rtf_vision_inproc=nan
rtf_vision_proc=nan stream_drop_8_max=nan cpu_host_inproc_ms= cpu_host_proc_ms= cpu_robots_ms=
cpu_total_proc_ms= robot_procs= handshake_us= start_s= same= load=` (vision in process mode and render workers are not built yet: nan).
"""
import multiprocessing as mp
import os
import time

import numpy as np

from harness import LOG, physics_and_oracle_cpu, to_playing
from sim.game import Game
from sim.procs.link import echo
from sim.scene import load_scene
from sim.world import TICK_S

QUICK = {"seconds": 0.5, "ready_s": 0.5, "round_trips": 200}


def handshake_us(n: int) -> float:
    """Median microseconds of one tick/done round trip with a spawned process."""
    ctx = mp.get_context("spawn")
    a, b = ctx.Pipe()
    p = ctx.Process(target=echo, args=(b,), daemon=True)
    p.start()
    b.close()
    try:
        a.send_bytes(b"T")
        a.recv_bytes()
        times = []
        for _ in range(n):
            t = time.perf_counter()
            a.send_bytes(b"T0000000")
            a.recv_bytes()
            times.append(time.perf_counter() - t)
        a.send_bytes(b"Q")
    finally:
        p.join(2)
        if p.is_alive():
            p.kill()
            p.join()
    return float(np.median(times) * 1e6)


def one(mode: str, seconds: float, ready_s: float, seed: int, groups: int = 0, oracle_in: str = "robot") -> dict:
    cfg = load_scene("game")
    cfg = cfg.model_copy(update={"scene": cfg.scene.model_copy(update={"robots": mode, "robot_groups": groups,
                                                                       "oracle_in": oracle_in})})
    ticks = max(1, round(seconds / TICK_S))
    with physics_and_oracle_cpu() as spent:
        t0 = time.perf_counter()
        with Game(cfg, seed=seed) as g:
            start = time.perf_counter() - t0
            LOG.watch(g.world)
            try:
                to_playing(g, ready_s)
                spent.update(physics=0.0, oracle=0.0)
                robots0 = _robot_cpu(g)
                load0 = os.getloadavg()[0]
                cpu, wall = time.process_time(), time.perf_counter()
                g.step(ticks)
                cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
                robots = _robot_cpu(g) - robots0
                load = (load0 + os.getloadavg()[0]) / 2
                final = (g.world.data.qpos.copy(), [(e.time_s, e.kind, e.message) for e in g.events],
                         g.result()["score"])
                misses = sum(s["misses"] for s in g.software.stats().values()) if mode == "process" else 0
                procs = len({s["pid"] for s in g.software.stats().values()}) if mode == "process" else 0
            finally:
                LOG.collect(g.world)
    ms = lambda s: 1e3 * s / ticks  # noqa: E731
    return {"rtf": ticks * TICK_S / wall, "wall_ms": ms(wall), "cpu_ms": ms(cpu), "physics_ms": ms(spent["physics"]),
            "oracle_ms": ms(spent["oracle"]), "robots_ms": ms(robots), "start_s": start, "final": final,
            "load": load, "misses": misses, "ticks": ticks, "procs": procs}


def _robot_cpu(g: Game) -> float:
    from sim.procs.host import ProcessSoftware, cpu_times

    if not isinstance(g.software, ProcessSoftware):
        return 0.0
    return float(sum(cpu_times(g.software).values()))


def run(seconds: float = 10.0, ready_s: float = 10.0, seed: int = 2013, round_trips: int = 2000, groups: int = 0,
        oracle_in: str = "robot") -> str:
    """Time `seconds` of playing in each mode (after `ready_s` of ready), then the handshake alone.
    Process mode with `groups` robot processes (0: one per core; 10: one per robot) and the oracle
    percepts computed in the robot processes or the simulator (`oracle_in`)."""
    inproc = one("inprocess", seconds, ready_s, seed)
    proc = one("process", seconds, ready_s, seed, groups, oracle_in)
    hs = handshake_us(round_trips)
    same = (np.array_equal(inproc["final"][0], proc["final"][0]) and inproc["final"][1] == proc["final"][1])
    for name, r in (("in-process", inproc), ("process", proc)):
        print(f"{name:>10}: rtf {r['rtf']:.2f} (wall {r['wall_ms']:.1f} ms/tick, load average {r['load']:.1f}); "
              f"simulator CPU {r['cpu_ms']:.1f} ms/tick (physics {r['physics_ms']:.1f}, oracle {r['oracle_ms']:.1f}, "
              f"rest {r['cpu_ms'] - r['physics_ms'] - r['oracle_ms']:.1f}), robot processes {r['robots_ms']:.1f} "
              f"ms/tick, start {r['start_s']:.1f} s, missed ticks {r['misses']}"
              + (f", {r['procs']} robot processes, oracle in the {oracle_in}" if r["procs"] else ""))
    print(f"handshake round trip (spawned echo process, pipe): {hs:.0f} us median of {round_trips}; "
          f"same final state and events in both modes: {same}; score {proc['final'][2]}")
    if not same:  # process mode must play the in-process game: a difference fails the benchmark
        LOG.add(seconds, "procs", f"process mode (oracle in the {oracle_in}) ended in another state than in-process")
    return (f"procs rtf_oracle_inproc={inproc['rtf']:.2f} rtf_oracle_proc={proc['rtf']:.2f} "
            f"speedup={proc['rtf'] / inproc['rtf']:.2f} rtf_vision_inproc=nan rtf_vision_proc=nan "
            f"stream_drop_8_max=nan cpu_host_inproc_ms={inproc['cpu_ms']:.2f} cpu_host_proc_ms={proc['cpu_ms']:.2f} "
            f"cpu_robots_ms={proc['robots_ms']:.2f} cpu_total_proc_ms={proc['cpu_ms'] + proc['robots_ms']:.2f} "
            f"robot_procs={proc['procs']} handshake_us={hs:.0f} start_s={proc['start_s']:.1f} "
            f"same={int(same)} load={(inproc['load'] + proc['load']) / 2:.1f}")


if __name__ == "__main__":
    print(run())
