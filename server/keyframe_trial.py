"""A keyframe trial on a robot of the dashboard's world, played live (one tick at a time).

The editor's "test in physics": the robot's own software is taken off it, it is put in a start
state where it stands (standing, lying on its front or back, or left as it is), settles, and then
plays the motion with the runtime's `KeyframePlayer` while the session runs, so the 3D view shows
it live and pause/step work as usual; when the trial is done or stopped, the simulation is left
paused or playing as the trial found it (unless someone paused it meanwhile). When the motion and `hold_s` are over, the verdict is
computed the way `sim.motion_trial.play_trial` computes it. The world is snapshotted at the start
of play, so "run again" restores exactly that state and plays the (possibly edited) motion again:
the robot starts bit for bit the same (other robots' software state is not part of the snapshot).

Everything here runs on the simulation thread (session.call or a world tick listener).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from runtime.motion.keyframes import KeyframeMotion
from runtime.motion.player import KeyframePlayer
from sim.motion_trial import START_STATES, Verdict, judge
from sim.world import TICK_S, World

SETTLE_S = {"standing": 0.5, "front": 1.0, "back": 1.0, "current": 0.0}


@dataclass
class Trial:
    robot_id: str
    start: str
    motion: KeyframeMotion
    hold_s: float
    state: str = "settling"  # settling, playing, done, stopped
    run: int = 1
    snapshot: dict | None = None
    ticks_left: int = 0
    tilts: list[float] = field(default_factory=list)
    heights: list[float] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    verdict: Verdict | None = None
    t0: float = 0.0
    faults_before: int = 0

    def status(self) -> dict[str, Any]:
        total = self.motion.duration_s + self.hold_s
        elapsed = self.times[-1] if self.times else 0.0
        return {"robot": self.robot_id, "start": self.start, "motion": self.motion.name, "state": self.state,
                "run": self.run, "elapsed_s": round(elapsed, 3), "total_s": round(total, 3),
                "max_tilt_deg": round(max(self.tilts), 2) if self.tilts else 0.0,
                "can_rerun": self.snapshot is not None,
                "verdict": self.verdict.to_dict() if self.verdict else None}


def _tilt_deg(world: World, robot_id: str) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, world.torso_upright(robot_id)))))


class TrialRunner:
    """At most one trial per session; owns the robot while it runs and gives it back on stop()."""

    def __init__(self, session):
        self.session = session
        self.trial: Trial | None = None
        self._player: KeyframePlayer | None = None
        self._settle_ticks = 0
        self._world: World | None = None
        self._was_running: bool | None = None  # the session's play state before the trial set it playing

    # all methods below run on the simulation thread
    def start(self, world: World, robot_id: str, motion: KeyframeMotion, start: str, hold_s: float) -> dict:
        if start not in START_STATES:
            raise ValueError(f"start must be one of {', '.join(START_STATES)}, got {start!r}")
        if self.trial is not None and self.trial.robot_id != robot_id:
            self.stop(world)
        self._play(self.trial is not None and self.trial.state in ("settling", "playing"))
        self._take(world, robot_id)  # the robot's software would fight the motion
        self._world = world
        self._attach(world)
        self.trial = Trial(robot_id, start, motion, hold_s)
        if start != "current":
            # where the robot is now, so a trial does not teleport it into the others
            x, y, yaw = world.torso_pose(robot_id)
            posture = {"standing": "stand", "front": "front", "back": "back"}[start]
            world.place_robot(robot_id, x, y, math.degrees(yaw), posture=posture)
        self._settle_ticks = round(SETTLE_S[start] / TICK_S)
        if self._settle_ticks == 0:
            self._begin_play(world)
        self.session._publish_frame()
        self.session.emit("info", f"trial of {motion.name!r} on {robot_id} from {start}", robot=robot_id)
        return self.trial.status()

    def rerun(self, world: World, motion: KeyframeMotion | None) -> dict:
        t = self.trial
        if t is None or t.snapshot is None:
            raise LookupError("no trial to run again: start one first")
        self._play(t.state in ("settling", "playing"))
        world.restore(t.snapshot)
        self._take(world, t.robot_id)
        self._attach(world)
        self.trial = Trial(t.robot_id, t.start, motion or t.motion, t.hold_s, run=t.run + 1, snapshot=t.snapshot)
        self._settle_ticks = 0
        self._begin_play(world, take_snapshot=False)
        self.session._publish_frame()
        self.session.emit("info", f"trial of {self.trial.motion.name!r} on {t.robot_id}: run {self.trial.run} "
                                  f"from the same start", robot=t.robot_id)
        return self.trial.status()

    def stop(self, world: World) -> dict | None:
        """End the trial (if one runs) and give the robot back to its software."""
        t = self.trial
        if t is None:
            return None
        if t.state in ("settling", "playing"):
            t.state = "stopped"
        if self._player is not None:
            self._player.stop()
            self._player = None
        self._take(world, t.robot_id)
        software = self.session.software
        if software is not None and t.robot_id in software and self.session.world is world:
            software.give_back(t.robot_id)
        self._detach(world)
        self._restore_play()
        self.trial = None
        return t.status()

    def _play(self, running_trial: bool) -> None:
        """Play the session for the trial, remembering whether it played (a trial replacing a running
        one keeps what the first found)."""
        if not running_trial or self._was_running is None:
            self._was_running = bool(self.session.running)
        self.session.running = True

    def _restore_play(self) -> None:
        """The trial is over: pause again if it found the session paused (a pause meanwhile stays)."""
        if self._was_running is not None and self.session.running:
            self.session.running = self._was_running
        self._was_running = None

    def status(self) -> dict | None:
        t = self.trial
        if t is not None and self.session.world is not self._world and t.state in ("settling", "playing"):
            t.state = "stopped"  # the scene was loaded again: that world (and its robot) is gone
            self.trial, self._player = None, None
        return t.status() if t else None

    def _take(self, world: World, robot_id: str, controller=None) -> None:
        """The trial drives the robot (`controller`, or nothing: the servos hold their commands)."""
        software = self.session.software
        if software is not None and robot_id in software:
            software.take(robot_id, controller)
        else:
            world.controllers.pop(robot_id, None)
            if controller is not None:
                world.controllers[robot_id] = controller

    # ------------------------------------------------------------ per tick
    def _attach(self, world: World) -> None:
        if self._on_tick not in world.tick_listeners:
            world.tick_listeners.append(self._on_tick)

    def _detach(self, world: World) -> None:
        if self._on_tick in world.tick_listeners:
            world.tick_listeners.remove(self._on_tick)

    def _begin_play(self, world: World, take_snapshot: bool = True) -> None:
        t = self.trial
        robot = world.robots[t.robot_id]
        if t.start in ("front", "back"):
            # the limp body has settled: the servos take over where the joints are
            robot.set_joint_commands_rad(robot.joint_positions_rad())
        if take_snapshot:
            t.snapshot = world.snapshot()
        self._player = KeyframePlayer(robot)
        self._player.play(t.motion)
        self._take(world, t.robot_id, self._player.tick)
        t.state = "playing"
        t.t0 = world.time_s
        t.ticks_left = round((t.motion.duration_s + t.hold_s) / TICK_S)
        t.faults_before = len(world.faults)

    def _on_tick(self, world: World) -> None:
        t = self.trial
        if t is None or t.state not in ("settling", "playing"):
            return
        if t.state == "settling":
            self._settle_ticks -= 1
            if self._settle_ticks <= 0:
                self._begin_play(world)
            return
        t.tilts.append(_tilt_deg(world, t.robot_id))
        t.heights.append(world.torso_height(t.robot_id))
        t.times.append(world.time_s - t.t0)
        t.ticks_left -= 1
        if t.ticks_left <= 0:
            self._take(world, t.robot_id)  # the servos hold the last command
            faults = tuple(f"{f[1]}: {f[2]}" for f in world.faults[t.faults_before:])
            t.verdict = judge(t.motion, t.start, t.tilts, t.heights, t.times, faults)
            t.state = "done"
            self._restore_play()
            v = t.verdict
            self.session.emit("info" if v.upright_end and not v.fell else "warning",
                              f"trial of {t.motion.name!r} on {t.robot_id}: "
                              f"{'upright' if v.upright_end else 'down'} at the end, "
                              f"{'fell, ' if v.fell else ''}max tilt {v.max_tilt_deg:.0f}°", robot=t.robot_id)
