"""Parameter search with Optuna, trials as Ray tasks: walk presets (configs/walk) and behaviour
parameter files (configs/behaviour/player.toml), `touchline tune walk|behaviour` (issue 19, item 5).

    study = TuneStudy.create("walk", "fwd, falls_random==0", n_trials=16, start="configs/walk/default.toml")
    with ray_session(None, 2):
        study.run()                     # Optuna ask/tell in this process, stages as Ray tasks

The objective language (parse_objective): the first comma-separated term is the metric, maximised
(`fwd`, `max:fwd`) or minimised (`min:falls_random`, `-falls_random`); each further term is a
constraint `name==v`, `name<=v` or `name>=v` on any metric. A trial that breaks a constraint is
infeasible: its value is the metric pushed PENALTY plus the size of the violation the wrong way, so
every feasible trial ranks above every infeasible one and the sampler still sees which infeasible
ones came closer.

A trial is evaluated in stages (walk: short patterns and random commands, then longer ones;
behaviour: one seeded game per stage), each stage one Ray task of one CPU. After a stage the
driver reports the objective so far (`trial.report(value, stage)`) and asks the pruner
(Optuna's MedianPruner) whether to go on: a trial worse than the median of the finished trials at
that stage is pruned, and its later stages never run. Several trials run at once (as many as the
cluster has CPUs, or `workers`); the sampler is TPE with the constant liar, so trials asked while
others run spread out.

Walk measurements are the walk bench's (tests/bench/bench_walk.py: run_pattern, run_random,
tracking); behaviour measurements are seeded short games (sim.game.Game) of our team with the
trial's parameters against a fixed opponent, every trial on the same seeds. Two rates over a trial's
games: `points_rate` (win 1, draw 1/2, loss 0; the default objective: a draw against a defence is
progress) and `win_rate` (games won / games played, as `touchline batch` reports it).

Files in `out` (default batches/, the format in /work/batch-formats.md "Study"):
    <id>.db          Optuna's SQLite storage; the study's settings are in its user attributes,
                     so `--resume <id>` continues it
    <id>.study.json  the study as the dashboard reads it, written atomically after every trial
    <id>.html        the report: objective over trials with the best so far, parameter importances
and the best parameters as a preset: configs/walk/<name>.toml (a walk preset the walk tuner lists
and loads) or configs/behaviour/<name>/player.toml (for `--opponent params:configs/behaviour/<name>`
and `touchline game`), never over an existing one without `force`; nothing when the best trial is the start
itself (nothing beat it). The preset goes to the repository's configs even when `out` is elsewhere
(the walk tuner lists it there); its full path is printed. The HTML report and the JSON are
rewritten (atomically) after every finished trial.

This is sim code, not robot software: it reads and writes no blackboard table.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import re
import socket
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import tomlkit
from pydantic import BaseModel

from runtime.config import ConfigError, load_config, validate_data, write_atomic

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

REPO = Path(__file__).resolve().parents[2]
BENCH_DIR = REPO / "tests" / "bench"
DEFAULT_OUT = REPO / "batches"
WALK_PRESETS = REPO / "configs" / "walk"
BEHAVIOUR_DIR = REPO / "configs" / "behaviour"
FORMAT = "touchline-study/1"
PENALTY = 1000.0  # an infeasible trial's value is this (plus its violation) worse than its metric
EQ_TOL = 1e-9
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")  # as the walk tuner's preset names

TARGETS = ("walk", "behaviour")

# ---------------------------------------------------------------- metrics
WALK_METRICS = {
    "fwd": "forward speed at the forward limit velLimitXFwd, m/s (0 if it fell)",
    "back": "backward speed |vx| at velLimitXBack, m/s (0 if it fell)",
    "side": "sideways speed to the left at velLimitY, m/s (0 if it fell)",
    "turn": "left turn rate at velLimitA, deg/s (0 if it fell)",
    "track_min": "smallest tracking ratio achieved/commanded over the bench's 8 patterns (0 where one fell)",
    "odo_err_max": "largest odometry error over the 8 patterns, % of the distance walked (patterns under 0.5 m "
                   "not counted; 100 for one that fell)",
    "falls_pattern": "patterns that ended in a fall or a fault (of those the objective measures; at least forward)",
    "falls_random": "falls under random commands (the larger of ground truth and the state machine's count)",
    "stuck": "times the random-command robot had to be put back on its feet by hand",
}
BEHAVIOUR_METRICS = {
    "points_rate": "mean over the games of win 1, draw 0.5, loss 0 (our team is blue)",
    "win_rate": "games won / games played, as `touchline batch` counts it (a draw is not a win)",
    "goal_diff": "mean goals for minus goals against per game",
    "goals_for": "mean goals scored per game",
    "goals_against": "mean goals conceded per game",
    "shots": "mean shots on goal per game",
    "falls": "mean falls of our robots per game",
    "touches": "mean ball touches of our robots per game",
}

# which bench patterns each walk metric needs (command from the limits, as bench_walk.run's)
PATTERNS = {
    "forward": lambda lim: (lim.velLimitXFwd, 0.0, 0.0),
    "backward": lambda lim: (lim.velLimitXBack, 0.0, 0.0),
    "left": lambda lim: (0.0, lim.velLimitY, 0.0),
    "right": lambda lim: (0.0, -lim.velLimitY, 0.0),
    "turn_left": lambda lim: (0.0, 0.0, lim.velLimitA),
    "turn_right": lambda lim: (0.0, 0.0, -lim.velLimitA),
    "diag_left": lambda lim: (0.7 * lim.velLimitXFwd, 0.7 * lim.velLimitY, 0.0),
    "diag_right": lambda lim: (0.7 * lim.velLimitXFwd, -0.7 * lim.velLimitY, 0.0),
}
PATTERNS_OF = {"fwd": ("forward",), "back": ("backward",), "side": ("left",), "turn": ("turn_left",),
               "track_min": tuple(PATTERNS), "odo_err_max": tuple(PATTERNS), "falls_pattern": ("forward",)}
SPEED_OF = {"fwd": ("forward", "vx", True), "back": ("backward", "vx", True), "side": ("left", "vy", False),
            "turn": ("turn_left", "va_deg", False)}

DEFAULT_WALK_PARAMS = ("tStep", "tZmp", "bodyHeight", "stepHeight", "supportX", "velLimitXFwd", "stanceLimitXFwd")
DEFAULT_BEHAVIOUR_PARAMS = ("approach.max_speed_m_s", "approach.kick_x_m", "approach.align_deg",
                            "aim.post_frac", "aim.tolerance_m")


class TuneError(ValueError):
    """Bad input to the tuner (objective, parameters, names, files); `str()` is the one message."""


# ---------------------------------------------------------------- the objective language
@dataclass(frozen=True)
class Constraint:
    name: str
    op: str  # "==" | "<=" | ">="
    bound: float

    def violation(self, v: float) -> float:
        """How far `v` is outside the constraint (0: met)."""
        if not math.isfinite(v):
            return math.inf
        if self.op == "==":
            d = abs(v - self.bound)
            return 0.0 if d <= EQ_TOL * max(1.0, abs(self.bound)) else d
        if self.op == "<=":
            return max(0.0, v - self.bound)
        return max(0.0, self.bound - v)

    def __str__(self) -> str:
        return f"{self.name}{self.op}{self.bound:g}"


@dataclass(frozen=True)
class Objective:
    text: str
    metric: str
    direction: str  # "maximize" | "minimize"
    constraints: tuple[Constraint, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys((self.metric, *(c.name for c in self.constraints))))

    def max_falls(self) -> int | None:
        """The most random-walk falls a feasible trial may have (falls_random==v or <=v), or None:
        beyond it the walk stops early, the trial is infeasible already."""
        bounds = [c.bound for c in self.constraints if c.name == "falls_random" and c.op in ("==", "<=")]
        if not bounds or self.metric == "falls_random" or "stuck" in self.names:
            return None  # falls are what is optimised, or stuck needs the whole walk: measure it all
        return int(math.floor(min(bounds)))

    def min_track(self) -> float | None:
        """The smallest track_min a feasible trial may have (track_min>=v or ==v), or None: a pattern
        tracking below it breaks the constraint, the stage need not walk the others."""
        bounds = [c.bound for c in self.constraints if c.name == "track_min" and c.op in (">=", "==")]
        if not bounds or self.metric in ("track_min", "falls_pattern") or "falls_pattern" in self.names \
                or {"back", "side", "turn", "odo_err_max"} & set(self.names):
            return None  # the patterns are what is measured: walk them all
        return max(bounds)

    def evaluate(self, metrics: dict[str, float]) -> tuple[float, bool, float]:
        """(value for Optuna, feasible, total violation) from a trial's metrics."""
        v = float(metrics[self.metric])
        violation = sum(c.violation(float(metrics[c.name])) for c in self.constraints)
        sign = 1.0 if self.direction == "maximize" else -1.0
        if not math.isfinite(v):
            return -sign * 2 * PENALTY, False, violation
        if violation > 0.0:
            return v - sign * (PENALTY + min(violation, PENALTY)), False, violation
        return v, True, 0.0


_METRIC = re.compile(r"^(?:(max|min)\s*:\s*|(-)\s*)?([A-Za-z_][A-Za-z0-9_]*)$")
_CONSTRAINT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*(==|<=|>=)\s*(\S+)$")
_OPS_HINT = "use name==value, name<=value or name>=value"


def parse_objective(text: str, target: str) -> Objective:
    """The objective of `text` for `target` ("walk" | "behaviour"); TuneError with one clear message."""
    metrics = WALK_METRICS if target == "walk" else BEHAVIOUR_METRICS
    known = ", ".join(metrics)
    where = f"objective {text!r}"
    if not isinstance(text, str) or not text.strip():
        raise TuneError(f"the objective is empty: give a {target} metric to maximise (e.g. "
                        f"{'fwd' if target == 'walk' else 'points_rate'}) or minimise (min:NAME or -NAME), then "
                        f"constraints after commas; metrics: {known}")
    terms = [t.strip() for t in text.split(",")]
    for k, t in enumerate(terms, 1):
        if not t:
            raise TuneError(f"{where}: term {k} is empty (a stray comma?)")
    m = _METRIC.match(terms[0])
    if not m:
        if _CONSTRAINT.match(terms[0]) or any(op in terms[0] for op in ("=", "<", ">")):
            raise TuneError(f"{where}: the first term {terms[0]!r} must be the metric to optimise (e.g. "
                            f"'{next(iter(metrics))}' or 'min:{next(iter(metrics))}'); constraints come after it")
        raise TuneError(f"{where}: the first term {terms[0]!r} is not a metric: write NAME or max:NAME to "
                        f"maximise, min:NAME or -NAME to minimise; metrics: {known}")
    prefix, minus, metric = m.groups()
    if metric not in metrics:
        raise TuneError(f"{where}: unknown {target} metric {metric!r}; metrics: {known}")
    direction = "minimize" if (prefix == "min" or minus) else "maximize"
    constraints = []
    for k, t in enumerate(terms[1:], 2):
        c = _CONSTRAINT.match(t)
        if not c:
            if _METRIC.match(t):
                raise TuneError(f"{where}: term {k} {t!r}: only the first term is the metric; later terms are "
                                f"constraints ({_OPS_HINT})")
            raise TuneError(f"{where}: term {k} {t!r} is not a constraint: {_OPS_HINT} "
                            f"(no single '=', '<' or '>')")
        name, op, num = c.groups()
        if name not in metrics:
            raise TuneError(f"{where}: term {k} {t!r}: unknown {target} metric {name!r}; metrics: {known}")
        try:
            bound = float(num)
        except ValueError:
            raise TuneError(f"{where}: term {k} {t!r}: {num!r} is not a number") from None
        if not math.isfinite(bound):
            raise TuneError(f"{where}: term {k} {t!r}: the bound must be a finite number")
        constraints.append(Constraint(name, op, bound))
    return Objective(text.strip(), metric, direction, tuple(constraints))


# ---------------------------------------------------------------- the search space
@dataclass(frozen=True)
class Param:
    key: str     # dotted path in the parameter file, e.g. "timing.tStep"
    name: str    # what the user wrote and Optuna's parameter name (tStep, approach.kick_x_m)
    lo: float
    hi: float
    integer: bool = False


def _bounds(fi) -> tuple[float | None, float | None]:
    lo = hi = None
    for meta in fi.metadata:
        if getattr(meta, "ge", None) is not None:
            lo = meta.ge
        if getattr(meta, "gt", None) is not None:
            lo = meta.gt
        if getattr(meta, "le", None) is not None:
            hi = meta.le
        if getattr(meta, "lt", None) is not None:
            hi = meta.lt
    return lo, hi


def numeric_fields(model: type[BaseModel], prefix: str = "") -> dict[str, tuple[float, float, bool]]:
    """Every bounded float/int field of `model` (nested models walked): dotted key -> (lo, hi, integer)."""
    out: dict[str, tuple[float, float, bool]] = {}
    for name, fi in model.model_fields.items():
        tp = fi.annotation
        key = f"{prefix}{name}"
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            out.update(numeric_fields(tp, key + "."))
        elif tp in (float, int) and tp is not bool:
            lo, hi = _bounds(fi)
            if lo is not None and hi is not None:
                out[key] = (float(lo), float(hi), tp is int)
    return out


def _get(data: dict, key: str) -> Any:
    for part in key.split("."):
        data = data[part]
    return data


def _set(data: dict, key: str, value: Any) -> None:
    *path, last = key.split(".")
    for part in path:
        data = data[part]
    data[last] = value


def parse_space(spec: str | list[str] | None, model: type[BaseModel], start: dict, target: str,
                around: float | None = None) -> list[Param]:
    """`--params "tStep,bodyHeight=0.28:0.32,approach.kick_x_m"`: each name (the short name where it is
    unique, else group.name) with the schema's range, or a narrower `lo:hi` within it. With `around`
    (0 < around <= 1) a name without `lo:hi` gets the start value ± around × its schema range (clipped
    to the schema): a local search near a preset that works, where the whole range mostly falls."""
    if around is not None and not 0.0 < around <= 1.0:
        raise TuneError(f"--around must be within 0 .. 1 (a fraction of each schema range), got {around:g}")
    fields = numeric_fields(model)
    short: dict[str, list[str]] = {}
    for key in fields:
        short.setdefault(key.rsplit(".", 1)[-1], []).append(key)
    if spec is None:
        items = list(DEFAULT_WALK_PARAMS if target == "walk" else DEFAULT_BEHAVIOUR_PARAMS)
    elif isinstance(spec, str):
        items = [s.strip() for s in spec.split(",")]
    else:
        items = [s.strip() for part in spec for s in part.split(",")]
    if not items or any(not s for s in items):
        raise TuneError(f"--params {spec!r}: give comma-separated parameter names, each optionally NAME=LO:HI")
    out: list[Param] = []
    for item in items:
        name, _, rng = item.partition("=")
        name = name.strip()
        if name in fields:
            key = name
        elif len(short.get(name, [])) == 1:
            key = short[name][0]
        elif name in short:
            raise TuneError(f"--params: {name!r} is ambiguous: write one of {', '.join(short[name])}")
        else:
            raise TuneError(f"--params: unknown {target} parameter {name!r} (numeric parameters of "
                            f"{'runtime/motion/walk_params.py' if target == 'walk' else 'runtime/behaviour/params.py'}, "
                            f"e.g. {', '.join(list(fields)[:4])}, ...)")
        lo, hi, integer = fields[key]
        if rng:
            try:
                a, b = (float(x) for x in rng.split(":"))
            except ValueError:
                raise TuneError(f"--params {item!r}: the range must be LO:HI, two numbers") from None
            if not (lo <= a < b <= hi):
                raise TuneError(f"--params {item!r}: the range must lie within the schema's {lo:g} .. {hi:g} "
                                f"and LO < HI")
            lo, hi = a, b
        v = float(_get(start, key))
        if not rng and around is not None:
            width = around * (hi - lo)
            lo, hi = max(lo, v - width), min(hi, v + width)
        if not lo <= v <= hi:
            raise TuneError(f"--params {item!r}: the starting value {v:g} (from the start file) is outside "
                            f"{lo:g} .. {hi:g}; widen the range so the start is trial 0")
        if any(p.key == key for p in out):
            raise TuneError(f"--params: {name!r} is given twice")
        out.append(Param(key, name, lo, hi, integer))
    return out


# ---------------------------------------------------------------- the targets (what a stage measures)
@dataclass(frozen=True)
class WalkStage:
    pattern_s: float   # seconds of each pattern's measuring window (after the bench's run-up)
    random_s: float    # seconds of walking under random commands (0: none)


def walk_stage_task(params_data: dict, needs: tuple[str, ...], stage: dict, seed: int,
                    max_falls: int | None = None, min_track: float | None = None) -> dict:
    """One stage of a walk trial (in a Ray worker): the bench's patterns and random commands for the
    metrics in `needs`, with the walk parameters `params_data`. The constraint is broken already, so
    the stage cuts short: the random walk once it fell more than `max_falls` times, the patterns once
    one tracked below `min_track` (the patterns not walked count as failed: tracking and speed 0).
    Returns the metrics and the wall time."""
    t0 = time.perf_counter()
    if str(BENCH_DIR) not in sys.path:
        sys.path.insert(0, str(BENCH_DIR))
    import bench_walk  # tests/bench: the walk bench's building blocks

    from runtime.motion.walk_params import WalkParams

    params = validate_data(WalkParams, params_data, "trial walk parameters")
    bench_walk.SETUP.update(robot="nao", params=params)
    lim = params.limits
    metrics: dict[str, float] = {}
    patterns = sorted({p for n in needs for p in PATTERNS_OF.get(n, ())}, key=list(PATTERNS).index)
    got: dict[str, dict] = {}
    track: dict[str, float] = {}
    for name in patterns:
        vel = PATTERNS[name](lim)
        if min_track is not None and track and min(track.values()) < min_track:
            got[name], track[name] = {"failed": "SKIPPED (track_min constraint broken already)"}, 0.0
            continue
        r = bench_walk.run_pattern(vel, stage["pattern_s"])
        got[name] = r
        track[name] = bench_walk.tracking(r.get("command", vel), r)
    for n, (pattern, key, absolute) in SPEED_OF.items():
        if pattern in got:
            r = got[pattern]
            metrics[n] = 0.0 if r.get("failed") else float(abs(r[key]) if absolute else r[key])
    if "track_min" in needs:
        metrics["track_min"] = min(track.values())
    if "odo_err_max" in needs:
        errs = [100.0 if r.get("failed") else r["odo_err_pct"] for r in got.values()]
        metrics["odo_err_max"] = max((e for e in errs if math.isfinite(e)), default=0.0)
    if patterns:
        metrics["falls_pattern"] = float(sum(1 for r in got.values() if r.get("failed")
                                             and not r["failed"].startswith("SKIPPED")))
    if {"falls_random", "stuck"} & set(needs) and stage["random_s"] > 0:
        rnd = bench_walk.run_random(stage["random_s"], seed, stop_after_falls=max_falls)
        metrics["falls_random"] = float(max(rnd["falls_truth"], rnd["falls_motion"]) + (1 if rnd["fault"] else 0))
        metrics["stuck"] = float(rnd["stuck"])
    return {"metrics": metrics, "wall_s": time.perf_counter() - t0, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "failed_patterns": {k: r["failed"] for k, r in got.items() if r.get("failed")}}


def behaviour_game_task(player_data: dict, opponent: str, seed: int, minutes: float, ready_s: float) -> dict:
    """One seeded game (in a Ray worker): blue plays with the trial's player parameters, red is
    `opponent` ("static", "ours" or "params:<path>"); one half of `minutes`, oracle percepts."""
    t0 = time.perf_counter()
    from runtime.behaviour.params import PlayerParams
    from sim.game import Game, TeamBehaviour

    player = validate_data(PlayerParams, player_data, "trial behaviour parameters")
    g = Game("game", seed=seed, opponent=opponent, halves=1, half_s=minutes * 60.0, ready_s=ready_s,
             half_time_s=1.0, perception="oracle", behaviour=TeamBehaviour(player=player, source="tune trial"))
    try:
        g.play()
        r = g.result()
    finally:
        g.close()
    ours, theirs = r["score"]["blue"], r["score"]["red"]
    teams = r["stats"]["teams"]
    metrics = {"win": 1.0 if ours > theirs else 0.0, "points": 1.0 if ours > theirs else 0.5 if ours == theirs else 0.0,
               "goals_for": float(ours), "goals_against": float(theirs),
               "shots": float(teams["blue"]["shots_on_goal"]), "falls": float(teams["blue"]["falls"]),
               "touches": float(teams["blue"]["touches"])}
    return {"metrics": metrics, "wall_s": time.perf_counter() - t0, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "faults": len(r["faults"])}


def behaviour_aggregate(games: list[dict]) -> dict[str, float]:
    """The behaviour metrics over the games played so far."""
    n = len(games)
    mean = lambda k: sum(g[k] for g in games) / n  # noqa: E731
    return {"points_rate": mean("points"), "win_rate": mean("win"), "goal_diff": mean("goals_for") - mean("goals_against"),
            "goals_for": mean("goals_for"), "goals_against": mean("goals_against"), "shots": mean("shots"),
            "falls": mean("falls"), "touches": mean("touches")}


# ---------------------------------------------------------------- settings of a study
@dataclass
class Settings:
    """Everything a study needs to run and to resume (kept in the Optuna study's user attributes)."""
    id: str
    target: str
    objective: str
    n_trials: int
    start: str                       # the start file (walk preset or player.toml), repo-relative if inside
    params: list[dict]               # Param as dicts
    seed: int = 0
    stages: list[dict] = field(default_factory=list)  # walk: WalkStage dicts
    games_per_trial: int = 3         # behaviour
    minutes: float = 1.0             # behaviour: one half of this
    ready_s: float = 10.0            # behaviour
    opponent: str = "static"         # behaviour
    preset: str = ""                 # name of the preset / folder to save
    presets_dir: str = ""            # where (default configs/walk or configs/behaviour)
    force: bool = False
    prune: bool = True
    prune_startup: int = 3           # finished trials before the pruner prunes
    created: str = ""
    argv: list[str] = field(default_factory=list)

    def space(self) -> list[Param]:
        return [Param(**p) for p in self.params]


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _rel(p: Path) -> str:
    p = Path(p).resolve()
    try:
        return str(p.relative_to(REPO))
    except ValueError:
        return str(p)


def _abs(s: str) -> Path:
    p = Path(s)
    return p if p.is_absolute() else REPO / p


def _model(target: str) -> type[BaseModel]:
    if target == "walk":
        from runtime.motion.walk_params import WalkParams
        return WalkParams
    from runtime.behaviour.params import PlayerParams
    return PlayerParams


def _load_start(target: str, start: str | Path | None) -> tuple[Path, dict]:
    if start is None:
        start = WALK_PRESETS / "default.toml" if target == "walk" else BEHAVIOUR_DIR / "player.toml"
    p = _abs(str(start))
    if p.is_dir() and target == "behaviour":
        p = p / "player.toml"
    if not p.exists():
        raise TuneError(f"--start {start}: no such file" + (" (a walk preset, e.g. configs/walk/default.toml)"
                        if target == "walk" else " (a player.toml, e.g. configs/behaviour/player.toml)"))
    try:
        return p, load_config(p, _model(target)).model_dump()
    except ConfigError as err:
        raise TuneError(f"--start: {err}") from None


def resume_command(target: str, sid: str, out: str | Path | None) -> str:
    """The command that continues a study: --out (absolute, so it works from any folder) unless the default."""
    import shlex

    cmd = f"touchline tune {target} --resume {sid}"
    if out is not None and Path(out).resolve() != DEFAULT_OUT.resolve():
        cmd += f" --out {shlex.quote(str(Path(out).resolve()))}"
    return cmd


def preset_path(target: str, name: str, presets_dir: str | Path | None) -> Path:
    if not NAME_RE.match(name or ""):
        raise TuneError(f"bad preset name {name!r}: use 1-64 letters, digits, '_' or '-' (no .toml, no folders)")
    folder = _abs(str(presets_dir)) if presets_dir else (WALK_PRESETS if target == "walk" else BEHAVIOUR_DIR)
    return folder / f"{name}.toml" if target == "walk" else folder / name / "player.toml"


# ---------------------------------------------------------------- the study
class TuneStudy:
    """An Optuna study in `<out>/<id>.db` with its settings; `run()` runs its remaining trials on Ray."""

    def __init__(self, settings: Settings, out: Path, log: Callable[[str], None] = print, sampler_seed: int | None = None):
        import optuna

        self.s = settings
        self.out = Path(out)
        self.log = log
        self.objective = parse_objective(settings.objective, settings.target)
        self.space = settings.space()
        self.model = _model(settings.target)
        self.start_path, self.start_data = _load_start(settings.target, settings.start)
        self.storage = f"sqlite:///{self.db_path}"
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        # a resumed study passes seed + trials so far: the same seed would repeat the random start-up trials
        self.sampler_seed = settings.seed if sampler_seed is None else sampler_seed
        sampler = optuna.samplers.TPESampler(seed=self.sampler_seed, constant_liar=True,
                                             n_startup_trials=max(4, min(10, settings.n_trials // 3)))
        pruner = (optuna.pruners.MedianPruner(n_startup_trials=settings.prune_startup, n_warmup_steps=0)
                  if settings.prune else optuna.pruners.NopPruner())
        self.study = optuna.create_study(study_name=settings.id, storage=self.storage, sampler=sampler,
                                         pruner=pruner, direction=self.objective.direction, load_if_exists=True)
        self.state = "running"
        self.preset: str | None = None
        self.report: str | None = None
        self.running: dict[int, dict] = {}  # trial number -> what the driver knows of it
        self._task = None  # the Ray remote function of a stage

    # ---- files
    @property
    def db_path(self) -> Path:
        return self.out / f"{self.s.id}.db"

    @property
    def json_path(self) -> Path:
        return self.out / f"{self.s.id}.study.json"

    @property
    def html_path(self) -> Path:
        return self.out / f"{self.s.id}.html"

    @classmethod
    def create(cls, *args, **kw) -> "TuneStudy":
        """A new study (TuneError for bad input, before anything is written or run)."""
        return cls.prepare(*args, **kw)()

    @classmethod
    def prepare(cls, target: str, objective: str, n_trials: int, *, start: str | Path | None = None,
               params: str | list[str] | None = None, name: str | None = None, out: str | Path | None = None,
               seed: int = 0, stages: list[WalkStage] | None = None, games_per_trial: int = 3,
               minutes: float = 1.0, ready_s: float = 10.0, opponent: str = "static", preset: str | None = None,
               presets_dir: str | Path | None = None, force: bool = False, prune: bool = True,
               prune_startup: int | None = None, argv: list[str] | None = None, around: float | None = None,
               log: Callable[[str], None] = print) -> Callable[[], "TuneStudy"]:
        """Check the input of a new study (TuneError) and write nothing: the function returned creates
        its files, called once Ray is connected (a bad --address leaves no study behind)."""
        if target not in TARGETS:
            raise TuneError(f"target must be walk or behaviour, got {target!r}")
        parse_objective(objective, target)
        if n_trials < 1:
            raise TuneError(f"--trials must be at least 1, got {n_trials}")
        start_path, start_data = _load_start(target, start)
        space = parse_space(params, _model(target), start_data, target, around)
        sid = name or f"{target}-{_dt.datetime.now(_dt.timezone.utc).strftime('%Y%m%d-%H%M%S')}"
        if not NAME_RE.match(sid):
            raise TuneError(f"--name {sid!r}: use 1-64 letters, digits, '_' or '-'")
        out = Path(out) if out else DEFAULT_OUT
        if (out / f"{sid}.db").exists():
            raise TuneError(f"study {sid!r} exists in {out} ({sid}.db): resume it with "
                            f"`{resume_command(target, sid, out)}`, or choose another --name")
        preset = preset or f"tuned-{sid}"
        dest = preset_path(target, preset, presets_dir)
        if dest.exists() and not force:
            raise TuneError(f"preset {_rel(dest)} exists: choose another --preset, or --force to replace it")
        if target == "walk":
            stages = stages or [WalkStage(3.0, 6.0), WalkStage(10.0, 30.0)]
            random_needed = {"falls_random", "stuck"} & set(parse_objective(objective, target).names)
            for k, st in enumerate(stages, 1):
                if st.pattern_s <= 0 or st.random_s < 0:
                    raise TuneError(f"stage {k}: pattern seconds must be > 0 and random seconds >= 0 "
                                    f"(got {st.pattern_s:g} and {st.random_s:g})")
                if random_needed and st.random_s <= 0:
                    raise TuneError(f"stage {k}: the objective uses {', '.join(sorted(random_needed))}, so every "
                                    f"stage needs random-command seconds (--random-s) above 0")
        else:
            if games_per_trial < 1:
                raise TuneError(f"--games-per-trial must be at least 1, got {games_per_trial}")
            if minutes * 60.0 < 10.0:  # the GameController's shortest half
                raise TuneError(f"--minutes must be at least 0.17 (a 10 s half), got {minutes:g}")
            from sim.game import parse_opponent
            try:
                parse_opponent(opponent)
            except (ValueError, ConfigError) as err:
                raise TuneError(f"--opponent: {err}") from None
        settings = Settings(
            id=sid, target=target, objective=objective, n_trials=n_trials, start=_rel(start_path),
            params=[asdict(p) for p in space], seed=seed, stages=[asdict(st) for st in (stages or [])],
            games_per_trial=games_per_trial, minutes=minutes, ready_s=ready_s, opponent=opponent, preset=preset,
            presets_dir=str(presets_dir or ""), force=force, prune=prune,
            prune_startup=prune_startup if prune_startup is not None else max(2, min(5, n_trials // 4)),
            created=_now(), argv=list(argv or sys.argv))

        def open_() -> "TuneStudy":
            out.mkdir(parents=True, exist_ok=True)
            study = cls(settings, out, log)
            study.study.set_user_attr("touchline", asdict(settings))
            # trial 0: the start file's values, so the search is measured against where it began
            study.study.enqueue_trial({p.name: _get(start_data, p.key) for p in space},
                                      user_attrs={"start": True})
            study.write_json()
            return study
        return open_

    @classmethod
    def resume(cls, *args, **kw) -> "TuneStudy":
        return cls.prepare_resume(*args, **kw)()

    @classmethod
    def prepare_resume(cls, sid: str, out: str | Path | None = None, n_trials: int | None = None,
                       target: str | None = None, log: Callable[[str], None] = print) -> Callable[[], "TuneStudy"]:
        """Check that the study can be resumed (TuneError); the function returned opens it."""
        import optuna

        out = Path(out) if out else DEFAULT_OUT
        db = out / f"{sid}.db"
        if not db.exists():
            known = sorted(p.stem for p in out.glob("*.db")) if out.exists() else []
            raise TuneError(f"--resume {sid}: no study {db} (studies in {out}: {', '.join(known) or 'none'})")
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        try:
            old = optuna.load_study(study_name=sid, storage=f"sqlite:///{db}")
            attrs, n_before = old.user_attrs, len(old.get_trials(deepcopy=False))
        except KeyError:
            raise TuneError(f"--resume {sid}: {db} holds no study named {sid!r}") from None
        settings = Settings(**attrs["touchline"])
        if target is not None and target != settings.target:
            raise TuneError(f"--resume {sid}: it is a {settings.target} study, not {target}")
        if n_trials is not None:
            if n_trials < 1:
                raise TuneError(f"--trials must be at least 1, got {n_trials}")
            settings.n_trials = n_trials
        return lambda: cls._reopen(settings, out, log, n_before)

    @classmethod
    def _reopen(cls, settings: Settings, out: Path, log: Callable[[str], None], n_before: int) -> "TuneStudy":
        import optuna

        study = cls(settings, out, log, sampler_seed=settings.seed + n_before)
        study.study.set_user_attr("touchline", asdict(settings))
        # trials that were running when the last run stopped: failed, and their parameters asked again
        for t in study.study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
            storage = study.study._storage  # a RUNNING trial's attributes can still be set
            storage.set_trial_user_attr(t._trial_id, "interrupted", True)
            storage.set_trial_user_attr(t._trial_id, "error", "interrupted: its parameters are asked again")
            study.study.tell(t.number, state=optuna.trial.TrialState.FAIL)
            attrs = {k: v for k, v in t.user_attrs.items() if k == "start"}
            study.study.enqueue_trial(t.params, user_attrs={**attrs, "resumed_from": t.number})
        return study

    # ---- one trial
    def _trial_data(self, trial) -> dict:
        """The full parameter set of a trial: the start file with the trial's values (validated)."""
        import copy

        data = copy.deepcopy(self.start_data)
        for p in self.space:
            if p.integer:
                v = trial.suggest_int(p.name, int(p.lo), int(p.hi))
            else:
                v = trial.suggest_float(p.name, p.lo, p.hi)
            _set(data, p.key, v)
        return validate_data(self.model, data, f"trial {trial.number}").model_dump()

    def _n_stages(self) -> int:
        return len(self.s.stages) if self.s.target == "walk" else self.s.games_per_trial

    def _submit(self, ray, info: dict):
        stage = info["stage"]
        if self._task is None:  # one CPU per stage; a crash fails the trial (no retry: the result is the same)
            self._task = ray.remote(num_cpus=1, max_retries=0)(
                walk_stage_task if self.s.target == "walk" else behaviour_game_task)
        fn = self._task
        if self.s.target == "walk":
            return fn.remote(info["data"], self.objective.names, self.s.stages[stage], self.s.seed + 1,
                             self.objective.max_falls(), self.objective.min_track())
        return fn.remote(info["data"], self.s.opponent, self.s.seed + 1 + stage, self.s.minutes, self.s.ready_s)

    def _finished(self) -> int:
        import optuna
        st = optuna.trial.TrialState
        return sum(1 for t in self.study.get_trials(deepcopy=False)
                   if t.state in (st.COMPLETE, st.PRUNED) or (t.state == st.FAIL and not t.user_attrs.get("interrupted")))

    def run(self, workers: int | None = None) -> dict:
        """Run the remaining trials on the Ray cluster this process is connected to (ray.init done:
        sim.batch.cluster.ray_session). Returns the study JSON."""
        import optuna
        import ray

        slots = int(workers or ray.cluster_resources().get("CPU", 1))
        pending: dict[Any, int] = {}  # object ref -> trial number
        asked = self._finished()
        self.state = "running"
        self.write_json()
        t_start = time.perf_counter()
        try:
            while asked < self.s.n_trials or pending:
                while asked < self.s.n_trials and len(pending) < slots:
                    trial = self.study.ask()
                    asked += 1
                    try:
                        data = self._trial_data(trial)
                    except ConfigError as err:
                        trial.set_user_attr("error", str(err).splitlines()[0])
                        self.study.tell(trial, state=optuna.trial.TrialState.FAIL)
                        self.log(f"trial {trial.number}: FAIL (parameters not valid: {str(err).splitlines()[0]})")
                        self.write_json()
                        continue
                    info = {"trial": trial, "data": data, "stage": 0, "wall_s": 0.0, "games": [], "metrics": {},
                            "t0": time.perf_counter()}
                    self.running[trial.number] = info
                    pending[self._submit(ray, info)] = trial.number
                    self.write_json()
                if not pending:
                    break
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    number = pending.pop(ref)
                    info = self.running[number]
                    nxt = self._stage_done(ray, info, ref)
                    if nxt is not None:
                        pending[nxt] = number
                    else:
                        del self.running[number]
                        self._report_safely()
                    self.write_json()
        except KeyboardInterrupt:
            self.state = "interrupted"
            for ref in pending:
                ray.cancel(ref, force=True)
            self._report_safely()  # what was finished so far
            self.write_json()
            self.log(f"interrupted: resume with `{resume_command(self.s.target, self.s.id, self.out)}`")
            raise
        self.state = "done"
        self.save_best()
        self.write_report()
        self.write_json()
        self.log(f"study {self.s.id}: {self._finished()} trials in {time.perf_counter() - t_start:.0f} s wall")
        return self.to_json()

    def _report_safely(self) -> None:
        """The HTML report so far (after every finished trial): a report that fails must not stop the study."""
        try:
            self.write_report()
        except Exception as err:  # noqa: BLE001
            self.log(f"report not written: {err}")

    def _stage_done(self, ray, info: dict, ref):
        """Record a finished stage: report, then the next stage's ref, or None when the trial is over."""
        import optuna

        trial, stage = info["trial"], info["stage"]
        try:
            r = ray.get(ref)
        except Exception as err:  # a crashed worker or task: the trial fails, the study goes on
            msg = task_error(err)
            trial.set_user_attr("error", msg)
            trial.set_user_attr("wall_s", round(info["wall_s"] + time.perf_counter() - info["t0"], 2))
            self.study.tell(trial, state=optuna.trial.TrialState.FAIL)
            self.log(f"trial {trial.number}: FAIL at stage {stage + 1}: {msg}")
            return None
        info["wall_s"] += r["wall_s"]
        if self.s.target == "walk":
            info["metrics"] = dict(r["metrics"])  # a later (longer) stage replaces the earlier measurement
        else:
            info["games"].append(r["metrics"])
            info["metrics"] = behaviour_aggregate(info["games"])
        value, feasible, violation = self.objective.evaluate(info["metrics"])
        trial.report(value, stage)
        trial.set_user_attr(f"stage{stage}_metrics", info["metrics"])
        trial.set_user_attr("stages", stage + 1)
        trial.set_user_attr("wall_s", round(info["wall_s"], 2))
        trial.set_user_attr("worker", r.get("worker"))
        last = stage + 1 >= self._n_stages()
        if not last and trial.should_prune():
            # what the pruner compared with: the finished trials' values at this stage
            trial.set_user_attr("pruned_at", stage)
            self.study.tell(trial, state=optuna.trial.TrialState.PRUNED)
            self.log(f"trial {trial.number}: pruned after stage {stage + 1} (value {value:.4g}) "
                     f"{self._fmt(info['metrics'])}")
            return None
        if last:
            trial.set_user_attr("metrics", info["metrics"])
            trial.set_user_attr("feasible", feasible)
            trial.set_user_attr("violation", violation)
            self.study.tell(trial, value)
            best = self.best()
            self.log(f"trial {trial.number}: {value:.4g}{'' if feasible else ' (infeasible)'} "
                     f"{self._fmt(info['metrics'])}  best {best['value']:.4g} (trial {best['number']})  "
                     f"[{info['wall_s']:.1f} s]")
            return None
        info["stage"] = stage + 1
        return self._submit(ray, info)

    @staticmethod
    def _fmt(metrics: dict) -> str:
        return " ".join(f"{k}={v:.3g}" for k, v in metrics.items())

    # ---- results
    def best(self) -> dict | None:
        import optuna

        done = [t for t in self.study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))]
        if not done:
            return None
        sign = 1.0 if self.objective.direction == "maximize" else -1.0
        t = max(done, key=lambda t: (sign * t.value, -t.number))
        return {"number": t.number, "value": t.value, "params": dict(t.params),
                "feasible": bool(t.user_attrs.get("feasible", True)), "metrics": t.user_attrs.get("metrics", {})}

    def trials_json(self) -> list[dict]:
        import optuna

        st = optuna.trial.TrialState
        names = {st.COMPLETE: "complete", st.PRUNED: "pruned", st.FAIL: "fail", st.RUNNING: "running",
                 st.WAITING: "running"}
        out = []
        for t in self.study.get_trials(deepcopy=False):
            if t.state == st.WAITING:
                continue  # enqueued, not started
            wall = t.user_attrs.get("wall_s")
            if wall is None and t.datetime_start is not None:
                end = t.datetime_complete or _dt.datetime.now()
                wall = round((end - t.datetime_start).total_seconds(), 2)
            stages = t.user_attrs.get("stages", 0)
            metrics = t.user_attrs.get("metrics") or (t.user_attrs.get(f"stage{stages - 1}_metrics") if stages else None)
            out.append({"number": t.number, "state": names.get(t.state, "fail"),
                        "value": t.value if t.state == st.COMPLETE else None,
                        "params": dict(t.params), "wall_s": wall,
                        # beyond the shared format: what the report and the panel may show
                        "intermediate": [t.intermediate_values[k] for k in sorted(t.intermediate_values)],
                        "metrics": metrics or {}, "feasible": t.user_attrs.get("feasible"),
                        "start": bool(t.user_attrs.get("start")), "error": t.user_attrs.get("error")})
        return out

    def to_json(self) -> dict:
        best = self.best()
        return {"format": FORMAT, "id": self.s.id, "target": self.s.target, "objective": self.s.objective,
                "direction": self.objective.direction, "created": self.s.created, "updated": _now(),
                "state": self.state, "n_trials": self.s.n_trials, "start_preset": self.s.start,
                "trials": self.trials_json(),
                "best": None if best is None else {"number": best["number"], "value": best["value"],
                                                   "params": best["params"]},
                "preset": self.preset, "report": self.report}

    def write_json(self) -> None:
        write_atomic(self.json_path, json.dumps(_finite(self.to_json()), indent=1, allow_nan=False, default=float)
                     + "\n", keep_backup=False)

    # ---- the best as a preset
    def save_best(self) -> Path | None:
        best = self.best()
        if best is None:
            self.log("no trial completed: no preset saved")
            return None
        if not best["feasible"]:
            self.log(f"no trial met the constraints of {self.s.objective!r}: no preset saved")
            return None
        if self.study.trials[best["number"]].user_attrs.get("start"):  # the start itself: nothing was tuned
            self.log(f"no trial beat the start preset (value {best['value']:.4g}); nothing saved")
            return None
        dest = preset_path(self.s.target, self.s.preset, self.s.presets_dir or None)
        if dest.exists() and not self.s.force:
            self.log(f"preset {_rel(dest)} exists (made since the study started?): not replaced; "
                     f"the best parameters are in {self.json_path.name}")
            return None
        import copy

        data = copy.deepcopy(self.start_data)
        for p in self.space:
            v = best["params"][p.name]
            _set(data, p.key, int(v) if p.integer else round(float(v), 6))
        params = validate_data(self.model, data, f"best trial {best['number']}")
        header = [f"Tuned by `touchline tune {self.s.target}` (sim/batch/tune.py), study {self.s.id}, on {_now()}.",
                  f"Objective {self.s.objective!r} ({self.objective.direction}): value {best['value']:.6g} at "
                  f"trial {best['number']} of {self._finished()}; start {self.s.start}.",
                  "Tuned: " + ", ".join(f"{p.name} = {_get(data, p.key):g}" for p in self.space) + ".",
                  "Schema, units and ranges: " + ("runtime/motion/walk_params.py." if self.s.target == "walk"
                                                  else "runtime/behaviour/params.py.")]
        if best["metrics"]:
            header.insert(2, "Metrics: " + ", ".join(f"{k} {v:.4g}" for k, v in best["metrics"].items()) + ".")
        text = toml_text(params.model_dump(), header)
        validate_data(self.model, __import__("tomllib").loads(text), str(dest))  # what is written loads
        write_atomic(dest, text, keep_backup=False)
        self.preset = _rel(dest)
        self.log(f"best (trial {best['number']}, {best['value']:.4g}) saved as {dest.resolve()}")
        return dest

    def write_report(self) -> None:
        from sim.batch.tune_report import report_html

        importances: dict[str, float] = {}
        note = ""
        import optuna

        complete = self.study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
        if len(complete) >= 2:
            import warnings

            try:
                with warnings.catch_warnings():  # "importances will be equal" on flat studies: the bars show it
                    warnings.simplefilter("ignore")
                    importances = optuna.importance.get_param_importances(self.study)
            except (RuntimeError, ValueError, ZeroDivisionError) as err:
                note = f"parameter importances not available: {err}"
        else:
            note = "parameter importances need at least 2 complete trials"
        html = report_html(self.to_json(), importances, note, self.objective, PENALTY)
        write_atomic(self.html_path, html, keep_backup=False)
        self.report = self.html_path.name


def _finite(x: Any) -> Any:
    """JSON has no NaN or infinity: such a number becomes null."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    return x


def task_error(err: BaseException) -> str:
    """One line for a failed Ray task: the worker's own exception (RayTaskError.cause), not Ray's wrapper."""
    cause = getattr(err, "cause", None) or err
    text = " ".join(str(cause).split())
    return f"{type(cause).__name__}: {text}"[:400] if text else type(cause).__name__


def toml_text(data: dict, header: list[str]) -> str:
    """A parameter file: `header` as comments, then the tables in the schema's order."""
    doc = tomlkit.document()
    for line in header:
        doc.add(tomlkit.comment(line))
    doc.add(tomlkit.nl())
    for key, value in data.items():
        doc.add(key, value)
    return tomlkit.dumps(doc)


def parse_stages(pattern_s: str, random_s: str) -> list[WalkStage]:
    """`--stage-s 3,10 --random-s 6,30`: one walk stage per comma-separated pair."""
    try:
        a = [float(x) for x in pattern_s.split(",")]
        b = [float(x) for x in random_s.split(",")]
    except ValueError:
        raise TuneError(f"--stage-s {pattern_s!r} / --random-s {random_s!r}: comma-separated seconds, "
                        f"one per stage (e.g. 3,10 and 6,30)") from None
    if len(a) != len(b):
        raise TuneError(f"--stage-s has {len(a)} stages and --random-s {len(b)}: give one value per stage to each")
    return [WalkStage(x, y) for x, y in zip(a, b)]
