"""Driving one robot from the walk tuner: a velocity command (the joystick), scripted velocity
patterns, stopping, pushes, and a reset to standing.

Reads:  the robot's software through sim.software.InstalledSoftware (Motion state and stage, the
        Walk's limits and parameters), the World's torso pose and the scene's start placements.
Writes: Motion requests (walk, stance) and velocity commands, Walk.start for a stop left over from
        before; on a push an impulse on the torso (World.push); on a reset the robot's pose and joints
        (World.place_robot) and fresh software with the tuned parameters (InstalledSoftware.restart).

Runs on the simulation thread: the REST handlers call in through `session.call`, and the tuner's
tick listener calls `Driver.tick` every tick to run a pattern or keep a driven robot walking.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from runtime.motion.walk import Walk
from runtime.nao import JOINT_NAMES
from server.walk_tuner.params import requested

PATTERNS = ("forward", "backward", "sideways", "turn", "random")
CLEARANCE_M = 0.45     # torsos closer than this: the robots touch (a NAO is ~0.3 m across the arms)
PATH_DT_S = 0.1


@dataclass
class Pattern:
    name: str
    t0_s: float
    seconds: float
    scale: float
    segments: list[tuple[float, tuple[float, float, float]]]  # (start offset s, velocity)
    current: int = -1


def pattern_segments(name: str, seconds: float, scale: float, seed: int, limits) -> list[tuple[float, tuple]]:
    """The velocity commands of a pattern: (start offset s, (vx, vy, va)), a fraction `scale` of the limits."""
    if name not in PATTERNS:
        raise ValueError(f"unknown pattern {name!r}; patterns: {', '.join(PATTERNS)}")
    lim = limits
    fx, bx, y, a = lim.velLimitXFwd * scale, lim.velLimitXBack * scale, lim.velLimitY * scale, lim.velLimitA * scale
    half = seconds / 2
    if name == "forward":
        return [(0.0, (fx, 0.0, 0.0))]
    if name == "backward":
        return [(0.0, (bx, 0.0, 0.0))]
    if name == "sideways":
        return [(0.0, (0.0, y, 0.0)), (half, (0.0, -y, 0.0))]
    if name == "turn":
        return [(0.0, (0.0, 0.0, a)), (half, (0.0, 0.0, -a))]
    # the walk benchmark's random-command run: uniform within the limits, a new command every 2 s
    rng = np.random.default_rng(seed)
    return [(2.0 * i, (float(rng.uniform(bx, fx)), float(rng.uniform(-y, y)), float(rng.uniform(-a, a))))
            for i in range(max(1, math.ceil(seconds / 2.0)))]


def pattern_path(pose, segments, seconds: float, dt: float = PATH_DT_S) -> list[tuple[float, float, float, float]]:
    """Where a pattern would take the robot from `pose` (x, y, yaw) if it walked its commands
    exactly (robot-frame velocities): (t, x, y, yaw) every `dt`."""
    x, y, a = (float(v) for v in pose)
    path = [(0.0, x, y, a)]
    t = 0.0
    while t < seconds - 1e-9:
        vx, vy, va = next(v for start, v in reversed(segments) if start <= t + 1e-9)
        x += (vx * math.cos(a) - vy * math.sin(a)) * dt
        y += (vx * math.sin(a) + vy * math.cos(a)) * dt
        a += va * dt
        t += dt
        path.append((t, x, y, a))
    return path


def first_contact(path, others: dict[str, tuple[float, float]]) -> tuple[str, float, float, float] | None:
    """The first robot the path comes within CLEARANCE_M of, getting closer: (robot, t, x, y)."""
    x0, y0 = path[0][1], path[0][2]
    start = {o: math.hypot(x0 - p[0], y0 - p[1]) for o, p in others.items()}
    for t, x, y, _ in path:
        for o, p in others.items():
            d = math.hypot(x - p[0], y - p[1])
            if d < CLEARANCE_M and d < start[o] - 0.05:  # one standing close already may walk away
                return o, t, x, y
    return None


def pattern_check(world, rid: str, segments, seconds: float) -> dict[str, Any] | None:
    """None if the pattern's path is clear of the other robots; else what it would walk into and,
    if there is one, the nearest start with the robot's heading from which the path is clear and
    stays on the carpet (`free_pose`: x, y, yaw_deg)."""
    others = {o: tuple(world.torso_pose(o)[:2]) for o in world.robot_ids if o != rid}
    pose = world.torso_pose(rid)
    hit = first_contact(pattern_path(pose, segments, seconds), others)
    if hit is None:
        return None
    f = world.field.field
    half_x, half_y = f.length_m / 2 + f.border_m - 0.3, f.width_m / 2 + f.border_m - 0.3
    x0, y0, yaw = (float(v) for v in pose)
    free = None
    for r in np.arange(0.5, 6.01, 0.25):  # rings around the robot, nearest first
        for k in range(int(2 * math.pi * r / 0.25)):
            b = 2 * math.pi * k / int(2 * math.pi * r / 0.25)
            x, y = x0 + r * math.cos(b), y0 + r * math.sin(b)
            if any(math.hypot(x - p[0], y - p[1]) < CLEARANCE_M for p in others.values()):
                continue
            path = pattern_path((x, y, yaw), segments, seconds)
            if all(abs(px) < half_x and abs(py) < half_y for _, px, py, _ in path) and first_contact(path, others) is None:
                free = [round(x, 2), round(y, 2), round(math.degrees(yaw), 1)]
                break
        if free:
            break
    other, t, x, y = hit
    return {"message": f"the pattern would walk {rid} into {other} after about {t:.1f} s (near x={x:.2f}, y={y:.2f} m)",
            "robot": other, "after_s": round(t, 1), "free_pose": free}


def walk_on(sw) -> None:
    """Have the robot's motion state machine walk: after a get-up, from standing, or on from a stop
    (Motion: a walk request while walking drops a queued stance and cancels the walk's stop).
    Motion resets the walk's step plan when a fall or another motion takes the legs, so a later
    walk starts afresh."""
    sw.motion.request("walk")


@dataclass
class Driver:
    """How the tuner drives one robot: a pattern running, or a driven walk kept going."""

    robot: str
    pattern: Pattern | None = None
    driving: bool = False                        # driven from the tuner (keeps the walk going)
    pattern_falls: int = 0

    def drive(self, software, vel: tuple[float, float, float], keep_pattern: bool = False) -> list[float]:
        """Walk with this velocity command (clamped to the walk's limits); returns the command."""
        if not keep_pattern:
            self.pattern = None
        self.driving = True
        sw = software[self.robot]
        walk_on(sw)
        sw.motion.set_velocity(*vel)
        return [float(v) for v in sw.walk.vel_command]

    def stop(self, software) -> None:
        self.pattern = None
        self.driving = False
        sw = software[self.robot]
        sw.motion.set_velocity(0.0, 0.0, 0.0)
        if sw.motion.state == "walk":
            sw.motion.request("stance")

    def start_pattern(self, software, name: str, seconds: float, scale: float, seed: int, t: float) -> str | None:
        """Run a pattern from simulated time `t`; returns `tick`'s message if it is over at once."""
        segments = pattern_segments(name, seconds, scale, seed, software[self.robot].walk.p.limits)
        self.pattern = Pattern(name, t, seconds, scale, segments)
        self.pattern_falls = 0
        return self.tick(software, t)

    def status(self, t: float) -> dict[str, Any] | None:
        p = self.pattern
        if p is None:
            return None
        return {"name": p.name, "elapsed_s": t - p.t0_s, "seconds": p.seconds, "falls": self.pattern_falls,
                "command": list(p.segments[max(p.current, 0)][1])}

    def fell(self) -> None:
        """The robot fell: a fallen robot walks on by itself only in a pattern (as in the walk benchmark)."""
        self.driving = False
        if self.pattern is not None:
            self.pattern_falls += 1

    def tick(self, software, t: float) -> str | None:
        """Every tick: the pattern's command, or keep a driven walk going; a message when a pattern ends."""
        sw = software[self.robot]
        if self.pattern is not None:
            return self._run_pattern(sw, t)
        return None

    def _run_pattern(self, sw, t: float) -> str | None:
        pat = self.pattern
        elapsed = t - pat.t0_s
        if elapsed >= pat.seconds:
            sw.motion.set_velocity(0.0, 0.0, 0.0)
            self.pattern = None
            return f"{self.robot}: pattern {pat.name} done ({self.pattern_falls} falls)"
        i = max(k for k, (start, _) in enumerate(pat.segments) if start <= elapsed + 1e-9)
        if i != pat.current:
            pat.current = i
            sw.motion.set_velocity(*pat.segments[i][1])
        # after a fall and get-up the robot stands: walk on (once the stand motion is over) at the
        # pattern's command again (the fall reset the walk, its velocity command with it)
        m = sw.motion
        if (m.state == "stance" and m._stage == "" and not m.player.playing) or (
                m.state == "walk" and m._stage == "" and not sw.walk.active()):
            walk_on(sw)
            m.set_velocity(*pat.segments[i][1])
        return None

    def reset_standing(self, world, software, to_start: bool = False, at: tuple | None = None) -> None:
        """Stand the robot up in the walk's stance (here, at its scene start, or `at` (x, y, yaw_deg)),
        with fresh motion and walk software that keeps the tuned parameters (as after a scene load)."""
        rid = self.robot
        self.pattern = None
        params = requested(software[rid].walk)
        q = Walk(world.robots[rid], params=params).stance_pose_rad()
        if at is not None:
            x, y, yaw_deg = at
        elif to_start:
            p = next(p for p in world.placements if p.robot_id == rid)
            x, y, yaw_deg = p.pose
        else:
            x, y, yaw = world.torso_pose(rid)
            yaw_deg = math.degrees(yaw)
        world.place_robot(rid, float(x), float(y), float(yaw_deg),
                          joints_deg={n: math.degrees(q[i]) for i, n in enumerate(JOINT_NAMES) if not n.startswith("Head")})
        software.restart(rid, params)  # also revives software that had stopped on an error
        self.driving = False


def push(world, rid: str, impulse_n_s: float, direction_deg: float) -> list[float]:
    """Push the torso: `direction_deg` relative to the robot's heading (0 from behind, i.e.
    towards its front; 90 towards its left). Returns the impulse vector (N·s, world frame)."""
    yaw = world.torso_pose(rid)[2] + math.radians(direction_deg)
    vec = [impulse_n_s * math.cos(yaw), impulse_n_s * math.sin(yaw), 0.0]
    world.push(rid, vec)
    return vec
