"""Walk metrics and plot samples of one robot, from ground truth.

Reads:  the World's ground truth (torso pose and attitude, tick, simulated time); the robot's Motion
        (state, fall count) and Walk (step count and start, parameter version, velocities, support
        foot and ZMP, odometry).
Writes: nothing outside this object: the counters and samples it keeps (achieved speed against the
        command, falls, step period, odometry drift against a baseline, plot samples and markers).

`Track.observe` runs from the tuner's tick listener on the simulation thread, every tick; plot
samples are recorded only while someone fetched them in the last few seconds (HULKs' rule: debug
data only while someone looks), so a tuned robot nobody watches costs a few attribute reads a tick.
"""
from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from runtime.motion.walk import Walk, pose_relative, wrap

SAMPLE_DEMAND_S = 3.0      # keep recording plot samples this long after the last fetch (wall time)
SAMPLE_HISTORY = 6000      # 60 s of 10 ms ticks
MARKER_HISTORY = 200
ACHIEVED_WINDOW_S = 2.0    # metrics: ground-truth speed over this window
FALL_STATES = ("falling", "standup")

# one plot sample per tick: (name, unit); positions relative to the support foot, in its frame
SAMPLE_FIELDS = (
    ("t", "s"), ("comX", "m"), ("comY", "m"), ("zmpX", "m"), ("zmpY", "m"), ("supportX", "m"), ("supportY", "m"),
    ("zLeft", "m"), ("zRight", "m"), ("roll", "deg"), ("pitch", "deg"), ("gyroRoll", "deg/s"), ("gyroPitch", "deg/s"),
    ("cmdX", "m/s"), ("cmdY", "m/s"), ("cmdA", "deg/s"), ("stepX", "m/s"), ("stepY", "m/s"), ("stepA", "deg/s"),
    ("achX", "m/s"), ("achY", "m/s"), ("achA", "deg/s"), ("supportLeg", ""), ("phase", ""),
)


@dataclass
class Track:
    """What the tuner measures of one robot, since a baseline (`rebase`)."""

    robot: str
    markers: collections.deque = field(default_factory=lambda: collections.deque(maxlen=MARKER_HISTORY))
    pending_label: str = ""                      # the next parameter marker's text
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
    path_m: float = 0.0                          # ground-truth path length since the baseline
    cycle_pose: Any = None
    cycle_step: int = -1
    base: dict[str, Any] | None = None           # odometry-drift baseline: truth and odometry at reset
    walked: bool = False                         # stepped since the odometry baseline
    fell_since_base: bool = False                # a fall moved the torso since the baseline (drift void)

    def rebase(self, world, walk: Walk) -> None:
        """Falls, path and odometry drift count from now."""
        self.falls = 0
        self.last_fall_s = None
        self.step_starts.clear()
        self.poses.clear()
        self.rebase_odometry(world, walk)

    def rebase_odometry(self, world, walk: Walk) -> None:
        """Odometry drift (and the path walked) count from now."""
        self.base = {"truth": world.torso_pose(self.robot), "odometry": walk.odometry.copy(), "t": world.time_s}
        self.path_m = 0.0
        self.cycle_pose = None
        self.walked = False
        self.fell_since_base = False

    def label(self, text: str) -> None:
        """Text of the plot marker set when the requested parameters take effect (the next step)."""
        self.pending_label = f"{self.pending_label}; {text}" if self.pending_label else text

    # ---- every tick
    def observe(self, world, sw) -> int:
        """Count steps, falls and path; returns the number of new falls."""
        walk, motion, t = sw.walk, sw.motion, world.time_s
        if id(walk) != self.walk_id:  # new software (reset to standing)
            self.walk_id, self.params_version, self.step_count = id(walk), walk.params_version, walk.step_count
            self.fall_count = motion.fall_count
            self.step_starts.clear()
            self.rebase_odometry(world, walk)
        if world.tick < self.last_tick:  # the simulation was reset
            self.rebase(world, walk)
        self.last_tick = world.tick
        if walk.params_version != self.params_version:
            self.params_version = walk.params_version
            self.markers.append({"t": t, "text": self.pending_label or f"parameters v{walk.params_version}"})
            self.pending_label = ""
        stepping = walk.active()
        if walk.step_count != self.step_count:
            if walk.step_count > self.step_count and stepping:
                self.step_starts.append(walk.t_step_start)
                self.walked = True
            else:  # a new step plan (a fall or another motion took the legs): periods start over
                self.step_starts.clear()
            self.step_count = walk.step_count
        if not stepping:  # a period spans steps of one walk, never a pause
            self.step_starts.clear()
        fell = motion.fall_count - self.fall_count
        if fell:
            self.falls += fell
            self.fall_count = motion.fall_count
            self.last_fall_s = t
            self.fell_since_base = True
        elif self.fell_since_base and stepping and motion.state == "walk":
            # walking again after a fall and get-up: the drift counts from this walk's start
            self.rebase_odometry(world, walk)
        pose = world.torso_pose(self.robot)
        if self.cycle_pose is None or (walk.step_count % 2 == 0 and walk.step_count != self.cycle_step):
            # path length over whole gait cycles (two steps), so the sideways sway does not count
            if self.cycle_pose is not None:
                self.path_m += float(np.hypot(*(pose[:2] - self.cycle_pose[:2])))
            self.cycle_pose, self.cycle_step = pose, walk.step_count
        self.poses.append((t, pose))
        return fell

    def record(self, world, walk: Walk, now_wall: float) -> None:
        """One plot sample, if someone fetched samples lately."""
        if now_wall < self.sample_until_wall:
            self.samples.append((world.tick, self._sample(world, walk)))

    def _sample(self, world, walk: Walk) -> tuple[float, ...]:
        t, pose = self.poses[-1]
        support = walk.u_left if walk.support_leg == 0 else walk.u_right
        com = pose_relative((walk.u_torso[0], walk.u_torso[1], 0.0), support)
        zmp = pose_relative((walk.zmp_now[0], walk.zmp_now[1], 0.0), support)
        sup = pose_relative(walk.u_support, support)
        k = world.torso_ids[world.robot_ids.index(self.robot)]
        r = world.data.xmat[k]
        roll, pitch = math.atan2(r[7], r[8]), math.asin(max(-1.0, min(1.0, -r[6])))
        ach = self.achieved(2 * walk.t_step)
        deg = 180.0 / math.pi
        return (t, com[0], com[1], zmp[0], zmp[1], sup[0], sup[1], walk.z_left, walk.z_right, roll * deg, pitch * deg,
                walk.gyro_foot[0] * deg, walk.gyro_foot[1] * deg,
                walk.vel_command[0], walk.vel_command[1], walk.vel_command[2] * deg,
                walk.vel_current[0], walk.vel_current[1], walk.vel_current[2] * deg,
                ach[0], ach[1], ach[2] * deg, float(walk.support_leg), walk.ph)

    def achieved(self, window_s: float) -> np.ndarray:
        """Ground-truth velocity (robot frame at the window's start) over the last `window_s`
        (a whole gait cycle, so the sideways sway cancels)."""
        if len(self.poses) < 2:
            return np.zeros(3)
        t1, p1 = self.poses[-1]
        t0, p0 = self.poses[0]
        for tt, pp in reversed(self.poses):
            t0, p0 = tt, pp
            if t1 - tt >= window_s:
                break
        if t1 - t0 < 1e-6:
            return np.zeros(3)
        return pose_relative(p1, p0) / (t1 - t0)

    # ---- on request
    def report(self, world, sw, pattern: dict[str, Any] | None) -> dict[str, Any]:
        """The metrics panel: speed from ground truth vs command, falls, step period, odometry drift."""
        walk, motion, t = sw.walk, sw.motion, world.time_s
        ach = self.achieved(ACHIEVED_WINDOW_S)
        fallen = motion.state in FALL_STATES or world.torso_upright(self.robot) < 0.5
        stepping = walk.active() and not fallen
        starts = list(self.step_starts)
        # the step period only of a walk stepping now ("—" while standing or fallen)
        period = float(np.mean(np.diff(starts))) if stepping and len(starts) >= 2 else None
        base = self.base
        truth = pose_relative(world.torso_pose(self.robot), base["truth"])
        odo = pose_relative(walk.odometry, base["odometry"])
        dist = float(np.hypot(*truth[:2]))
        err = float(np.hypot(*(odo[:2] - truth[:2])))
        path = max(self.path_m, dist)
        # drift means something only for a walk: not before the first step, not across a fall
        # (the torso moved, the odometry did not); after a get-up it counts from the next walk
        void = ("fallen since the baseline: counts again from the next walk" if fallen or self.fell_since_base
                else "no step since the baseline" if not self.walked else "")
        return {
            "time_s": t, "state": motion.state, "walking": walk.active(), "steps": walk.step_count,
            "command": [float(v) for v in walk.vel_command],
            "achieved": [float(v) for v in ach], "achieved_window_s": ACHIEVED_WINDOW_S,
            "speed_ratio_x": float(ach[0] / walk.vel_command[0]) if abs(walk.vel_command[0]) > 1e-3 else None,
            "falls": self.falls, "since_last_fall_s": None if self.last_fall_s is None else t - self.last_fall_s,
            "fallen": fallen,
            "step_period_s": period, "step_period_planned_s": walk.t_step,
            "odometry": {"since_s": t - base["t"], "distance_m": dist, "path_m": path,
                         "error_m": None if void else err,
                         "error_pct": 100.0 * err / path if path > 0.05 and not void else None,  # of the path walked
                         "heading_error_deg": None if void else math.degrees(wrap(odo[2] - truth[2])),
                         "void": void or None,
                         "truth": [float(v) for v in truth], "odometry": [float(v) for v in odo]},
            "pattern": pattern,
            "params": {"version": walk.params_version, "pending": walk._pending is not None,
                       "rejected": walk.params_rejected, "message": walk.params_message},
        }

    def plot(self, world, since_tick: int) -> dict[str, Any]:
        """Plot samples after `since_tick`, as columns; recording goes on for SAMPLE_DEMAND_S from now."""
        self.sample_until_wall = time.monotonic() + SAMPLE_DEMAND_S
        rows = [s for tick, s in self.samples if tick > since_tick]
        last = self.samples[-1][0] if self.samples else since_tick
        restart = since_tick > world.tick  # the sim was reset or a scene loaded: start over
        if restart:
            rows = [s for _, s in self.samples]
        cols = list(zip(*rows)) if rows else [() for _ in SAMPLE_FIELDS]
        return {"robot": self.robot, "tick": world.tick, "last_tick": last, "restart": restart,
                "fields": [{"name": n, "unit": u} for n, u in SAMPLE_FIELDS],
                "columns": {n: [round(v, 6) for v in c] for (n, _), c in zip(SAMPLE_FIELDS, cols)},
                "markers": list(self.markers)}
