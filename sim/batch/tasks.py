"""Batch tasks: what one unit of a batch is (a seeded game, a scenario or a benchmark run) and how
to run it in the current process.

    t = game_task(seed=12, minutes=5, perception="oracle", opponent="static")
    t.id                      # "game-s12-3f9a1c": a function of kind, name, seed and params only
    out = run_task(t)         # {"metrics": {flat numbers}, "result": {the full result}}

A task is plain data (`Task.to_dict` / `Task.from_dict`, the `tasks` entries of
/work/batch-formats.md), so it travels to a Ray worker and back into a results file unchanged.
`run_task` raises when the task itself cannot run (a bad parameter, a crash); the runner
(sim/batch/runner.py) turns that into a failed result and retries it once.

A result depends only on the task: a game is seeded by the task's seed alone (Game(seed=...):
the scene's seed, and from it every robot's RNG), a scenario by its seed, a benchmark by its
`seed` option. Timing (wall and CPU seconds) is kept apart, under `timing`, and in the metrics
only as `cpu_s`.

Kinds:
- game: sim.game.Game as `touchline game` plays it (server/cli_game.py); params: scene, minutes,
  halves, perception, opponent, ready_s, break_s and max_s (a cap on simulated seconds, for quick
  runs; None plays to the referee's end). Metrics from blue's side: goals_for, goals_against,
  goal_diff, win, draw, loss, shots_for, shots_against, possession_pct, falls, falls_opp,
  penalties, touches, loc_error_m, still_max_s, faults, sim_s, cpu_s.
- scenario: sim.scenarios.run_scenario; metrics passed (1/0), sim_s and the scenario's numeric
  figures.
- bench: a module tests/bench/bench_<name>.py (as `touchline bench NAME` runs it); params: its
  options (e.g. {"params": "default"}); metrics: every number of its summary line's key=value
  pairs (`walk fwd=0.21 m/s falls_random=0` -> fwd, falls_random; `kicks_ok=17/20` -> 0.85), plus
  faults (robots whose software raised).
- probe: a test and cluster check, not offered by the CLI: params {"sleep_s", "raise", "exit",
  "count_file", "segments"} sleep, raise, kill the worker process (os._exit), append a line to a
  file, hold a blackboard segment in a private namespace while it runs.

This is sim code, not robot software; the only table it touches is the probe's gcm.game segment
(created empty in a private namespace, to show that a killed task's segments are reclaimed).
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import importlib.util
import inspect
import io
import json
import math
import os
import re
import socket
import sys
import time
from pathlib import Path
from collections.abc import Callable
from typing import Any

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ("gcm.game",)  # the probe's segment only

REPO = Path(__file__).resolve().parents[2]
BENCH_DIR = REPO / "tests" / "bench"
WALK_DIR = REPO / "configs" / "walk"
KINDS = ("game", "scenario", "bench", "probe")

# default time limits: generous multiples of a task's simulated length (a loaded machine runs a
# game at ~1.5x real time per core; the limit is for a hung or runaway task, not a slow one)
GAME_TIMEOUT_BASE_S, GAME_TIMEOUT_PER_SIM_S = 120.0, 3.0
BENCH_TIMEOUT_S = 3600.0


@dataclasses.dataclass(frozen=True)
class Task:
    kind: str
    name: str
    seed: int
    params: dict[str, Any]
    timeout_s: float
    files: str = ""  # digest of the parameter files the task names, as they were when it was made (files_digest)

    @property
    def id(self) -> str:
        return task_id(self.kind, self.name, self.seed, self.params, self.files)

    @property
    def label(self) -> str:
        """What the batch summary groups by: the scenario or bench name, and for a bench run with a
        parameter file its preset (walk[default], walk[tuned-3])."""
        preset = self.params.get("params") if self.kind == "bench" else None
        return f"{self.name}[{Path(str(preset)).name}]" if preset else self.name

    def to_dict(self) -> dict[str, Any]:
        d = {"id": self.id, "kind": self.kind, "name": self.name, "seed": self.seed,
             "params": dict(self.params), "timeout_s": self.timeout_s}
        if self.files:
            d["files"] = self.files
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Task":
        if d.get("kind") not in KINDS:
            raise ValueError(f"task {d.get('id')!r}: kind must be one of {', '.join(KINDS)}, got {d.get('kind')!r}")
        return cls(d["kind"], str(d["name"]), int(d["seed"]), dict(d.get("params") or {}), float(d["timeout_s"]),
                   str(d.get("files") or ""))


def task_id(kind: str, name: str, seed: int, params: dict[str, Any], files: str = "") -> str:
    """Stable: the same kind, name, seed, params and parameter files' contents give the same id in
    any process (resume matches tasks by it). The time limit is not part of it."""
    spec: dict[str, Any] = {"kind": kind, "name": name, "seed": int(seed), "params": params}
    if files:  # (without files: the ids of batch files written before files were hashed)
        spec["files"] = files
    blob = json.dumps(spec, sort_keys=True, default=str)
    digest = hashlib.sha1(blob.encode()).hexdigest()[:6]
    head = kind if kind == name or kind == "game" else f"{kind}-{name}"
    return f"{head}-s{int(seed)}-{digest}"


# ---------------------------------------------------------------------------------------- building
def param_files(kind: str, name: str, params: dict[str, Any]) -> list[Path]:
    """The parameter files a task reads besides the repository's code: a game's opponent
    parameters (params:<file or folder>), a bench walk run's walk preset."""
    out: list[Path] = []
    opponent = params.get("opponent")
    if kind == "game" and isinstance(opponent, str) and opponent.startswith("params:"):
        p = Path(opponent[len("params:"):])
        out.extend(sorted(p.glob("*.toml")) if p.is_dir() else [p])
    if kind == "bench" and name == "walk" and isinstance(params.get("params"), str):
        out.append(WALK_DIR / f"{params['params']}.toml")  # a preset name, or a path without .toml
    return out


def files_digest(files: list[Path]) -> str:
    """A short hash of the files' contents (and names): an edited preset makes a new task id, so
    its runs are not matched to the old file's results. "" when there are none."""
    if not files:
        return ""
    h = hashlib.sha1()
    for f in files:
        h.update(f.name.encode() + b"\0")
        try:
            h.update(f.read_bytes())
        except OSError:
            h.update(b"<missing>")
        h.update(b"\0")
    return h.hexdigest()[:8]


def game_task(seed: int, *, minutes: float = 10.0, halves: int = 2, perception: str = "oracle",
              opponent: str = "ours", ready_s: float = 45.0, break_s: float = 10.0, scene: str = "game",
              max_s: float | None = None, timeout_s: float | None = None) -> Task:
    params = {"scene": scene, "minutes": float(minutes), "halves": int(halves), "perception": perception,
              "opponent": opponent, "ready_s": float(ready_s), "break_s": float(break_s)}
    if max_s is not None:
        params["max_s"] = float(max_s)
    sim_s = halves * minutes * 60.0 + ready_s + 20.0 + (break_s if halves == 2 else 0.0)
    if max_s is not None:
        sim_s = min(sim_s, max_s)
    if timeout_s is None:
        timeout_s = GAME_TIMEOUT_BASE_S + GAME_TIMEOUT_PER_SIM_S * sim_s * (4.0 if perception == "vision" else 1.0)
    return Task("game", "game", int(seed), params, float(timeout_s), files_digest(param_files("game", "game", params)))


def scenario_task(name: str, seed: int, timeout_s: float | None = None) -> Task:
    from sim.scenarios import get_scenario

    sc = get_scenario(name)  # KeyError naming the known ones
    return Task("scenario", name, int(seed), {}, float(timeout_s or GAME_TIMEOUT_BASE_S + 3.0 * sc.timeout_s))


def bench_task(name: str, seed: int | None = None, options: dict[str, Any] | None = None,
               timeout_s: float | None = None) -> Task:
    """A benchmark run; `seed` goes to the bench's `seed` option when it has one."""
    run = load_bench(name).run
    sig = inspect.signature(run)
    options = dict(options or {})
    unknown = sorted(set(options) - set(sig.parameters))
    if unknown:
        raise ValueError(f"bench {name}: no option {', '.join(unknown)}; options: {', '.join(sig.parameters)}")
    if "seed" in sig.parameters:
        if seed is None:
            seed = int(options.get("seed", sig.parameters["seed"].default))
        options["seed"] = int(seed)
    return Task("bench", name, int(seed or 0), options, float(timeout_s or BENCH_TIMEOUT_S),
                files_digest(param_files("bench", name, options)))


def walk_params_option(path: str | Path) -> str:
    """bench walk's `params` option for a walk parameter file: the preset name for a file in
    configs/walk, else the path without .toml (the bench appends it)."""
    p = Path(path).resolve()
    if not p.is_file():
        raise ValueError(f"walk parameter file {path}: not found")
    if p.suffix != ".toml":
        raise ValueError(f"walk parameter file {path}: not a .toml file")
    if p.parent == WALK_DIR.resolve():
        return p.stem
    return str(p.with_suffix(""))


def probe_task(seed: int = 0, timeout_s: float = 60.0, **params: Any) -> Task:
    return Task("probe", "probe", int(seed), params, float(timeout_s))


# ---------------------------------------------------------------------------------------- running
def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def reclaim_private_segments() -> list[str]:
    """Unlink the blackboard segments of games whose process died: a task killed at its time limit
    (or by Ctrl-C) cannot clean up, and its private namespace (sim.software: private<pid>-<n>)
    is never opened again, so nothing else would reclaim it. Only dead owners' segments go."""
    from runtime.shm.segment import list_segments, remove_if_stale

    removed = []
    for info in list_segments():
        if info.namespace.startswith("private") and not info.alive:
            with contextlib.suppress(FileNotFoundError, PermissionError):
                if remove_if_stale(info.path):
                    removed.append(info.name)
    return removed


# called with each game's World right after it is made, in this process only (never sent to Ray
# workers): tests/bench/bench_batch.py puts the benchmark harness's fault watch here
WORLD_HOOKS: list[Callable[[Any], None]] = []


def run_task(task: Task) -> dict[str, Any]:
    """Run one task here; {"metrics": {...}, "result": {...}}. Raises if the task cannot run."""
    if task.kind != "probe":
        reclaim_private_segments()  # what an earlier task on this machine left when it was killed
    runner = {"game": _run_game, "scenario": _run_scenario, "bench": _run_bench, "probe": _run_probe}[task.kind]
    return runner(task)


def _num(v: Any) -> float | int | None:
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (int, float)) and math.isfinite(v):
        return v
    return None


def game_metrics(result: dict[str, Any]) -> dict[str, float | int]:
    """Flat metrics of Game.result(), from blue's side (blue is our team; red the opponent)."""
    score = result.get("score") or {"blue": 0, "red": 0}
    gf, ga = int(score["blue"]), int(score["red"])
    m: dict[str, Any] = {"goals_for": gf, "goals_against": ga, "goal_diff": gf - ga,
                         "win": int(gf > ga), "draw": int(gf == ga), "loss": int(gf < ga)}
    stats = result.get("stats")
    if stats:
        blue, red = stats["teams"]["blue"], stats["teams"]["red"]
        m.update(shots_for=blue["shots_on_goal"], shots_against=red["shots_on_goal"],
                 possession_pct=blue["possession_pct"], falls=blue["falls"], falls_opp=red["falls"],
                 penalties=blue["penalties"], touches=blue["touches"], loc_error_m=blue["loc_error_m"],
                 still_max_s=max((r["still_max_s"] for r in stats["robots"].values() if r["team"] == "blue"),
                                 default=None))
    m["faults"] = len(result.get("faults") or [])
    m["sim_s"] = result.get("time_s")
    return {k: v for k, v in ((k, _num(v)) for k, v in m.items()) if v is not None}


def _state_digest(world) -> str:
    """A fingerprint of the physics state at the end (positions and velocities of every body): two
    runs of a task that agree here played the same game, tick for tick."""
    import numpy as np

    h = hashlib.sha1(np.ascontiguousarray(world.data.qpos).tobytes())
    h.update(np.ascontiguousarray(world.data.qvel).tobytes())
    return h.hexdigest()[:16]


def _run_game(task: Task) -> dict[str, Any]:
    from sim.game import Game

    p = task.params
    wall0, cpu0 = time.perf_counter(), time.process_time()
    g = Game(p.get("scene", "game"), seed=task.seed, opponent=p.get("opponent", "ours"),
             halves=int(p.get("halves", 2)), half_s=float(p.get("minutes", 10.0)) * 60.0,
             ready_s=float(p.get("ready_s", 45.0)), half_time_s=float(p.get("break_s", 10.0)),
             perception=p.get("perception", "oracle"))
    for hook in WORLD_HOOKS:
        hook(g.world)
    with g:
        g.play(max_s=p.get("max_s"))
        result = g.result()
        result["state_digest"] = _state_digest(g.world)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    metrics = game_metrics(result)
    metrics["cpu_s"] = round(cpu, 3)
    return {"metrics": metrics, "result": {"game": result, "timing": {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3)}}}


def _run_scenario(task: Task) -> dict[str, Any]:
    from sim.scenarios import run_scenario

    cpu0 = time.process_time()
    r = run_scenario(task.name, seed=task.seed)
    cpu = time.process_time() - cpu0
    metrics: dict[str, Any] = {"passed": int(r.passed), "sim_s": r.sim_s}
    for k, v in r.figures.items():
        if _num(v) is not None and k not in metrics:
            metrics[k] = _num(v)
    metrics["cpu_s"] = round(cpu, 3)
    d = r.to_dict()
    wall = d.pop("wall_s")
    return {"metrics": metrics, "result": {"scenario": d, "timing": {"wall_s": wall, "cpu_s": round(cpu, 3)}}}


def load_bench(name: str):
    """tests/bench/bench_<name>.py as a module (its `harness` importable, as `touchline bench` does)."""
    path = BENCH_DIR / f"bench_{name}.py"
    if not re.fullmatch(r"[a-z0-9_]+", name) or not path.is_file():
        known = sorted(q.stem.removeprefix("bench_") for q in BENCH_DIR.glob("bench_*.py"))
        raise ValueError(f"unknown benchmark {name!r}; benchmarks: {', '.join(known)}")
    if str(BENCH_DIR) not in sys.path:
        sys.path.insert(0, str(BENCH_DIR))
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_PAIR = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)=(\S+)")


def summary_metrics(line: str) -> dict[str, float]:
    """The numbers of a benchmark's summary line: `walk fwd=0.21 m/s kicks_ok=17/20 x=FELL` ->
    {"fwd": 0.21, "kicks_ok": 0.85} (a ratio a/b as its value; words such as FELL or nan are left out)."""
    out: dict[str, float] = {}
    for key, raw in _PAIR.findall(line):
        raw = raw.rstrip(",;")
        try:
            if "/" in raw:
                a, b = raw.split("/", 1)
                value = float(a) / float(b) if float(b) else math.nan
            else:
                value = float(raw)
        except ValueError:
            continue
        if math.isfinite(value):
            out[key] = value
    return out


def _run_bench(task: Task) -> dict[str, Any]:
    module = load_bench(task.name)
    import harness

    harness.LOG.clear()
    buf = io.StringIO()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(buf):
        summary = module.run(**task.params)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    faults = harness.LOG.all()
    harness.LOG.clear()
    summary = str(summary).strip().splitlines()[-1] if summary else ""
    metrics: dict[str, Any] = summary_metrics(summary)
    metrics["faults"] = len(faults)
    metrics["cpu_s"] = round(cpu, 3)
    return {"metrics": metrics,
            "result": {"summary": summary, "output_tail": buf.getvalue().splitlines()[-40:],
                       "faults": [{"time_s": round(t, 2), "robot": rid, "error": err} for t, rid, err in faults],
                       "timing": {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3)}}}


def _run_probe(task: Task) -> dict[str, Any]:
    p = task.params
    board = None
    if p.get("segments"):  # a blackboard in a game-like private namespace, left behind if killed
        from runtime.shm import Blackboard

        board = Blackboard("blue1", f"private{os.getpid()}-probe", tables=["gcm.game"])
    if p.get("count_file"):
        with open(p["count_file"], "a") as f:
            f.write(f"{task.id} {worker_id()} {time.time():.6f}\n")
    if p.get("sleep_s"):
        time.sleep(float(p["sleep_s"]))
    if p.get("exit"):
        os._exit(int(p["exit"]))  # a crashed worker process, as a segfault in MuJoCo would leave it
    if p.get("raise"):
        raise RuntimeError(str(p["raise"]))
    if board is not None:
        board.close()
    return {"metrics": {"value": task.seed * 2 + 1}, "result": {"seed": task.seed}}
