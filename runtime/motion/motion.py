"""The motion state machine (UPenn `Motion.lua`): who owns the joints, and what happens on a fall.

States:
  relax    stiffness 0 everywhere
  sit      plays the sit motion, then holds it
  stance   plays the stand motion (from sitting or anywhere upright) and holds the walk-ready
           posture; with a walk, blends into the walk's own stance pose. Coming from sit or a
           get-up, fall detection starts once the stand motion is over (a squat is tilted)
  walk     the walk engine owns the joints (`walk.update()` every tick); without a walk engine
           the robot simply holds the stance
  kick     a standing keyframe kick (stops the walk first); then back to walk or stance
  dive     the goalie's block left/right; then stance
  play     any keyframe motion by name (the dashboard, the editor); holds its last frame
  falling  a fall was detected: stiffness 0 for at least `falling_timeout_s`, until still
  standup  the front or back get-up chosen from the IMU; checks it is upright afterwards and
           tries again otherwise (at most `max_tries`, then relax)

Behaviour and the dashboard call `request(state, ...)` (or `event(name)`, FSM style); requests
made while a kick, dive, fall or get-up is running wait until it is over (`relax` acts at once).
`walk` while walking acts at once: it drops a queued request and a stopping walk walks on.
`walk_kick(kind)` kicks from the walk without stopping.

Reads:  Body (time, joints, IMU), `mcm.motion.fall_check` (behaviour may clear it).
Writes: Body joint commands and stiffness; `mcm.motion` (state, keyframe progress, fall flags);
        `gcm.fsm.motion_state` if that table is on the blackboard.
Params: configs/motion/motion.toml (`MotionParams`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from runtime.config import Strict, load_config
from runtime.motion import fall
from runtime.motion.keyframes import Frame, KeyframeMotion, load_motion
from runtime.motion.player import KeyframePlayer
from runtime.motion.walk_interface import WalkEngine
from runtime.nao import JOINT_NAMES
from runtime.ports import Body

PROJECT_ROOT = Path(__file__).resolve().parent.parent.parent
DEFAULT_MOTION_CONFIG = PROJECT_ROOT / "configs" / "motion" / "motion.toml"

STATES = ("relax", "sit", "stance", "walk", "kick", "dive", "play", "falling", "standup")
BUSY_STATES = ("kick", "dive", "falling", "standup")
FALL_CHECK_STATES = ("stance", "walk", "kick", "dive")
KICKS = ("front_left", "front_right", "side_left", "side_right")
DIVES = ("left", "right")


def _f(lo, hi, unit, desc):
    return Field(..., ge=lo, le=hi, description=desc, json_schema_extra={"unit": unit})


class FallParams(Strict):
    fall_angle_deg: float = _f(5.0, 89.0, "deg", "tilt beyond which the robot counts as falling")
    body_tilt_deg: float = _f(-30.0, 30.0, "deg", "torso pitch of the stance")
    falling_timeout_s: float = _f(0.0, 5.0, "s", "minimum limp time after a fall")
    settle_rate_rad_s: float = _f(0.0, 10.0, "rad/s", "turn rate below which the fallen robot is still")
    settle_max_s: float = _f(0.0, 10.0, "s", "maximum limp time after a fall")


class StandupParams(Strict):
    upright_angle_deg: float = _f(5.0, 89.0, "deg", "|roll|, |pitch| below this count as upright")
    settle_s: float = _f(0.0, 5.0, "s", "wait after the last frame before checking")
    max_tries: int = _f(1, 100, "", "get-up attempts before giving up")


class MotionNames(Strict):
    stand: str = Field(..., description="stand-up-to-stance motion")
    sit: str = Field(..., description="sit-down motion")
    getup_front: str = Field(..., description="get-up when lying on the front")
    getup_back: str = Field(..., description="get-up when lying on the back")
    kick_front_left: str = Field(..., description="standing forward kick with the left foot")
    kick_front_right: str = Field(..., description="standing forward kick with the right foot")
    kick_side_left: str = Field(..., description="side kick with the left foot (ball goes left)")
    kick_side_right: str = Field(..., description="side kick with the right foot (ball goes right)")
    dive_left: str = Field(..., description="goalie block to the left")
    dive_right: str = Field(..., description="goalie block to the right")


class StanceParams(Strict):
    walk_blend_s: float = _f(0.0, 5.0, "s", "blend from the stand posture to the walk's stance pose")


class MotionParams(Strict):
    initial_state: Literal["relax", "sit", "stance"] = Field(..., description="state on the first tick")
    fall: FallParams
    standup: StandupParams
    motions: MotionNames
    stance: StanceParams


def load_motion_params(path: str | Path = DEFAULT_MOTION_CONFIG) -> MotionParams:
    return load_config(path, MotionParams)


# Blackboard tables: behaviour may clear mcm.motion.fall_check; the rest is written here
READS = ("mcm.motion",)
WRITES = ("mcm.motion", "gcm.fsm")

class Motion:
    """The robot's motion module; `tick()` once per 10 ms after behaviour."""

    def __init__(self, body: Body, blackboard=None, walk: WalkEngine | None = None,
                 params: MotionParams | None = None, keyframe_dir: str | Path | None = None):
        self.body = body
        self.walk = walk
        self.params = params or load_motion_params()
        self.keyframe_dir = keyframe_dir
        self.player = KeyframePlayer(body)
        self._motions: dict[str, KeyframeMotion] = {}
        self.state = ""
        self.state_t0 = 0.0
        self._pending: tuple[str, dict] | None = (self.params.initial_state, {})
        self._last_request = ""
        self._arg: dict = {}
        self._return_to = "stance"
        self._stage = ""
        self._stage_t0 = 0.0
        self._stance_from = ""
        self.is_fallen = False
        self.fall_count = 0
        self.standup_tries = 0
        self.standup_count = 0
        self.last_getup = ""
        self.history: list[tuple[float, str]] = []  # (time, state) of every transition
        self._hold_q: np.ndarray | None = None
        self.table = None
        self.fsm_table = None
        if blackboard is not None:
            if "mcm.motion" not in blackboard:
                blackboard.create("mcm.motion")
            self.table = blackboard["mcm.motion"]
            self.table.write(fall_check=1.0, fall_angle=math.radians(self.params.fall.fall_angle_deg))
            if "gcm.fsm" in blackboard:
                self.fsm_table = blackboard["gcm.fsm"]
        self._fall_check_local = True
        # read every keyframe file now, not in the 100 Hz loop (and fail early on a bad file)
        for name in self.params.motions.model_dump().values():
            self._motion(name)

    # ------------------------------------------------------------------ requests
    def request(self, state: str, **arg) -> None:
        """Ask for a state: relax, sit, stance, walk, kick (kind=front_left...), dive (side=left),
        play (motion=name or KeyframeMotion), standup. Bad names raise ValueError at once."""
        if state not in STATES or state == "falling":
            raise ValueError(f"unknown motion request {state!r}; use one of "
                             f"{', '.join(s for s in STATES if s != 'falling')}")
        if state == "kick" and arg.get("kind", "front_left") not in KICKS:
            raise ValueError(f"unknown kick {arg.get('kind')!r}; kicks are {', '.join(KICKS)}")
        if state == "dive" and arg.get("side", "left") not in DIVES:
            raise ValueError(f"unknown dive side {arg.get('side')!r}; use left or right")
        if state == "play":
            m = arg.get("motion")
            arg = {"motion": m if isinstance(m, KeyframeMotion) else self._motion(str(m))}
        self._last_request = state
        if state == "walk" and self.state == "walk" and self._stage != "to_stance":
            # already walking: the latest request wins over a queued one (e.g. the stance of a
            # stop), and a walk that is stopping or stopped walks on without leaving the state
            self._pending = None
            if self.walk is not None:
                self.walk.start()
            return
        self._pending = (state, arg)

    def event(self, name: str) -> None:
        """FSM-style events: 'sit', 'stance' (or 'stand'), 'walk', 'relax', 'standup',
        'kick_front_left' ..., 'dive_left', 'dive_right', 'play:<motion>'."""
        if name == "stand":
            name = "stance"
        if name.startswith("kick_"):
            self.request("kick", kind=name[5:])
        elif name.startswith("dive_"):
            self.request("dive", side=name[5:])
        elif name.startswith("play:"):
            self.request("play", motion=name[5:])
        else:
            self.request(name)

    def set_velocity(self, vx_m_s: float, vy_m_s: float, va_rad_s: float) -> None:
        if self.walk is not None:
            self.walk.set_velocity(vx_m_s, vy_m_s, va_rad_s)

    def stop_walking(self) -> None:
        """UPenn's walk.stop(): the walk finishes with the feet together and stands, still owning the
        joints (no stand keyframe, unlike request("stance")); the next walk request or
        `start_walking()` steps on at once."""
        if self.walk is not None and self.state == "walk":
            self.walk.stop()

    def start_walking(self) -> None:
        """UPenn's walk.start(): a walk that was stopped steps again (a no-op outside the walk state)."""
        if self.walk is not None and self.state == "walk":
            self.walk.start()

    def walk_kick(self, kind: str) -> bool:
        """Kick without stopping (UPenn's walk-kick: the walk plans the kicking steps). Accepted only
        while the walk is walking (not stopping, not kicking already); `request("kick")` is the
        standing keyframe kick."""
        if kind not in KICKS:
            raise ValueError(f"unknown kick {kind!r}; kicks are {', '.join(KICKS)}")
        if self.state != "walk" or self.walk is None or self._stage or self._pending is not None:
            return False
        return bool(self.walk.request_kick(kind))

    def set_fall_check(self, enabled: bool) -> None:
        self._fall_check_local = bool(enabled)
        if self.table is not None:
            self.table.write(fall_check=float(enabled))

    def fall_check_enabled(self) -> bool:
        if self.table is not None:
            return bool(self.table.view("fall_check")[()] > 0.5)
        return self._fall_check_local

    # ------------------------------------------------------------------ the loop
    def tick(self) -> None:
        now = self.body.time_s()
        imu = self.body.imu()
        tilt = fall.tilt_rad(imu, math.radians(self.params.fall.body_tilt_deg))
        # standing up from the squat of sit or of a get-up starts tilted: stance checks once it is up
        # (also a walk asked for from sit: it plays the same stand motion first, in its to_stance stage)
        rising = (self.player.playing and self._stance_from in ("sit", "standup")
                  and (self.state == "stance" or (self.state == "walk" and self._stage == "to_stance")))
        checking = self.state in FALL_CHECK_STATES and not rising
        if checking and self.fall_check_enabled() and tilt > math.radians(self.params.fall.fall_angle_deg):
            self._enter("falling", {})
        elif self._pending is not None and (self.state not in BUSY_STATES or self._pending[0] == "relax"):
            state, arg = self._pending
            if self.state == "walk" and self.walk is not None and self.walk.active() \
                    and state not in ("walk", "kick", "relax"):
                self.walk.stop()  # finish with the feet together first; the request waits for it
            else:
                self._pending = None
                self._enter(state, arg)
        getattr(self, f"_update_{self.state}")(now, imu)
        self._publish(now, tilt)

    def _enter(self, state: str, arg: dict) -> None:
        previous = self.state
        if previous == "walk" and state not in ("walk", "kick") and self.walk is not None:
            self.walk.reset()  # the new state takes the legs now; a later walk starts afresh
        if self.player.playing:
            self.player.stop()
        self.state, self._arg = state, arg
        self.state_t0 = self._stage_t0 = self.body.time_s()
        self._stage = ""
        self.history.append((self.state_t0, state))
        getattr(self, f"_entry_{state}")(previous)

    def _next(self, state: str, arg: dict | None = None) -> None:
        """Leave a finished state: a waiting request wins over the state's own successor."""
        if self._pending is not None:
            state, arg = self._pending
            self._pending = None
        self._enter(state, arg or {})

    def _motion(self, name: str) -> KeyframeMotion:
        if name not in self._motions:
            self._motions[name] = load_motion(name, self.keyframe_dir)
        return self._motions[name]

    def _stage_to(self, stage: str) -> None:
        self._stage, self._stage_t0 = stage, self.body.time_s()

    # ------------------------------------------------------------------ states
    def _entry_relax(self, previous: str) -> None:
        self.body.set_stiffness(0.0)

    def _update_relax(self, now: float, imu) -> None:
        self.body.set_joint_commands_rad(self.body.joint_positions_rad())

    def _entry_sit(self, previous: str) -> None:
        self.player.play(self._motion(self.params.motions.sit))

    def _update_sit(self, now: float, imu) -> None:
        self.player.tick()

    def _stance_motion(self) -> KeyframeMotion:
        stand = self._motion(self.params.motions.stand)
        if self.walk is None:
            return stand
        q = np.degrees(np.asarray(self.walk.stance_pose_rad(), float))
        last = Frame(max(self.params.stance.walk_blend_s, 0.01), dict(zip(JOINT_NAMES, map(float, q))),
                     "cosine", None, "the walk's stance")
        return KeyframeMotion(stand.name, [*stand.frames, last], stand.description, stand.stiffness)

    def _entry_stance(self, previous: str) -> None:
        self._stance_from = previous
        if previous == "walk":
            self._stage_to("stopping_walk")
        else:
            self.player.play(self._stance_motion())

    def _update_stance(self, now: float, imu) -> None:
        if self._stage == "stopping_walk":
            self.walk.update()
            if not self.walk.active():
                self._stage_to("")
                self.player.play(self._stance_motion())
            return
        self.player.tick()

    def _entry_walk(self, previous: str) -> None:
        if self.walk is None:
            if previous not in ("stance", "kick", "walk"):
                self.player.play(self._stance_motion())
            return
        if previous not in ("stance", "kick"):
            # the walk starts from its stance: get there first
            self._stance_from = previous
            self.player.play(self._stance_motion())
            self._stage_to("to_stance")
        else:
            self.walk.start()

    def _update_walk(self, now: float, imu) -> None:
        if self.walk is None:
            self.player.tick()
            return
        if self._stage == "to_stance":
            if not self.player.tick():
                self._stage_to("")
                self.walk.start()
            return
        self.walk.update()

    def _entry_kick(self, previous: str) -> None:
        self._return_to = "walk" if previous == "walk" else "stance"
        if previous == "walk" and self.walk is not None:
            self.walk.stop()
            self._stage_to("stopping_walk")
        else:
            self._start_kick()

    def _start_kick(self) -> None:
        kind = self._arg.get("kind", "front_left")
        self.player.play(self._motion(getattr(self.params.motions, f"kick_{kind}")))
        self._stage_to("kicking")

    def _update_kick(self, now: float, imu) -> None:
        if self._stage == "stopping_walk":
            self.walk.update()
            if not self.walk.active():
                self._start_kick()
            return
        if not self.player.tick():
            self._next(self._return_to)

    def _entry_dive(self, previous: str) -> None:
        side = self._arg.get("side", "left")
        self.player.play(self._motion(getattr(self.params.motions, f"dive_{side}")))

    def _update_dive(self, now: float, imu) -> None:
        if not self.player.tick():
            self._next("stance")

    def _entry_play(self, previous: str) -> None:
        self.player.play(self._arg["motion"])

    def _update_play(self, now: float, imu) -> None:
        self.player.tick()

    def _entry_falling(self, previous: str) -> None:
        # go limp to protect the robot (UPenn falling.lua)
        self.is_fallen = True
        self.fall_count += 1
        self.standup_tries = 0
        self.body.set_stiffness(0.0)

    def _update_falling(self, now: float, imu) -> None:
        self.body.set_joint_commands_rad(self.body.joint_positions_rad())
        p = self.params.fall
        elapsed = now - self.state_t0
        still = fall.turn_rate_rad_s(imu) < p.settle_rate_rad_s
        if elapsed >= p.falling_timeout_s and (still or elapsed >= p.settle_max_s):
            self._enter("standup", {})

    def _entry_standup(self, previous: str) -> None:
        self.standup_tries += 1
        imu = self.body.imu()
        name = self.params.motions.getup_front if fall.lying_on_front(imu) else self.params.motions.getup_back
        self.body.set_stiffness(1.0)
        self.last_getup = name
        self.player.play(self._motion(name))
        self._stage_to("getting_up")

    def _update_standup(self, now: float, imu) -> None:
        if self._stage == "getting_up":
            if not self.player.tick():
                self._stage_to("checking")
            return
        if now - self._stage_t0 < self.params.standup.settle_s:
            return
        if fall.is_upright(imu, math.radians(self.params.standup.upright_angle_deg)):
            self.is_fallen = False
            self.standup_count += 1
            self._next("stance")
        elif self.standup_tries < self.params.standup.max_tries:
            self._enter("standup", {})  # the IMU picks front or back again
        else:
            self._enter("relax", {})

    # ------------------------------------------------------------------ shared memory
    def _publish(self, now: float, tilt: float) -> None:
        if self.table is None:
            return
        values = self.player.status()
        values.update(state=self.state, state_time=now - self.state_t0, request=self._last_request,
                      is_fallen=float(self.is_fallen), fall_count=float(self.fall_count),
                      tilt=tilt, standup_tries=float(self.standup_tries),
                      standup_count=float(self.standup_count))
        self.table.write_many(values)
        if self.fsm_table is not None:
            self.fsm_table.write(motion_state=self.state)
