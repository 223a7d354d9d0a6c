"""Behaviour benchmark (issue 15): ten robots playing on oracle percepts.

World: the default scene's two teams of five at their kick-off positions (blue kicks off), every
robot with its whole software (cognition on oracle percepts with the world model; main loop:
Game -> Body -> Head FSMs, then motion and walk), one world per seed (`--seeds`, default 7,8,9:
seeds nobody tuned on). Each robot starts in set, penalised for 0.1 s and then not: the world
model's manual placement (a robot placed by hand in set starts at its player's set position, which
are the default scene's poses), as after a real game's ready. After `set_s` of set the bench writes
"playing" into every robot's gcm.game (the kick-off whistle, as a GameController would) and the
game runs `seconds` more.

Figures:
- tick_ms p50 / p95: per robot and main-loop tick, the wall time of its behaviour tick (Game +
  Body + Head FSMs and the WorldView refresh) plus its Motion tick (walk included), timed with
  time.perf_counter around those two modules only (not physics, not cognition), over every
  robot, tick and seed after the whistle.
- first_touch_s: from the whistle to the first tick the ball has moved 3 cm from its spot
  (median over the seeds).
- approach_kick_pct: entries into bodyApproach (every field player) followed by bodyKick or
  bodyWalkKick of the same robot within 15 s; entries in the last 15 s of a run are not counted
  (their outcome is unknown).
- falls: the motion state machines' fall counts, summed.

Bars (issue 15): tick p95 <= 1 ms (aim 0.5), approach-to-kick >= 80 %. Each is printed with
PASS/FAIL; a failed bar makes the command exit 1 after the summary line (unless `--bars report`,
as the quick run of tests/server/test_bench_faults.py does). `--profile` prints the cProfile of
the timed modules (top 25 by cumulative time) for the first seed.

Summary line: `behaviour tick_ms_p50=… tick_ms_p95=… first_touch_s=… approach_kick_pct=… falls=…`
(the command adds `faults=N` when a robot's software raised).
"""

import cProfile
import io
import math
import pstats
import time

import numpy as np
import typer

from harness import LOG, bench_world
from sim.scene import SceneConfig, load_scene
from sim.software import install_software

TICK_S = 0.01
KICK_WINDOW_S = 15.0
TOUCH_M = 0.03
TICK_P95_BAR_MS = 1.0
APPROACH_KICK_BAR_PCT = 80.0
SET, PLAYING = 2.0, 3.0
PLACE_TICKS = 10  # penalised this long at the start of set (the world model sees it in 3 frames)

QUICK = {"seeds": "7", "seconds": 3.0, "set_s": 0.5, "bars": "report"}


class Timed:
    """A main-loop module whose tick() adds its wall time to the robot's current tick."""

    def __init__(self, module, clock, profile: cProfile.Profile | None):
        self.module = module
        self.kind = "behaviour" if type(module).__name__ == "Behaviour" else "motion"
        self.clock = clock
        self.profile = profile

    def tick(self) -> None:
        c0 = time.thread_time()
        t0 = time.perf_counter()
        if self.profile is not None:
            self.profile.enable()
            try:
                self.module.tick()
            finally:
                self.profile.disable()
        else:
            self.module.tick()
        dt = time.perf_counter() - t0
        self.clock.cpu += time.thread_time() - c0
        self.clock.acc += dt
        self.clock.parts[self.kind] += dt


class TickClock:
    """One robot's main-loop time per tick: behaviour + motion, and each on its own."""

    def __init__(self):
        self.acc = self.cpu = 0.0
        self.parts = {"behaviour": 0.0, "motion": 0.0}
        self.samples: list[float] = []
        self.cpu_samples: list[float] = []
        self.part_samples: dict[str, list[float]] = {"behaviour": [], "motion": []}

    def close_tick(self, keep: bool) -> None:
        if keep and self.acc > 0.0:
            self.samples.append(self.acc)
            self.cpu_samples.append(self.cpu)
            for k, v in self.parts.items():
                self.part_samples[k].append(v)
        self.acc = self.cpu = 0.0
        for k in self.parts:
            self.parts[k] = 0.0


def game_scene(seed: int) -> SceneConfig:
    base = load_scene("default")
    info = base.scene.model_copy(update={"name": "bench_behaviour", "seed": seed, "perception": "oracle",
                                         "behaviour": True})
    return SceneConfig(scene=info, ball=base.ball, robots=base.robots)


def approach_outcomes(history: list[tuple[float, str]], t_end: float,
                      failures: list | None = None) -> tuple[int, int]:
    """(approaches counted, those followed by a kick within KICK_WINDOW_S); `history` is one
    robot's (time, state entered) list. Entries later than t_end - window are not counted. The
    states a failed approach went through are appended to `failures`."""
    counted = kicked = 0
    for i, (t, state) in enumerate(history):
        if state != "bodyApproach" or t > t_end - KICK_WINDOW_S:
            continue
        counted += 1
        path = []
        for t2, s2 in history[i + 1:]:
            if t2 - t > KICK_WINDOW_S:
                break
            if s2 in ("bodyKick", "bodyWalkKick"):
                kicked += 1
                path = None
                break
            path.append(f"{s2.removeprefix('body')}@{t2 - t:.1f}")
        if path is not None and failures is not None:
            failures.append((t, path))
    return counted, kicked


def run_seed(seed: int, seconds: float, set_s: float, profile: cProfile.Profile | None) -> dict:
    scene = game_scene(seed)
    out = {"ticks": [], "cpu": [], "parts": {"behaviour": [], "motion": []}, "first_touch": math.nan, "approaches": 0, "kicks": 0, "falls": 0}
    with bench_world(scene) as world, install_software(world) as software:
        clocks, histories = {}, {}
        for rid in software:
            sw = software[rid]
            clock = clocks[rid] = TickClock()
            sw.runtime.modules[:] = [Timed(m, clock, profile) for m in sw.runtime.modules]
            # placed by hand in set: a penalty lifted in set puts the world model at the player's
            # set position (the default scene's poses are those), as after a real game's ready
            pen = [0.0] * 5
            pen[int(sw.blackboard["gcm.team"].read()["player_id"]) - 1] = 15.0  # manual
            sw.blackboard["gcm.game"].write(state=SET, penalty=pen)
            if sw.behaviour is not None:
                hist = histories[rid] = []
                sw.behaviour.fsms["body"].listeners.append(
                    lambda fsm, tr, hist=hist: hist.append((world.time_s, tr.target)))
        world.step(PLACE_TICKS)
        for rid in software:
            software[rid].blackboard["gcm.game"].write(penalty=[0.0] * 5)
        world.step(max(0, round(set_s / TICK_S) - PLACE_TICKS))
        for c in clocks.values():
            c.close_tick(False)
        for rid in software:
            software[rid].blackboard["gcm.game"].write(state=PLAYING)  # the whistle
        t_whistle = world.time_s
        b0 = world.ball_position()[:2].copy()
        for _ in range(round(seconds / TICK_S)):
            world.step(1)
            for c in clocks.values():
                c.close_tick(True)
            if math.isnan(out["first_touch"]) and np.hypot(*(world.ball_position()[:2] - b0)) > TOUCH_M:
                out["first_touch"] = world.time_s - t_whistle
        for c in clocks.values():
            out["ticks"].extend(c.samples)
            out["cpu"].extend(c.cpu_samples)
            for k, v in c.part_samples.items():
                out["parts"][k].extend(v)
        out["failures"] = []
        for rid, hist in histories.items():
            fails = []
            n, k = approach_outcomes(hist, world.time_s, fails)
            out["failures"] += [(rid, t, path) for t, path in fails]
            out["approaches"] += n
            out["kicks"] += k
        out["falls"] = sum(software[rid].motion.fall_count for rid in software)
        out["per_robot"] = {rid: (approach_outcomes(h, world.time_s), software[rid].motion.fall_count)
                            for rid, h in histories.items()}
    return out


def _f(v: float, nd: int = 3) -> str:
    return "nan" if v is None or not math.isfinite(v) else f"{v:.{nd}f}"


def run(seeds: str = "7,8,9", seconds: float = 60.0, set_s: float = 2.0, profile: bool = False,
        bars: str = "check") -> str:
    """Behaviour tick time (10 robots), kick-off to first touch, approaches ending in a kick."""
    try:
        seed_list = [int(s) for s in seeds.split(",") if s.strip()]
    except ValueError:
        raise typer.BadParameter(f"{seeds!r}: give a comma-separated list of integers", param_hint="--seeds")
    if not seed_list:
        raise typer.BadParameter("no seed given", param_hint="--seeds")
    if bars not in ("check", "report"):
        raise typer.BadParameter(f"{bars!r}: check (a failed bar exits 1) or report", param_hint="--bars")
    if seconds <= 0 or set_s < 0:
        raise typer.BadParameter("--seconds must be > 0 and --set-s >= 0")
    wall0, cpu0 = time.monotonic(), time.process_time()
    ticks, touches, approaches, kicks, falls = [], [], 0, 0, 0
    parts: dict[str, list[float]] = {"behaviour": [], "motion": []}
    cpu: list[float] = []
    prof = cProfile.Profile() if profile else None
    for i, seed in enumerate(seed_list):
        r = run_seed(seed, seconds, set_s, prof if i == 0 else None)
        ticks += r["ticks"]
        cpu += r["cpu"]
        for k, v in r["parts"].items():
            parts[k] += v
        touches.append(r["first_touch"])
        approaches += r["approaches"]
        kicks += r["kicks"]
        falls += r["falls"]
        arr = np.asarray(r["ticks"]) * 1e3
        print(f"behaviour seed {seed}: {seconds:g} s of play, tick p50 {_f(np.median(arr) if len(arr) else math.nan)} "
              f"p95 {_f(np.percentile(arr, 95) if len(arr) else math.nan)} ms, first touch "
              f"{_f(r['first_touch'], 2)} s, approaches {r['approaches']} -> kick within 15 s {r['kicks']}, "
              f"falls {r['falls']}")
        for rid, ((n, k), f) in sorted(r.get("per_robot", {}).items()):
            if n or f:
                print(f"    {rid:6s} approaches {n:3d} kicked {k:3d} falls {f}")
        for rid, t, path in r.get("failures", []):
            print(f"    no kick: {rid} approach at {t:.1f} s, then {' '.join(path[:8]) or '(stayed)'}")
    arr = np.asarray(ticks) * 1e3
    p50 = float(np.median(arr)) if len(arr) else math.nan
    p95 = float(np.percentile(arr, 95)) if len(arr) else math.nan
    c = np.asarray(cpu) * 1e3
    if len(c):
        print(f"behaviour: the same ticks in thread CPU time (what a busy machine's preemption does not inflate): "
              f"p50 {_f(float(np.median(c)))} ms, p95 {_f(float(np.percentile(c, 95)))} ms")
    for k, v in parts.items():
        a = np.asarray(v) * 1e3
        if len(a):
            print(f"behaviour: {k} alone per robot and tick: p50 {_f(float(np.median(a)))} ms, "
                  f"p95 {_f(float(np.percentile(a, 95)))} ms")
    finite = [t for t in touches if math.isfinite(t)]
    first = float(np.median(finite)) if finite else math.nan
    pct = 100.0 * kicks / approaches if approaches else math.nan
    print(f"behaviour: {len(seed_list)} runs, {time.monotonic() - wall0:.0f} s wall, "
          f"{time.process_time() - cpu0:.0f} s CPU; first touch per seed {[_f(t, 2) for t in touches]}")
    ok_tick = math.isfinite(p95) and p95 <= TICK_P95_BAR_MS
    ok_kick = math.isfinite(pct) and pct >= APPROACH_KICK_BAR_PCT
    print(f"behaviour bars (issue 15): tick p95 {_f(p95)} ms <= {TICK_P95_BAR_MS:g}: {'PASS' if ok_tick else 'FAIL'}; "
          f"approach-to-kick {_f(pct, 1)} % >= {APPROACH_KICK_BAR_PCT:g}: {'PASS' if ok_kick else 'FAIL'}")
    if prof is not None:
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("cumulative").print_stats(25)
        print(s.getvalue())
    summary = (f"behaviour tick_ms_p50={_f(p50)} tick_ms_p95={_f(p95)} first_touch_s={_f(first, 2)} "
               f"approach_kick_pct={_f(pct, 1)} falls={falls}")
    if bars == "check" and not (ok_tick and ok_kick):
        # a failed bar fails the command; the summary line is still the last line
        faults = len(LOG.all())
        print(summary + (f" faults={faults}" if faults else ""))
        raise typer.Exit(1)
    return summary


if __name__ == "__main__":
    print(run())
