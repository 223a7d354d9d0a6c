"""Game benchmark (issue 16): seeded refereed 5 v 5 games of our team against a static one.

Each game (`--games`, seeds `--seed`, `--seed` + 1, ...) is the `game` scene run by sim.game.Game
with the automatic referee in charge from initial to the end: `--halves` halves of `--minutes`,
`--ready-s` of ready, a 1 s half-time break; the red team is "static" (no perception, no
behaviour: it stands at its kick-off positions, never called inactive) and blue plays on oracle
percepts. Then a vision game (`--vision-s` simulated seconds from initial, the same scene with
rendered camera images; 0 skips it).

Figures:
- rtf_oracle: simulated seconds / CPU seconds of this process over the oracle games (wall-clock
  rtf printed beside it; the machine is shared, so CPU time is the fairer measure).
- rtf_vision: the same for the vision game.
- goals_per_half: blue's goals per half, mean over every half played.
- score_pct_vs_static: share of halves in which blue scored at least once.
- stuck: blue robots that stood still (torso < 5 cm, heading < 10 deg, every joint < 3 deg) for 30 s
  or more while playing and not penalised (sim/game_stats.py still_max_s), summed over the games.
- falls_per_min: blue's falls (torso tilted past 60 deg) per robot-minute of simulated game time.
Bars (issue 16): rtf_oracle >= 1.0, score_pct_vs_static >= 60, stuck = 0 (aims: rtf 3, score 80).
Each is printed with PASS/FAIL; `--bars check` makes a failed bar exit 1 after the summary line.

Summary line: `game rtf_oracle=… rtf_vision=… score_pct_vs_static=… goals_per_half=… stuck=…
falls_per_min=…` (the command adds `faults=N` when a robot's software raised: a crashed robot fails
the benchmark; the referee also penalises it, so the game goes on).
"""
import math
import time

import typer

from harness import LOG
from sim.game import Game

RTF_BAR, SCORE_BAR, STUCK_S = 1.0, 60.0, 30.0

QUICK = {"seed": 7, "games": 1, "minutes": 0.17, "halves": 1, "ready_s": 5.0, "vision_s": 0.0, "bars": "report"}


def _f(v: float, digits: int = 2) -> str:
    return "nan" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def play(seed: int, minutes: float, halves: int, ready_s: float, perception: str = "oracle",
         max_s: float | None = None) -> dict:
    g = Game("game", seed=seed, opponent="static", halves=halves, half_s=minutes * 60.0, ready_s=ready_s,
             half_time_s=1.0, perception=perception)
    LOG.watch(g.world)
    try:
        cpu0, wall0 = time.process_time(), time.perf_counter()
        g.play(max_s=max_s)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        r = g.result()
        stats = r["stats"]
        blue = [rid for rid, v in stats["robots"].items() if v["team"] == "blue"]
        return {"sim_s": g.time_s, "cpu_s": cpu, "wall_s": wall, "score": r["score"],
                "goals_per_half": stats["teams"]["blue"]["goals_per_half"][:halves],
                "stuck": [rid for rid in blue if stats["robots"][rid]["still_max_s"] >= STUCK_S],
                "falls": sum(stats["robots"][rid]["falls"] for rid in blue), "robots": len(blue),
                "shots": stats["teams"]["blue"]["shots_per_half"][:halves],
                "touching": stats["robots_touching"], "penalties": stats["teams"]["blue"]["penalties"]}
    finally:
        LOG.collect(g.world)
        g.close()


def run(seed: int = 7, games: int = 3, minutes: float = 2.0, halves: int = 2, ready_s: float = 30.0,
        vision_s: float = 10.0, bars: str = "check") -> str:
    """Seeded 5 v 5 games against a static team: real-time factors, goals, stuck robots, falls."""
    if bars not in ("check", "report"):
        raise typer.BadParameter(f"{bars!r}: check (a failed bar exits 1) or report", param_hint="--bars")
    results = []
    for k in range(games):
        r = play(seed + k, minutes, halves, ready_s)
        results.append(r)
        print(f"game seed {seed + k}: blue {r['score']['blue']} : {r['score']['red']} red, goals per half "
              f"{r['goals_per_half']}, shots {r['shots']}, {r['touching']} robots touched the ball, "
              f"stuck {r['stuck'] or 'none'}, falls {r['falls']}, penalties {r['penalties']}; "
              f"{r['sim_s']:.0f} s simulated in {r['cpu_s']:.0f} s CPU / {r['wall_s']:.0f} s wall")
    sim_s = sum(r["sim_s"] for r in results)
    cpu_s = sum(r["cpu_s"] for r in results)
    wall_s = sum(r["wall_s"] for r in results)
    rtf = sim_s / cpu_s if cpu_s > 0 else math.nan
    halves_all = [g for r in results for g in r["goals_per_half"]]
    goals_per_half = sum(halves_all) / len(halves_all) if halves_all else math.nan
    score_pct = 100.0 * sum(1 for g in halves_all if g > 0) / len(halves_all) if halves_all else math.nan
    stuck = sum(len(r["stuck"]) for r in results)
    robot_min = sum(r["robots"] * r["sim_s"] / 60.0 for r in results)
    falls_per_min = sum(r["falls"] for r in results) / robot_min if robot_min > 0 else math.nan
    rtf_vision = math.nan
    if vision_s > 0:
        v = play(seed, minutes, halves, ready_s, perception="vision", max_s=vision_s)
        rtf_vision = v["sim_s"] / v["cpu_s"] if v["cpu_s"] > 0 else math.nan
        print(f"vision game seed {seed}: {v['sim_s']:.0f} s simulated in {v['cpu_s']:.0f} s CPU / "
              f"{v['wall_s']:.0f} s wall")
    print(f"oracle games: {sim_s:.0f} s simulated, {cpu_s:.0f} s CPU (rtf {_f(rtf)}), {wall_s:.0f} s wall "
          f"(rtf {_f(sim_s / wall_s if wall_s else math.nan)})")
    ok_rtf = math.isfinite(rtf) and rtf >= RTF_BAR
    ok_score = math.isfinite(score_pct) and score_pct >= SCORE_BAR
    ok_stuck = stuck == 0
    print(f"game bars (issue 16): rtf_oracle {_f(rtf)} >= {RTF_BAR:g}: {'PASS' if ok_rtf else 'FAIL'}; "
          f"score_pct_vs_static {_f(score_pct, 0)} >= {SCORE_BAR:g}: {'PASS' if ok_score else 'FAIL'}; "
          f"stuck {stuck} = 0: {'PASS' if ok_stuck else 'FAIL'}")
    summary = (f"game rtf_oracle={_f(rtf)} rtf_vision={_f(rtf_vision)} score_pct_vs_static={_f(score_pct, 0)} "
               f"goals_per_half={_f(goals_per_half)} stuck={stuck} falls_per_min={_f(falls_per_min)}")
    if bars == "check" and not (ok_rtf and ok_score and ok_stuck):
        faults = len(LOG.all())
        print(summary + (f" faults={faults}" if faults else ""))
        raise typer.Exit(1)
    return summary
