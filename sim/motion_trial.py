"""Motion trials: play a keyframe motion in physics from a start state and judge the result.

Used by the keyframe editor (its file functions are re-exported here for it), the kick
benchmark and the tests; the editor's live trial on the dashboard's world
(server/keyframe_trial.py) shares `judge`.

    v = play_trial("getup_front", start="front")        # a fresh single-robot world
    v.upright_end, v.time_to_upright_s, v.max_tilt_deg

A trial puts the robot at the field centre in a start state (`standing`, lying on the `front`,
on the `back`, or `current` = leave it as it is in the given world), lets it settle, plays the
motion with the runtime's `KeyframePlayer`, keeps going for `hold_s` and reports a `Verdict`.
With a fresh world everything is seeded, so the same call gives the same verdict, bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from runtime.motion.keyframes import (KeyframeError, KeyframeMotion, list_motions, load_motion,
                                      motion_from_dict, save_motion)
from runtime.motion.player import KeyframePlayer
from sim.world import TICK_S, World

START_STATES = ("standing", "front", "back", "current")
UPRIGHT_TILT_DEG = 20.0  # torso within this of vertical ...
UPRIGHT_HEIGHT_M = 0.25  # ... and its origin this high (standing: ~0.31 m) counts as upright
FELL_TILT_DEG = 50.0

__all__ = ["Verdict", "play_trial", "list_motions", "load_motion", "save_motion", "validate_motion",
           "START_STATES", "KeyframeError"]


@dataclass(frozen=True)
class Verdict:
    motion: str
    start: str
    upright_end: bool  # upright when the trial ended
    fell: bool  # once upright, it tilted past FELL_TILT_DEG again (or a standing start ended down)
    max_tilt_deg: float  # largest torso tilt while the motion played and held
    duration_s: float  # the motion's own duration
    time_to_upright_s: float | None  # from motion start until upright for good; None if never
    end_tilt_deg: float
    end_torso_height_m: float
    ball_travel_m: float | None = None  # only when a ball was placed
    ball_direction_deg: float | None = None  # direction of the ball's travel in the robot frame
    faults: tuple[str, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def judge(motion: KeyframeMotion, start: str, tilts: list[float], heights: list[float], times: list[float],
          faults: tuple[str, ...] = (), ball_travel_m: float | None = None,
          ball_direction_deg: float | None = None) -> Verdict:
    """The verdict of a trial from its per-tick torso tilt (deg), height (m) and time (s)."""
    tilts_a, heights_a = np.array(tilts), np.array(heights)
    upright = (tilts_a < UPRIGHT_TILT_DEG) & (heights_a > UPRIGHT_HEIGHT_M)
    upright_end = bool(upright[-1])
    time_to_upright = None
    if upright_end:
        down = np.nonzero(~upright)[0]
        time_to_upright = float(times[down[-1] + 1]) if down.size else float(times[0])
    if start == "standing":
        fell = bool(tilts_a.max() > FELL_TILT_DEG) or not upright_end
    else:
        ever = np.nonzero(upright)[0]
        fell = bool(ever.size and tilts_a[ever[0]:].max() > FELL_TILT_DEG)
    return Verdict(motion.name, start, upright_end, fell, float(tilts_a.max()), motion.duration_s,
                   time_to_upright, float(tilts_a[-1]), float(heights_a[-1]), ball_travel_m, ball_direction_deg,
                   faults)


def validate_motion(data: dict[str, Any], source: str = "<editor>") -> list[str]:
    """Every problem of a motion given as data (empty list: valid)."""
    try:
        motion_from_dict(data, source)
    except KeyframeError as err:
        return err.problems
    return []


def _as_motion(motion: str | dict | KeyframeMotion, keyframe_dir: str | Path | None) -> KeyframeMotion:
    if isinstance(motion, KeyframeMotion):
        return motion
    if isinstance(motion, dict):
        return motion_from_dict(motion)
    return load_motion(motion, keyframe_dir)


def _tilt_deg(world: World, robot_id: str) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, world.torso_upright(robot_id)))))


def place_start(world: World, robot_id: str, start: str, *, yaw_deg: float = 0.0,
                joints_deg: dict[str, float] | None = None, settle_s: float | None = None) -> None:
    """Put the robot at the field centre in a start state and let it settle."""
    if start not in START_STATES:
        raise ValueError(f"start must be one of {', '.join(START_STATES)}, got {start!r}")
    if start == "current":
        return
    posture = {"standing": "stand", "front": "front", "back": "back"}[start]
    world.place_robot(robot_id, 0.0, 0.0, yaw_deg, posture=posture, joints_deg=joints_deg)
    robot = world.robots[robot_id]
    if settle_s is None:
        settle_s = 0.5 if start == "standing" else 1.0
    world.step(round(settle_s / TICK_S))
    if start != "standing":
        # the limp body has settled: the servos take over where the joints are
        robot.set_joint_commands_rad(robot.joint_positions_rad())


def play_trial(motion: str | dict | KeyframeMotion, start: str = "standing", world: World | None = None,
               robot_id: str = "blue1", *, hold_s: float = 1.0, yaw_deg: float = 0.0,
               joints_deg: dict[str, float] | None = None, settle_s: float | None = None,
               ball_in_robot_m: tuple[float, float] | None = None, ball_wait_s: float = 6.0,
               keyframe_dir: str | Path | None = None) -> Verdict:
    """Play a motion (name, data or KeyframeMotion) from a start state and judge the result."""
    m = _as_motion(motion, keyframe_dir)
    own = world is None
    if own:
        world = World("single")
    try:
        world.move_ball(5.0, 3.0)  # out of the way unless the trial wants one
        place_start(world, robot_id, start, yaw_deg=yaw_deg, joints_deg=joints_deg, settle_s=settle_s)
        robot = world.robots[robot_id]
        x0, y0, yaw0 = world.torso_pose(robot_id)
        ball0 = None
        if ball_in_robot_m is not None:
            bx, by = ball_in_robot_m
            c, s = math.cos(yaw0), math.sin(yaw0)
            ball0 = np.array([x0 + c * bx - s * by, y0 + s * bx + c * by])
            world.move_ball(*ball0)
        player = KeyframePlayer(robot)
        faults_before = len(world.faults)
        player.play(m)
        world.controllers[robot_id] = player.tick
        t0 = world.time_s
        tilts, heights, times = [], [], []
        total_ticks = round((m.duration_s + hold_s) / TICK_S)
        for _ in range(total_ticks):
            world.step(1)
            tilts.append(_tilt_deg(world, robot_id))
            heights.append(world.torso_height(robot_id))
            times.append(world.time_s - t0)
        world.controllers.pop(robot_id, None)
        travel = direction = None
        if ball0 is not None:
            waited = 0.0
            while waited < ball_wait_s and np.linalg.norm(world.ball_velocity()[:2]) > 0.02:
                world.step(10)
                waited += 10 * TICK_S
            d = world.ball_position()[:2] - ball0
            travel = float(np.linalg.norm(d))
            direction = float(math.degrees(math.atan2(d[1], d[0]) - yaw0))
            direction = (direction + 180.0) % 360.0 - 180.0
        faults = tuple(f"{f[1]}: {f[2]}" for f in world.faults[faults_before:])
        return judge(m, start, tilts, heights, times, faults, travel, direction)
    finally:
        if own:
            world.close()
