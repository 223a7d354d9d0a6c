"""Behaviour benchmark (issue 15): ten robots playing on oracle percepts.

World: the default scene's two teams of five at their kick-off positions (blue kicks off), every
robot with its whole software (cognition on oracle percepts with the world model; main loop:
Game -> Body -> Head FSMs, then motion and walk), one world per seed (`--seeds`, default 7,8,9:
seeds nobody tuned on). Each robot starts in set, penalised for 0.1 s and then not: the world
model's manual placement (a robot placed by hand in set starts at its player's set position, which
are the default scene's poses), as after a real game's ready. After `set_s` of set the bench writes
"playing" into every robot's gcm.game (the kick-off whistle, as a GameController would) and the
game runs `seconds` more (default 15 s: the game gives the tick times and the first touch; its
few approaches count only with `--seconds` above 15, e.g. 45).

Figures:
- tick_ms p50 / p95: per robot and main-loop tick, the wall time of its behaviour tick (Game +
  Body + Head FSMs and the WorldView refresh) plus its Motion tick (walk included), timed with
  time.perf_counter around those two modules only (not physics, not cognition), over every
  robot, tick and seed after the whistle.
- first_touch_s: from the whistle to the first tick the ball has moved 3 cm from its spot
  (median over the seeds).
- approach_kick_pct: entries into bodyApproach followed by bodyKick or bodyWalkKick of the same
  robot within 15 s, over the games (every field player; entries in the last 15 s of a run are
  not counted: their outcome is unknown) and the approach trials below, which give most of them
  (a 10-robot game of 30 s has a handful of approaches; `game N/M` and `trials N/M` are printed
  apart).
- approach trials (`--trials` per seed, default 10): a single striker (blue 2, its whole software
  on oracle percepts) and the ball, placed by the seed: the ball anywhere on the field inside
  the penalty-box lines' x, the robot 0.4-1.2 m from it on any side (so a third of them stand on
  the goal side and must go round the ball: bodyOrbit), facing the ball within 45 deg; its world
  model is told where it stands (placed by hand, as in the game's set). A trial ends 1 s after
  the first kick starts, or 15 s after its last approach began, or at `trial_s`.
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
from sim.scene import BallPlacement, RobotPlacement, SceneConfig, load_scene
from sim.software import install_software

TICK_S = 0.01
KICK_WINDOW_S = 15.0
TOUCH_M = 0.03
TICK_P95_BAR_MS = 1.0
APPROACH_KICK_BAR_PCT = 80.0
SET, PLAYING = 2.0, 3.0
PLACE_TICKS = 10  # penalised this long at the start of set (the world model sees it in 3 frames)

QUICK = {"seeds": "7", "seconds": 3.0, "set_s": 0.5, "trials": 1, "trial_s": 3.0, "bars": "report"}
TRIAL_SALT = 0x617070  # "app": the trials' placements draw from their own stream of the seed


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


def approach_outcomes(history: list[tuple[float, str]], t_end: float, failures: list | None = None,
                      stopped_at_kick: bool = False) -> tuple[int, int]:
    """(approaches counted, those followed by a kick within KICK_WINDOW_S); `history` is one
    robot's (time, state entered) list. Entries later than t_end - window are not counted (their
    outcome is unknown), except, in a run that stopped at a kick (`stopped_at_kick`, the trials),
    those that kicked. The states a failed approach went through are appended to `failures`."""
    counted = kicked = 0
    for i, (t, state, *_) in enumerate(history):
        if state != "bodyApproach":
            continue
        path = []
        for t2, s2, *event in history[i + 1:]:
            if t2 - t > KICK_WINDOW_S:
                break
            if s2 in ("bodyKick", "bodyWalkKick"):
                path = None
                break
            path.append(f"{s2.removeprefix('body')}{'(' + event[0] + ')' if event else ''}@{t2 - t:.1f}")
        late = t > t_end - KICK_WINDOW_S
        if path is None and (stopped_at_kick or not late):
            counted += 1
            kicked += 1
        elif path is not None and not late:
            counted += 1
            if failures is not None:
                failures.append((t, path))
    return counted, kicked


def trial_scene(seed: int, k: int) -> SceneConfig:
    """Approach trial k of a seed: the ball and one striker 0.4-1.2 m from it, on any side."""
    rng = np.random.default_rng([seed, k, TRIAL_SALT])
    bx, by = rng.uniform(-3.2, 3.2), rng.uniform(-2.2, 2.2)
    d, around = rng.uniform(0.4, 1.2), rng.uniform(-math.pi, math.pi)
    x, y = bx + d * math.cos(around), by + d * math.sin(around)
    heading = math.degrees(math.atan2(by - y, bx - x)) + rng.uniform(-45.0, 45.0)
    base = load_scene("single").scene
    info = base.model_copy(update={"name": "bench_approach", "seed": seed * 1000 + k, "perception": "oracle",
                                   "behaviour": True})
    return SceneConfig(scene=info, ball=BallPlacement(position_m=(bx, by)),
                       robots=[RobotPlacement(team="blue", number=2, pose=(x, y, heading))])


def run_trial(seed: int, k: int, limit_s: float) -> dict:
    scene = trial_scene(seed, k)
    placement = scene.robots[0]
    with bench_world(scene) as world, install_software(world) as software:
        sw = software[placement.robot_id]
        x, y, heading = placement.pose
        # placed by hand where the robot knows it stands (as the game's manual placement in set)
        sw.cognition.world.filter.init_clusters([(x, y, math.radians(heading))], (0.03, 0.03, math.radians(3.0)))
        hist: list[tuple[float, str]] = []
        body = sw.behaviour.fsms["body"] if sw.behaviour is not None else None
        if body is not None:
            body.listeners.append(lambda fsm, tr: hist.append((world.time_s, tr.target, tr.event)))
        kicked_at = None
        while world.time_s < limit_s:
            world.step(10)
            if kicked_at is None and hist and hist[-1][1] in ("bodyKick", "bodyWalkKick"):
                kicked_at = world.time_s
            if kicked_at is not None and world.time_s > kicked_at + 1.0:
                break
            last = max((t for t, st, _ in hist if st == "bodyApproach"), default=None)
            if kicked_at is None and last is not None and world.time_s > last + KICK_WINDOW_S:
                break
        fails: list = []
        n, kicks = approach_outcomes(hist, world.time_s, fails, stopped_at_kick=True)
        return {"approaches": n, "kicks": kicks, "failures": fails, "sim_s": world.time_s,
                "kick_s": kicked_at, "falls": sw.motion.fall_count,
                "orbit": any(st == "bodyOrbit" for _, st, _ in hist)}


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
                    lambda fsm, tr, hist=hist: hist.append((world.time_s, tr.target, tr.event)))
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


def run(seeds: str = "7,8,9", seconds: float = 15.0, set_s: float = 2.0, trials: int = 10, trial_s: float = 35.0,
        profile: bool = False, bars: str = "check") -> str:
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
    if trials < 0 or trial_s <= 0:
        raise typer.BadParameter("--trials must be >= 0 and --trial-s > 0")
    wall0, cpu0 = time.monotonic(), time.process_time()
    ticks, touches, approaches, kicks, falls = [], [], 0, 0, 0
    game_n = game_k = trial_n = trial_k = 0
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
        game_n, game_k = game_n + r["approaches"], game_k + r["kicks"]
        seed_n = seed_k = seed_orbits = 0
        for k in range(trials):
            tr = run_trial(seed, k, trial_s)
            seed_n, seed_k, falls = seed_n + tr["approaches"], seed_k + tr["kicks"], falls + tr["falls"]
            seed_orbits += tr["orbit"]
            for t, path in tr["failures"]:
                print(f"    no kick: trial {seed}/{k} approach at {t:.1f} s, then {' '.join(path[:8]) or '(stayed)'}")
        if trials:
            print(f"behaviour seed {seed}: {trials} approach trials ({seed_orbits} went round the ball), approaches "
                  f"{seed_n} -> kick within 15 s {seed_k}")
        trial_n, trial_k = trial_n + seed_n, trial_k + seed_k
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
    approaches, kicks = game_n + trial_n, game_k + trial_k
    pct = 100.0 * kicks / approaches if approaches else math.nan
    print(f"behaviour: approaches ending in a kick within 15 s: game {game_k}/{game_n}, trials {trial_k}/{trial_n}")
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
