"""The walk tuner's server side: the `Tuner` facade that server/routers/walk.py calls.

    params.py   parameters as flat {"group.name": value} dicts, slider rows    reads the schema
    presets.py  preset files on disk: names, load, save (tomlkit), diff        reads/writes configs/walk/
    metrics.py  metrics and plot samples of one robot, from ground truth       reads world and software
    driving.py  drive, stop, patterns, push, reset to standing                 writes motion requests, world

The Tuner owns the per-robot tuning state (`RobotTuner`: where the parameters came from, the A/B
pair, a `Track` of metrics and a `Driver`) and one tick listener per world.
Reads:  the robot's software (session.software[id]: Motion, Walk), the World, configs/walk/*.toml.
Writes: walk parameters (only through Walk.request_params, so they apply at the next step), and
        through its modules the velocity command, the world (push, reset) and presets.

Everything that touches the world or the robot software runs on the simulation thread: the REST
handlers use `session.call`, and the tick listener (`Tuner._on_tick`) runs the scripted drive
patterns, counts steps and falls, and records plot samples.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from runtime.config import ConfigError
from runtime.motion.walk import Walk
from runtime.motion.walk_params import WalkParams
from server.walk_tuner import driving
from server.walk_tuner.driving import PATTERNS, Driver, Pattern
from server.walk_tuner.metrics import Track
from server.walk_tuner.params import flat, requested, tuner_schema
from server.walk_tuner.presets import PRESETS_DIR, PresetError, Presets, diff, same

__all__ = ["PATTERNS", "PRESETS_DIR", "PresetError", "Presets", "RobotTuner", "Tuner", "diff", "flat", "same",
           "tuner_schema"]


@dataclass
class RobotTuner:
    robot: str
    source: str = "default"                      # preset the active parameters came from
    file_values: dict[str, Any] = field(default_factory=dict)  # that file's values, as loaded
    ab: dict[str, Any] = field(default_factory=lambda: {"a": None, "b": None, "active": None})
    track: Track = field(init=False)             # metrics and plot samples
    drive: Driver = field(init=False)            # a pattern running, a driven walk

    def __post_init__(self) -> None:
        self.track = Track(self.robot)
        self.drive = Driver(self.robot)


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
            rt.track.rebase(world, sw.walk)
        return rt

    def software(self, rid: str):
        return self.session.software[rid]

    @staticmethod
    def requested(walk: Walk) -> WalkParams:
        """The parameters in effect at the next step (a pending change, else the active set)."""
        return requested(walk)

    # ---- the tick listener
    def _on_tick(self, world) -> None:
        now_wall = time.monotonic()
        software = self.session.software
        for rid, rt in self.robots.items():
            sw = software.get(rid)
            if sw is None:
                continue
            try:
                if rt.track.observe(world, sw):
                    rt.drive.fell()
                done = rt.drive.tick(software, world.time_s)
                if done:
                    self.session.emit("info", done, robot=rid)
                rt.track.record(world, software[rid].walk, now_wall)
            except Exception as err:  # noqa: BLE001 - the tuner must never stop the simulation
                rt.drive.pattern = None
                self.session.emit("error", f"walk tuner for {rid} stopped its pattern: {err}", robot=rid)

    # ---- driving, pushing, resetting
    def drive(self, world, rid: str, vel: tuple[float, float, float], keep_pattern: bool = False) -> list[float]:
        return self.robot(world, rid).drive.drive(self.session.software, vel, keep_pattern)

    def stop(self, world, rid: str) -> None:
        self.robot(world, rid).drive.stop(self.session.software)

    def check_pattern(self, world, rid: str, name: str, seconds: float, scale: float, seed: int) -> dict | None:
        """None if the pattern's path is clear of the other robots, else a warning (driving.pattern_check)."""
        segments = driving.pattern_segments(name, seconds, scale, seed, self.software(rid).walk.p.limits)
        return driving.pattern_check(world, rid, segments, seconds)

    def start_pattern(self, world, rid: str, name: str, seconds: float, scale: float, seed: int) -> Pattern:
        rt = self.robot(world, rid)
        done = rt.drive.start_pattern(self.session.software, name, seconds, scale, seed, world.time_s)
        if done:
            self.session.emit("info", done, robot=rid)
        return rt.drive.pattern

    def pattern_status(self, rt: RobotTuner, t: float) -> dict[str, Any] | None:
        return rt.drive.status(t)

    def push(self, world, rid: str, impulse_n_s: float, direction_deg: float) -> list[float]:
        return driving.push(world, rid, impulse_n_s, direction_deg)

    def reset_standing(self, world, rid: str, to_start: bool = False, at: tuple | None = None) -> None:
        rt = self.robot(world, rid)
        rt.drive.reset_standing(world, self.session.software, to_start, at)
        rt.track.rebase(world, self.software(rid).walk)
        self.session.emit("info", f"{rid} reset to standing", robot=rid)

    # ---- parameters
    def request(self, world, rid: str, changes: dict[str, Any], label: str) -> tuple[bool, str]:
        """Ask for the values that differ from those in effect at the next step (a preset, "↺ all"
        or an A/B switch names only the parameters it changes)."""
        rt = self.robot(world, rid)
        walk = self.software(rid).walk
        current = flat(requested(walk))
        changes = {k: v for k, v in changes.items() if k not in current or current[k] != v}
        if not changes:
            return True, "no parameter changed (already these values)"
        ok, message = walk.request_params(changes)
        if ok:  # the plot marker is set when the change takes effect (the next step)
            rt.track.label(label)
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

    # ---- metrics and plot samples
    def metrics(self, world, rid: str) -> dict[str, Any]:
        rt = self.robot(world, rid)
        return rt.track.report(world, self.software(rid), rt.drive.status(world.time_s))

    def reset_metrics(self, world, rid: str) -> None:
        self.robot(world, rid).track.rebase(world, self.software(rid).walk)

    def samples(self, world, rid: str, since_tick: int) -> dict[str, Any]:
        return self.robot(world, rid).track.plot(world, since_tick)
