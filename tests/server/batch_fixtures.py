"""Batch and study files as `touchline batch` / `touchline tune` write them (/work/batch-formats.md,
"touchline-batch/1" and "touchline-study/1"), for the Batches panel's tests and screenshots: a games
batch of 8 seeded games (6 ok, 1 failed after its retry, 1 still running), a scenarios batch, a walk
study of 16 trials with a report, a batch file cut short mid-write and one of another format."""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

from runtime.config import write_atomic

GAMES_ID = "games-20261222-141502"
SCEN_ID = "scenarios-20261222-150000"
STUDY_ID = "walk-20261222-142000"
SEEDS = list(range(11, 19))
# (goals_blue, goals_red) of the finished seeds; seed 17 failed, seed 18 is running
SCORES = {11: (2, 0), 12: (1, 1), 13: (0, 1), 14: (3, 0), 15: (1, 0), 16: (2, 2)}


def game_params(scene: str = "game", opponent: str = "static") -> dict:
    # as sim/batch/tasks.py game_task writes them
    return {"scene": scene, "minutes": 2.0, "halves": 1, "perception": "oracle", "opponent": opponent,
            "ready_s": 20.0, "break_s": 10.0}


def iso(t: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def games_batch(scene: str = "game", state: str = "running", now: float | None = None) -> dict:
    now = time.time() if now is None else now
    tasks, results = [], []
    for i, seed in enumerate(SEEDS):
        tid = f"game-s{seed}-{(seed * 2654435761) % (1 << 24):06x}"
        tasks.append({"id": tid, "kind": "game", "name": "game", "seed": seed, "params": game_params(scene),
                      "timeout_s": 600.0})
        if seed in SCORES:
            b, r = SCORES[seed]
            results.append({"task": tid, "status": "ok", "attempts": 1, "error": None, "wall_s": 38.0 + 1.7 * i,
                            "worker": f"box:{4100 + i % 2}", "started": iso(now - 360 + 40 * i),
                            "finished": iso(now - 320 + 40 * i),
                            "metrics": {"goals_for": b, "goals_against": r, "goal_diff": b - r, "win": int(b > r),
                                        "draw": int(b == r), "loss": int(b < r), "falls": i % 3, "faults": 0,
                                        "sim_s": 140.0},
                            "result": {"game": {"scene": scene, "seed": seed, "opponent": "static",
                                                "score": {"blue": b, "red": r}},
                                       "timing": {"wall_s": 38.0 + 1.7 * i}}})
        elif seed == 17:
            results.append({"task": tid, "status": "failed", "attempts": 2,
                            "error": "RuntimeError: blue3 stopped: walk IK did not converge", "wall_s": 12.5,
                            "worker": "box:4101", "started": iso(now - 60),
                            "finished": iso(now - 25), "metrics": {}, "result": None})
    wins = [int(b > r) for b, r in SCORES.values()]
    diffs = [b - r for b, r in SCORES.values()]

    def wilson(k, n, z=1.96):  # sim/batch/results.py: a rate's interval
        p = k / n
        c = (p + z * z / (2 * n)) / (1 + z * z / n)
        h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return {"mean": p, "ci95_low": c - h, "ci95_high": c + h, "n": n, "rate": True}

    def summ(xs):
        n = len(xs)
        m = sum(xs) / n
        sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
        h = 2.571 * sd / math.sqrt(n)  # t(0.975, 5)
        return {"mean": round(m, 4), "ci95_low": round(m - h, 4), "ci95_high": round(m + h, 4), "n": n}
    return {"format": "touchline-batch/1", "id": GAMES_ID, "kind": "games", "created": iso(now - 362),
            "updated": iso(now - 20), "argv": ["touchline", "batch", "games", "--n", "8", "--seeds", "11-18"],
            "address": "local", "workers": 2, "state": state, "tasks": tasks, "results": results,
            "summary": {"total": 8, "done": 6, "failed": 1, "running": 1 if state == "running" else 0,
                        "metrics": {"win": wilson(sum(wins), len(wins)), "goal_diff": summ(diffs),
                                    "goals_for": summ([b for b, _ in SCORES.values()]),
                                    "goals_against": summ([r for _, r in SCORES.values()])},
                        "win_rate": round(sum(wins) / len(wins), 4)}}


def scenarios_batch(now: float | None = None) -> dict:
    now = time.time() if now is None else now
    tasks = [{"id": f"scenario-kickoff_shot-s{s}", "kind": "scenario", "name": "kickoff_shot", "seed": s, "params": {},
              "timeout_s": 120.0} for s in (1, 2)]
    results = [{"task": tasks[0]["id"], "status": "ok", "attempts": 1, "error": None, "wall_s": 20.0, "worker": "box:1",
                "metrics": {"passed": 1, "first_shot_s": 7.2}, "result": {"passed": True, "message": "shot after 7.2 s"}},
               {"task": tasks[1]["id"], "status": "timeout", "attempts": 2, "error": "exceeded its 120 s time limit",
                "wall_s": 120.0, "worker": "box:2", "metrics": {}, "result": None}]
    return {"format": "touchline-batch/1", "id": SCEN_ID, "kind": "scenarios", "created": iso(now - 7400),
            "updated": iso(now - 7200), "argv": ["touchline", "batch", "scenarios"], "address": "local",
            "workers": 2, "state": "done", "tasks": tasks, "results": results,
            "summary": {"total": 2, "done": 1, "failed": 1, "running": 0,
                        "metrics": {"passed": {"mean": 1.0, "ci95_low": None, "ci95_high": None, "n": 1}},
                        "win_rate": None}}


def study(n: int = 16, now: float | None = None) -> dict:
    now = time.time() if now is None else now
    trials = []
    best = None
    for k in range(n):
        # climbs with noise; every fourth is pruned, trial 5 failed
        if k == 5:
            trials.append({"number": k, "state": "fail", "value": None, "params": {"tStep": 0.3}, "wall_s": 3.0,
                           "intermediate": [], "error": "RuntimeError: the robot fell in its first step"})
            continue
        state = "pruned" if k % 4 == 3 else "complete"
        value = round(0.12 + 0.1 * (1 - math.exp(-k / 5)) + 0.015 * math.sin(k * 2.3), 4)
        if k == 9:
            value = round(value - 1.0, 4)  # infeasible: a fall in the random walk, the constraint's penalty on it
        params = {"tStep": round(0.24 + 0.004 * k, 4), "stepHeight": round(0.018 + 0.001 * (k % 5), 4),
                  "bodyHeight": 0.31}
        # as sim/batch/tune.py writes them: a pruned trial has no value, its intermediate ones say where it stood
        trials.append({"number": k, "state": state, "value": value if state == "complete" else None,
                       "params": params, "wall_s": 11.0 + k % 3,
                       "intermediate": [round(value * 0.5, 4), round(value * 0.6, 4)] if state == "pruned" else [value],
                       "metrics": {}, "feasible": k != 9, "start": k == 0, "error": None})
        if state == "complete" and (best is None or value > best["value"]):
            best = {"number": k, "value": value, "params": params}
    return {"format": "touchline-study/1", "id": STUDY_ID, "target": "walk", "objective": "fwd, falls_random==0",
            "direction": "maximize", "created": iso(now - 4200), "updated": iso(now - 1500),
            "state": "done", "n_trials": n, "start_preset": "configs/walk/default.toml", "trials": trials,
            "best": best, "preset": f"configs/walk/tuned-{STUDY_ID}.toml", "report": f"{STUDY_ID}.html"}


REPORT_HTML = "<!doctype html><title>study report</title><h1 id=report>walk study report</h1>"


def write_all(folder: Path, scene: str = "game", state: str = "running") -> dict[str, dict]:
    """The fixture files in `folder`; returns what was written by id."""
    folder.mkdir(parents=True, exist_ok=True)
    now = time.time()
    g, sc, st = games_batch(scene, state, now), scenarios_batch(now), study(now=now)
    write_atomic(folder / f"{GAMES_ID}.json", json.dumps(g, indent=1), keep_backup=False)
    write_atomic(folder / f"{SCEN_ID}.json", json.dumps(sc, indent=1), keep_backup=False)
    write_atomic(folder / f"{STUDY_ID}.study.json", json.dumps(st, indent=1), keep_backup=False)
    (folder / f"{STUDY_ID}.html").write_text(REPORT_HTML)
    (folder / f"{GAMES_ID}.csv").write_text("task,kind\n")  # the CSV next to it: not listed
    whole = json.dumps(games_batch(scene), indent=1)
    (folder / "games-cut.json").write_text(whole[: len(whole) // 2])  # a batch file cut short mid-write
    (folder / "games-old.json").write_text(json.dumps({"format": "touchline-batch/0", "tasks": []}))
    # each file last written when it says it was (the list is newest first, by the file's time)
    for name, ago_s in ((f"{GAMES_ID}.json", 20), (f"{SCEN_ID}.json", 7200), (f"{STUDY_ID}.study.json", 1500),
                        ("games-cut.json", 3 * 3600), ("games-old.json", 3 * 86400)):
        os.utime(folder / name, (now - ago_s, now - ago_s))
    return {GAMES_ID: g, SCEN_ID: sc, STUDY_ID: st}
