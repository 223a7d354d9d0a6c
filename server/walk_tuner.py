"""The walk tuner's server side: presets on disk, and per-robot tuning state on the simulation thread.

Reads:  the robot's software (session.software[id]: Motion, Walk), ground truth from the World
        (torso pose and attitude), configs/walk/*.toml.
Writes: walk parameters (only through Walk.request_params, so they apply at the next step), the
        velocity command (Motion.request("walk") + set_velocity), presets (runtime.config.write_atomic,
        which keeps <file>.bak).

Everything that touches the world or the robot software runs on the simulation thread: the REST
handlers use `session.call`, and one tick listener per world (`Tuner._on_tick`) runs the scripted
drive patterns, counts steps and falls, and records plot samples. Plot samples are recorded only
for robots whose samples someone fetched in the last few seconds (HULKs' rule: debug data only
while someone looks); the rest of the listener is a few attribute reads per tuned robot.
"""
from __future__ import annotations

import collections
import math
import re
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from runtime.config import ConfigError, write_atomic
from runtime.motion.walk import Walk, pose_relative, wrap
from runtime.motion.walk_params import DEFAULT_WALK_CONFIG, GROUPS, GROUP_TITLES, WalkParams, field_index
from runtime.nao import JOINT_NAMES

PRESETS_DIR = DEFAULT_WALK_CONFIG.parent
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
SAMPLE_DEMAND_S = 3.0      # keep recording plot samples this long after the last fetch (wall time)
SAMPLE_HISTORY = 6000      # 60 s of 10 ms ticks
MARKER_HISTORY = 200
ACHIEVED_WINDOW_S = 2.0    # metrics: ground-truth speed over this window
PATTERNS = ("forward", "backward", "sideways", "turn", "random")
FALL_STATES = ("falling", "standup")

# one plot sample per tick: (name, unit); positions relative to the support foot, in its frame
SAMPLE_FIELDS = (
    ("t", "s"), ("comX", "m"), ("comY", "m"), ("zmpX", "m"), ("zmpY", "m"), ("supportX", "m"), ("supportY", "m"),
    ("zLeft", "m"), ("zRight", "m"), ("roll", "deg"), ("pitch", "deg"), ("gyroRoll", "deg/s"), ("gyroPitch", "deg/s"),
    ("cmdX", "m/s"), ("cmdY", "m/s"), ("cmdA", "deg/s"), ("stepX", "m/s"), ("stepY", "m/s"), ("stepA", "deg/s"),
    ("achX", "m/s"), ("achY", "m/s"), ("achA", "deg/s"), ("supportLeg", ""), ("phase", ""),
)


class PresetError(ValueError):
    """A bad preset name (422), a missing preset (404) or one that exists (409); `str()` is the message."""

    def __init__(self, message: str, status: int = 422):
        super().__init__(message)
        self.status = status


# ---------------------------------------------------------------- parameters as flat dicts
def flat(params: WalkParams) -> dict[str, Any]:
    """{"timing.tStep": 0.404, ...} in schema order."""
    data = params.model_dump()
    return {f"{g}.{k}": v for g in GROUPS for k, v in data[g].items()}


def nested(values: dict[str, Any]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {g: {} for g in GROUPS}
    for key, v in values.items():
        g, _, k = key.partition(".")
        out[g][k] = v
    return out


def tuner_schema() -> list[dict[str, Any]]:
    """One row per parameter with numeric bounds for sliders (walk_params.schema_for_tuner gives them as text)."""
    from runtime.config import unit_of

    rows = []
    for group in GROUPS:
        model = WalkParams.model_fields[group].annotation
        for name, f in model.model_fields.items():
            lo = next((m.ge for m in f.metadata if getattr(m, "ge", None) is not None), None)
            hi = next((m.le for m in f.metadata if getattr(m, "le", None) is not None), None)
            rows.append({"key": f"{group}.{name}", "name": name, "group": group, "group_title": GROUP_TITLES[group],
                         "type": "bool" if f.annotation is bool else "float", "unit": unit_of(f),
                         "min": lo, "max": hi, "description": f.description or ""})
    return rows


def same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


def diff(active: dict[str, Any], file: dict[str, Any]) -> list[dict[str, Any]]:
    return [{"key": k, "active": v, "file": file.get(k)} for k, v in active.items()
            if k not in file or not same(v, file[k])]


# ---------------------------------------------------------------- presets on disk
class Presets:
    """The walk parameter files of one folder, addressed by name only (never a path)."""

    def __init__(self, folder: Path = PRESETS_DIR):
        self.folder = Path(folder).resolve()

    def path(self, name: str) -> Path:
        if not isinstance(name, str) or not NAME_RE.match(name):
            raise PresetError(f"bad preset name {name!r}: use 1-64 letters, digits, '_' or '-' "
                              f"(a file in configs/walk/, without .toml)")
        p = (self.folder / f"{name}.toml").resolve()
        if p.parent != self.folder:  # belt and braces: the pattern already excludes separators
            raise PresetError(f"preset {name!r} is outside configs/walk/")
        return p

    def names(self) -> list[dict[str, Any]]:
        out = []
        for p in sorted(self.folder.glob("*.toml")):
            if NAME_RE.match(p.stem):
                out.append({"name": p.stem, "modified_s": p.stat().st_mtime,
                            "has_backup": p.with_name(p.name + ".bak").exists()})
        return out

    def load(self, name: str) -> WalkParams:
        from runtime.motion.walk_params import load_walk_params

        p = self.path(name)
        if not p.exists():
            raise PresetError(f"no preset {name!r} in configs/walk/; presets: "
                              f"{', '.join(x['name'] for x in self.names()) or '(none)'}", 404)
        return load_walk_params(p)  # ConfigError names the file, key and range

    def save(self, name: str, params: WalkParams, overwrite: bool, note: str = "") -> Path:
        """Write `params` as configs/walk/<name>.toml atomically (the previous file stays as .bak).
        Over an existing file, its comments and layout are kept and only the values change."""
        p = self.path(name)
        if p.exists() and not overwrite:
            raise PresetError(f"preset {name!r} exists; save over it, or choose another name", 409)
        values = params.model_dump()
        text = None
        if p.exists():
            text = _replace_values(p.read_text("utf-8"), values)
        if text is None:
            header = ("# Walk parameters (schema, units and ranges: runtime/motion/walk_params.py), "
                      "saved by the walk tuner" + (f" {note}" if note else "") + ".\n\n")
            text = header + tomli_w.dumps(values)
        write_atomic(p, text)
        return p


_LINE = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=\s*)([^#\n]*?)(\s*(#.*)?)$")
_SECTION = re.compile(r"^\s*\[([A-Za-z_][A-Za-z0-9_]*)\]\s*(#.*)?$")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v))


def _replace_values(text: str, values: dict[str, dict[str, Any]]) -> str | None:
    """`text` with each `key = value` replaced by values[section][key], comments kept; None if the
    result would not hold exactly `values` (an unusual layout: then the file is written afresh)."""
    section = None
    out = []
    for line in text.splitlines(keepends=True):
        body = line.rstrip("\n")
        m = _SECTION.match(body)
        if m:
            section = m.group(1)
        else:
            m = _LINE.match(body)
            if m and section in values and m.group(2) in values[section]:
                v = _toml_value(values[section][m.group(2)])
                line = f"{m.group(1)}{m.group(2)}{m.group(3)}{v}{m.group(5)}" + ("\n" if line.endswith("\n") else "")
        out.append(line)
    result = "".join(out)
    try:
        if tomllib.loads(result) != values:
            return None
    except tomllib.TOMLDecodeError:
        return None
    return result


# ---------------------------------------------------------------- per-robot state (simulation thread)
@dataclass
class Pattern:
    name: str
    t0_s: float
    seconds: float
    scale: float
    segments: list[tuple[float, tuple[float, float, float]]]  # (start offset s, velocity)
    current: int = -1


@dataclass
class RobotTuner:
    robot: str
    source: str = "default"                      # preset the active parameters came from
    file_values: dict[str, Any] = field(default_factory=dict)  # that file's values, as loaded
    ab: dict[str, Any] = field(default_factory=lambda: {"a": None, "b": None, "active": None})
    pattern: Pattern | None = None
    driving: bool = False                        # driven from the tuner (keeps the walk going)
    markers: collections.deque = field(default_factory=lambda: collections.deque(maxlen=MARKER_HISTORY))
    pending_label: str = ""
    samples: collections.deque = field(default_factory=lambda: collections.deque(maxlen=SAMPLE_HISTORY))
    sample_until_wall: float = 0.0
    walk_id: int = 0
    params_version: int = -1
    step_count: int = 0
    step_starts: collections.deque = field(default_factory=lambda: collections.deque(maxlen=11))
    poses: collections.deque = field(default_factory=lambda: collections.deque(maxlen=int(ACHIEVED_WINDOW_S * 100) + 1))
    last_tick: int = -1
    fall_count: int = 0
    falls: int = 0
    last_fall_s: float | None = None
    pattern_falls: int = 0
    path_m: float = 0.0                          # ground-truth path length since the baseline
    cycle_pose: Any = None
    cycle_step: int = -1
    base: dict[str, Any] | None = None           # odometry-drift baseline: truth and odometry at reset


class Tuner:
    """Tuning state of every robot of the session's current world; call its methods on the sim thread."""

    def __init__(self, session, presets_dir: Path = PRESETS_DIR):
        self.session = session
        self.presets = Presets(presets_dir)
        self.robots: dict[str, RobotTuner] = {}
        self._world = None

    # ---- bookkeeping
    def attach(self, world) -> None:
        if world is not self._world:  # a new scene: new robots, new software
            self._world = world
            self.robots.clear()
            world.tick_listeners.append(self._on_tick)

    def robot(self, world, rid: str) -> RobotTuner:
        self.attach(world)
        rt = self.robots.get(rid)
        if rt is None:
            rt = self.robots[rid] = RobotTuner(rid)
            default = self.presets.folder / "default.toml"
            sw = self.session.software[rid]
            rt.file_values = flat(self.presets.load("default")) if default.exists() else flat(sw.walk.p)
            self._rebase(world, rt)
        return rt

    def software(self, rid: str):
        return self.session.software[rid]

    @staticmethod
    def requested(walk: Walk) -> WalkParams:
        """The parameters in effect at the next step (a pending change, else the active set)."""
        return walk._pending if walk._pending is not None else walk.p

    def _rebase(self, world, rt: RobotTuner) -> None:
        walk = self.software(rt.robot).walk
        rt.base = {"truth": world.torso_pose(rt.robot), "odometry": walk.odometry.copy(), "t": world.time_s}
        rt.falls = 0
        rt.path_m = 0.0
        rt.cycle_pose = None
        rt.last_fall_s = None
        rt.step_starts.clear()
        rt.poses.clear()

    # ---- the tick listener
    def _on_tick(self, world) -> None:
        now_wall = time.monotonic()
        for rid, rt in self.robots.items():
            sw = self.session.software.get(rid)
            if sw is None:
                continue
            try:
                self._track(world, rt, sw, now_wall)
            except Exception as err:  # noqa: BLE001 - the tuner must never stop the simulation
                rt.pattern = None
                self.session.emit("error", f"walk tuner for {rid} stopped its pattern: {err}", robot=rid)

    def _track(self, world, rt: RobotTuner, sw, now_wall: float) -> None:
        walk, motion, t = sw.walk, sw.motion, world.time_s
        if id(walk) != rt.walk_id:  # new software (reset to standing, a fresh walk after a fall)
            rt.walk_id, rt.params_version, rt.step_count = id(walk), walk.params_version, walk.step_count
            rt.fall_count = motion.fall_count
        if world.tick < rt.last_tick:  # the simulation was reset
            self._rebase(world, rt)
        rt.last_tick = world.tick
        if walk.params_version != rt.params_version:
            rt.params_version = walk.params_version
            rt.markers.append({"t": t, "text": rt.pending_label or f"parameters v{walk.params_version}"})
            rt.pending_label = ""
        if walk.step_count != rt.step_count:
            rt.step_count = walk.step_count
            rt.step_starts.append(walk.t_step_start)
        if motion.fall_count != rt.fall_count:
            rt.falls += motion.fall_count - rt.fall_count
            rt.fall_count = motion.fall_count
            rt.last_fall_s = t
            rt.driving = False  # a fallen robot walks on by itself only in a pattern (as in the walk benchmark)
            if rt.pattern is not None:
                rt.pattern_falls += 1
        pose = world.torso_pose(rt.robot)
        if rt.cycle_pose is None or (walk.step_count % 2 == 0 and walk.step_count != rt.cycle_step):
            # path length over whole gait cycles (two steps), so the sideways sway does not count
            if rt.cycle_pose is not None:
                rt.path_m += float(np.hypot(*(pose[:2] - rt.cycle_pose[:2])))
            rt.cycle_pose, rt.cycle_step = pose, walk.step_count
        rt.poses.append((t, pose))
        if rt.pattern is not None:
            self._run_pattern(rt, sw, t)
        elif rt.driving and motion.state == "walk" and motion._stage == "" and not walk.active():
            walk.start()  # a stop left over from before (the walk was stopping when asked to walk again)
        if now_wall < rt.sample_until_wall:
            rt.samples.append((world.tick, self._sample(world, rt, walk, t, pose)))

    def _sample(self, world, rt: RobotTuner, walk: Walk, t: float, pose) -> tuple[float, ...]:
        support = walk.u_left if walk.support_leg == 0 else walk.u_right
        com = pose_relative((walk.u_torso[0], walk.u_torso[1], 0.0), support)
        zmp = pose_relative((walk.zmp_now[0], walk.zmp_now[1], 0.0), support)
        sup = pose_relative(walk.u_support, support)
        k = world.torso_ids[world.robot_ids.index(rt.robot)]
        r = world.data.xmat[k]
        roll, pitch = math.atan2(r[7], r[8]), math.asin(max(-1.0, min(1.0, -r[6])))
        ach = self._achieved(rt, 2 * walk.t_step)
        deg = 180.0 / math.pi
        return (t, com[0], com[1], zmp[0], zmp[1], sup[0], sup[1], walk.z_left, walk.z_right, roll * deg, pitch * deg,
                walk.gyro_foot[0] * deg, walk.gyro_foot[1] * deg,
                walk.vel_command[0], walk.vel_command[1], walk.vel_command[2] * deg,
                walk.vel_current[0], walk.vel_current[1], walk.vel_current[2] * deg,
                ach[0], ach[1], ach[2] * deg, float(walk.support_leg), walk.ph)

    @staticmethod
    def _achieved(rt: RobotTuner, window_s: float) -> np.ndarray:
        """Ground-truth velocity (robot frame at the window's start) over the last `window_s`
        (a whole gait cycle, so the sideways sway cancels)."""
        if len(rt.poses) < 2:
            return np.zeros(3)
        t1, p1 = rt.poses[-1]
        t0, p0 = rt.poses[0]
        for tt, pp in reversed(rt.poses):
            t0, p0 = tt, pp
            if t1 - tt >= window_s:
                break
        if t1 - t0 < 1e-6:
            return np.zeros(3)
        return pose_relative(p1, p0) / (t1 - t0)

    # ---- scripted drive patterns
    def start_pattern(self, world, rid: str, name: str, seconds: float, scale: float, seed: int) -> Pattern:
        if name not in PATTERNS:
            raise ValueError(f"unknown pattern {name!r}; patterns: {', '.join(PATTERNS)}")
        rt = self.robot(world, rid)
        lim = self.software(rid).walk.p.limits
        fx, bx, y, a = lim.velLimitXFwd * scale, lim.velLimitXBack * scale, lim.velLimitY * scale, lim.velLimitA * scale
        half = seconds / 2
        if name == "forward":
            segs = [(0.0, (fx, 0.0, 0.0))]
        elif name == "backward":
            segs = [(0.0, (bx, 0.0, 0.0))]
        elif name == "sideways":
            segs = [(0.0, (0.0, y, 0.0)), (half, (0.0, -y, 0.0))]
        elif name == "turn":
            segs = [(0.0, (0.0, 0.0, a)), (half, (0.0, 0.0, -a))]
        else:
            # the walk benchmark's random-command run: uniform within the limits, a new command every 2 s
            rng = np.random.default_rng(seed)
            segs = [(2.0 * i, (float(rng.uniform(bx, fx)), float(rng.uniform(-y, y)), float(rng.uniform(-a, a))))
                    for i in range(max(1, math.ceil(seconds / 2.0)))]
        rt.pattern = Pattern(name, world.time_s, seconds, scale, segs)
        rt.pattern_falls = 0
        self._run_pattern(rt, self.software(rid), world.time_s)
        return rt.pattern

    def _run_pattern(self, rt: RobotTuner, sw, t: float) -> None:
        pat = rt.pattern
        elapsed = t - pat.t0_s
        if elapsed >= pat.seconds:
            sw.motion.set_velocity(0.0, 0.0, 0.0)
            rt.pattern = None
            self.session.emit("info", f"{rt.robot}: pattern {pat.name} done ({rt.pattern_falls} falls)", robot=rt.robot)
            return
        i = max(k for k, (start, _) in enumerate(pat.segments) if start <= elapsed + 1e-9)
        if i != pat.current:
            pat.current = i
            sw.motion.set_velocity(*pat.segments[i][1])
        # after a fall and get-up the robot stands: walk on (once the stand motion is over)
        m = sw.motion
        if (m.state == "stance" and m._stage == "" and not m.player.playing) or (
                m.state == "walk" and m._stage == "" and not sw.walk.active()):
            self._walk_on(rt.robot)

    def _walk_on(self, rid: str) -> None:
        """Have the motion state machine walk. A walk interrupted by a fall still holds the step
        plan and timing of before the fall: it is replaced by a fresh one (same parameters, the
        odometry carried on), as the walk benchmark does after each fall."""
        sw = self.software(rid)
        m, walk = sw.motion, sw.walk
        if m.state in FALL_STATES:
            m.request("walk")  # waits until the get-up is over
        elif m.state == "walk":
            if m._stage == "" and not walk.active():
                walk.start()
        else:
            if walk.active() and m._stage != "stopping_walk":
                self.session.software.renew_walk(rid, self.requested(walk))
            m.request("walk")

    def pattern_status(self, rt: RobotTuner, t: float) -> dict[str, Any] | None:
        p = rt.pattern
        if p is None:
            return None
        return {"name": p.name, "elapsed_s": t - p.t0_s, "seconds": p.seconds, "falls": rt.pattern_falls,
                "command": list(p.segments[max(p.current, 0)][1])}

    # ---- driving, pushing, resetting
    def drive(self, world, rid: str, vel: tuple[float, float, float], keep_pattern: bool = False) -> list[float]:
        rt = self.robot(world, rid)
        if not keep_pattern:
            rt.pattern = None
        rt.driving = True
        self._walk_on(rid)
        sw = self.software(rid)
        sw.motion.set_velocity(*vel)
        return [float(v) for v in sw.walk.vel_command]

    def stop(self, world, rid: str) -> None:
        rt = self.robot(world, rid)
        rt.pattern = None
        rt.driving = False
        sw = self.software(rid)
        sw.motion.set_velocity(0.0, 0.0, 0.0)
        if sw.motion.state == "walk":
            sw.motion.request("stance")

    def push(self, world, rid: str, impulse_n_s: float, direction_deg: float) -> list[float]:
        """Push the torso: `direction_deg` relative to the robot's heading (0 from behind, i.e.
        towards its front; 90 towards its left)."""
        yaw = world.torso_pose(rid)[2] + math.radians(direction_deg)
        vec = [impulse_n_s * math.cos(yaw), impulse_n_s * math.sin(yaw), 0.0]
        world.push(rid, vec)
        return vec

    def reset_standing(self, world, rid: str, to_start: bool = False) -> None:
        """Stand the robot up in the walk's stance (here, or at its scene start), with fresh motion
        and walk software that keeps the tuned parameters (as after a scene load)."""
        rt = self.robot(world, rid)
        rt.pattern = None
        params = self.requested(self.software(rid).walk)
        q = Walk(world.robots[rid], params=params).stance_pose_rad()
        if to_start:
            p = next(p for p in world.placements if p.robot_id == rid)
            x, y, yaw_deg = p.pose
        else:
            x, y, yaw = world.torso_pose(rid)
            yaw_deg = math.degrees(yaw)
        world.place_robot(rid, float(x), float(y), float(yaw_deg),
                          joints_deg={n: math.degrees(q[i]) for i, n in enumerate(JOINT_NAMES) if not n.startswith("Head")})
        self.session.software.restart(rid, params)  # also revives software that had stopped on an error
        rt.driving = False
        self._rebase(world, rt)
        self.session.emit("info", f"{rid} reset to standing", robot=rid)

    # ---- parameters
    def request(self, world, rid: str, changes: dict[str, Any], label: str) -> tuple[bool, str]:
        rt = self.robot(world, rid)
        ok, message = self.software(rid).walk.request_params(changes)
        if ok:  # the plot marker is set when the change takes effect (the next step)
            rt.pending_label = f"{rt.pending_label}; {label}" if rt.pending_label else label
        return ok, message

    def load_preset(self, world, rid: str, name: str) -> str:
        params = self.presets.load(name)  # PresetError / ConfigError
        rt = self.robot(world, rid)
        ok, message = self.request(world, rid, flat(params), f"preset {name}")
        if not ok:  # cannot happen for a file that validated; kept as a guard
            raise ConfigError(message)
        rt.source = name
        rt.file_values = flat(params)
        return message

    def metrics(self, world, rid: str) -> dict[str, Any]:
        rt = self.robot(world, rid)
        sw = self.software(rid)
        walk, motion, t = sw.walk, sw.motion, world.time_s
        ach = self._achieved(rt, ACHIEVED_WINDOW_S)
        starts = list(rt.step_starts)
        period = float(np.mean(np.diff(starts))) if len(starts) >= 2 else None
        base = rt.base
        truth = pose_relative(world.torso_pose(rid), base["truth"])
        odo = pose_relative(walk.odometry, base["odometry"])
        dist = float(np.hypot(*truth[:2]))
        err = float(np.hypot(*(odo[:2] - truth[:2])))
        path = max(rt.path_m, dist)
        return {
            "time_s": t, "state": motion.state, "walking": walk.active(), "steps": walk.step_count,
            "command": [float(v) for v in walk.vel_command],
            "achieved": [float(v) for v in ach], "achieved_window_s": ACHIEVED_WINDOW_S,
            "speed_ratio_x": float(ach[0] / walk.vel_command[0]) if abs(walk.vel_command[0]) > 1e-3 else None,
            "falls": rt.falls, "since_last_fall_s": None if rt.last_fall_s is None else t - rt.last_fall_s,
            "fallen": motion.state in FALL_STATES or world.torso_upright(rid) < 0.5,
            "step_period_s": period, "step_period_planned_s": walk.t_step,
            "odometry": {"since_s": t - base["t"], "distance_m": dist, "path_m": path, "error_m": err,
                         "error_pct": 100.0 * err / path if path > 0.05 else None,  # of the path walked
                         "heading_error_deg": math.degrees(wrap(odo[2] - truth[2])),
                         "truth": [float(v) for v in truth], "odometry": [float(v) for v in odo]},
            "pattern": self.pattern_status(rt, t),
            "params": {"version": walk.params_version, "pending": walk._pending is not None,
                       "rejected": walk.params_rejected, "message": walk.params_message},
        }

    def reset_metrics(self, world, rid: str) -> None:
        self._rebase(world, self.robot(world, rid))

    def samples(self, world, rid: str, since_tick: int) -> dict[str, Any]:
        rt = self.robot(world, rid)
        rt.sample_until_wall = time.monotonic() + SAMPLE_DEMAND_S
        rows = [s for tick, s in rt.samples if tick > since_tick]
        last = rt.samples[-1][0] if rt.samples else since_tick
        restart = since_tick > world.tick  # the sim was reset or a scene loaded: start over
        if restart:
            rows = [s for _, s in rt.samples]
        cols = list(zip(*rows)) if rows else [() for _ in SAMPLE_FIELDS]
        return {"robot": rid, "tick": world.tick, "last_tick": last, "restart": restart,
                "fields": [{"name": n, "unit": u} for n, u in SAMPLE_FIELDS],
                "columns": {n: [round(v, 6) for v in c] for (n, _), c in zip(SAMPLE_FIELDS, cols)},
                "markers": list(rt.markers)}


def field_keys() -> set[str]:
    return {f"{g}.{n}" for n, (g, _) in field_index().items()}
