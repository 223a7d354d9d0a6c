"""Batch benchmark (issue 19): the same `games` short seeded games (seeds `seed`, `seed` + 1, ...)
played one after another in this process, then as a Ray batch (sim/batch/runner.py) on a private
local Ray with `workers` workers.

Each game is a `touchline batch games` task: the game scene, red static, one half of `minutes`,
`ready_s` of ready, stopped after `max_s` simulated seconds (the walk to the kick-off positions
and the start of play: the part of a game that costs the most per second).

Figures:
- serial_s: wall time of the serial games (the sum of the tasks, as run_serial runs them).
- ray_s: wall time of the Ray batch from the first task handed out to the last result (Ray is
  started before: its start-up is init_s, printed beside; `speedup_with_init` counts it).
- speedup: serial_s / ray_s (bar 1.6 on two cores, aim 1.9).
- overhead_s_per_task: per task, the time from handing it to Ray to its result arriving in the
  driver (`dispatch_s`, measured by the driver) minus the task's own wall time measured inside
  the worker (`wall_s`), averaged over the tasks: scheduling, the round trip of the task and
  result, and on a worker's first task its start-up (importing MuJoCo and the runtime). The
  (`queue_s`, hand-out to the task's start mark in its worker, is printed beside it). The
  remaining gap to a perfect speed-up is two processes sharing the machine's cores (memory
  bandwidth, other load), not Ray.
- speedup_cpu: the serial leg's CPU time over the busiest worker's CPU time (the sum of its
  tasks' cpu_s): the speed-up with a free core per worker, which a loaded shared machine hides.
- CPU: the serial leg's CPU time (this process) against the Ray tasks' CPU (the sum of their
  in-worker cpu_s) and the driver's own CPU during the batch (ray.wait polling, file writes).
The batch's per-seed results are checked against the serial ones (the end-state digest of every
game): they must be the same.

Linear in workers on a cluster: each task pays `overhead_s_per_task` once and games do not talk
to each other, so with W workers ray_s ≈ ceil(N / W) · game_s + overhead; a two-core machine
cannot show W > 2, and the figure that predicts it (the overhead against the length of a game) is
what this benchmark reports.

Bar (issue 19): speedup >= 1.6, printed with PASS/FAIL; `--bars check` (the default) makes a failed
bar exit 1 after the summary line, as the other benches do (`--bars report`: print only).

Summary line: `batch serial_s=… ray_s=… speedup=… overhead_s_per_task=…`.
"""
import os
import time

import typer

from harness import LOG, watch
from sim.batch.cluster import ray_session
from sim.batch.runner import new_batch, run_batch, run_serial
from sim.batch.tasks import WORLD_HOOKS, game_task

SPEEDUP_BAR = 1.6
QUICK = {"games": 2, "max_s": 2.0, "bars": "report"}


def run(games: int = 8, workers: int = 2, seed: int = 1, minutes: float = 0.17, ready_s: float = 5.0,
        max_s: float = 12.0, bars: str = "check") -> str:
    """`games` short seeded games serially in this process and as a Ray batch with `workers` workers:
    speed-up and Ray's overhead per task."""
    import tempfile

    if bars not in ("check", "report"):
        raise typer.BadParameter(f"{bars!r}: check (a failed bar exits 1) or report", param_hint="--bars")
    tasks = [game_task(seed + k, minutes=minutes, halves=1, ready_s=ready_s, opponent="static", max_s=max_s)
             for k in range(games)]
    load = os.getloadavg()
    print(f"batch: {games} games of {max_s:g} s simulated (seeds {seed}..{seed + games - 1}), load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} CPUs")
    cpu0, wall0 = time.process_time(), time.perf_counter()
    WORLD_HOOKS.append(watch)  # the serial leg's worlds count their faults (and get the injected one)
    try:
        serial = run_serial(tasks)
    finally:
        WORLD_HOOKS.remove(watch)
    serial_s, serial_cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    print(f"batch serial: {serial_s:.1f} s wall, {serial_cpu:.1f} s CPU (this process)")

    t0 = time.perf_counter()
    with ray_session("local", workers=workers) as info, tempfile.TemporaryDirectory() as tmp:
        init_s = time.perf_counter() - t0
        batch = new_batch("games", tasks, out_dir=tmp, name="bench")
        cpu0, wall0 = time.process_time(), time.perf_counter()
        run_batch(batch, info, workers=workers)
        ray_s, driver_cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    results = [batch.results[t.id] for t in tasks]
    bad = [r for r in results + serial if r["status"] != "ok"]
    for r in bad:
        LOG.add(0.0, r["task"], r["error"] or r["status"])
    for r in results + serial:
        for f in (r.get("result") or {}).get("game", {}).get("faults", []):
            LOG.add(f["time_s"], f["robot"], f["error"])
    same = all(r.get("result", {}).get("game") == s.get("result", {}).get("game") for r, s in zip(results, serial))
    overheads = [r["dispatch_s"] - r["wall_s"] for r in results if "dispatch_s" in r]
    overhead = sum(overheads) / len(overheads) if overheads else float("nan")
    warm = sorted(overheads)[:max(1, len(overheads) - workers)]  # without each worker's first task (start-up)
    warm_overhead = sum(warm) / len(warm) if warm else float("nan")
    queues = [r["queue_s"] for r in results if r.get("queue_s") is not None]
    queue = sum(queues) / len(queues) if queues else float("nan")
    task_cpu = sum(r["metrics"].get("cpu_s", 0.0) for r in results)
    workers_used = len({r["worker"] for r in results})
    # the speed-up with a core to each worker: the serial CPU time over the busiest worker's CPU time
    # (the machine is shared by other jobs; CPU time is what the processes got, not what they waited)
    per_worker: dict[str, float] = {}
    for r in results:
        per_worker[r["worker"]] = per_worker.get(r["worker"], 0.0) + r["metrics"].get("cpu_s", 0.0)
    speedup_cpu = serial_cpu / max(per_worker.values()) if per_worker else float("nan")
    speedup = serial_s / ray_s if ray_s > 0 else float("nan")
    print(f"batch ray: {ray_s:.1f} s wall after {init_s:.1f} s to start Ray ({workers} workers, {workers_used} worker "
          f"processes used); tasks' CPU {task_cpu:.1f} s, driver CPU {driver_cpu:.2f} s; per task overhead "
          f"mean {overhead:.2f} s, min {min(overheads):.2f} s, max {max(overheads):.2f} s; without the {workers} slowest "
          f"(a worker's first task pays its start-up) {warm_overhead:.2f} s; hand-out to start in the worker "
          f"{queue:.2f} s on average")
    print(f"batch results: the Ray batch's games are {'the same as' if same else 'NOT the same as'} the serial ones, "
          f"seed for seed")
    print(f"batch speedup {speedup:.2f} >= {SPEEDUP_BAR}: {'PASS' if speedup >= SPEEDUP_BAR else 'FAIL'} "
          f"(with Ray's start-up: {serial_s / (ray_s + init_s):.2f}; by CPU time, serial CPU over the busiest "
          f"worker's CPU: {speedup_cpu:.2f})")
    if not same:
        LOG.add(0.0, "batch", "the Ray batch's results differ from the serial ones")
    summary = (f"batch serial_s={serial_s:.1f} ray_s={ray_s:.1f} speedup={speedup:.2f} "
               f"overhead_s_per_task={overhead:.2f} overhead_warm_s={warm_overhead:.2f} init_s={init_s:.1f} "
               f"speedup_with_init={serial_s / (ray_s + init_s):.2f} serial_cpu_s={serial_cpu:.1f} "
               f"ray_task_cpu_s={task_cpu:.1f} driver_cpu_s={driver_cpu:.2f} speedup_cpu={speedup_cpu:.2f}")
    return finish(summary, speedup >= SPEEDUP_BAR, bars)


def finish(summary: str, ok: bool, bars: str) -> str:
    """The summary line; with `bars` "check" a failed bar fails the command (exit 1), the summary
    still the last line (the convention of bench_game, bench_behaviour)."""
    if bars == "check" and not ok:
        faults = len(LOG.all())
        print(summary + (f" faults={faults}" if faults else ""))
        raise typer.Exit(1)
    return summary
