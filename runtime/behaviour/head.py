"""The Head FSM (UPenn HeadFSM NaoPlayer, upenn-runtime.md §6.4; paper §6.2): where the robot looks.

    head = build_head_fsm(ctx)     # ctx: .view (WorldView), .body, .blackboard, .params, .motion
    head.update()                  # once per main-loop tick, after the body FSM

States: headIdle, headStart, headReady, headReadyLookGoal, headScan, headTrack, headTrackGoalie,
headLookGoal, headSweep, headKick, headKickFollow. The transitions are data (PLAYER_TRANSITIONS,
GOALIE_TRANSITIONS); headIdle, headKick (and headReady, headStart, headTrack in the game states)
are entered by `set_state` from the Game and Body FSMs. The goalie (ctx.goalie, or player 1) has
the same machine with headTrackGoalie wherever the player's tracks the ball: it keeps its eyes on a
near or approaching ball instead of looking at a goal after the track timeout.

Head commands. Only HeadYaw and HeadPitch, through `body.set_joint_commands_rad(q, HEAD_MASK)`,
clamped to the head limits and rate limited (the head turns at `limits.*_speed_deg_s`, it does not
snap). The head is not commanded while a keyframe motion owns it (mcm.motion.playing, or a kick,
dive, fall, get-up or play state): those motions command all 22 joints; when the head is free again
it moves on from where the keyframe left it.

Tracking by inverse kinematics. The ball's estimate (wcm.ball x, y in the robot's ground frame, moved
along its velocity for its age) at one ball radius above the ground is put into the torso frame
(torso height vcm.camera.bodyHeight and tilt bodyTilt/rollAngle, which the cognition loop computes
from the legs' kinematics and the IMU; from the legs here when that table is empty), the neck at
kinematics.NECK_OFFSET_Z_M; yaw points the head at it and pitch puts it on the chosen camera's
optical axis, with that camera's position and pitch in the head from the Camera port (nao.md §5
values when behaviour has none). Far balls get the top camera, near ones the bottom camera
(hysteresis), and while tracking `vcm.camera.command` asks for that camera (track.select_camera),
so every frame can see the ball; the scanning states ask for -1 (alternate), as UPenn's.

Reads:  wcm.ball, wcm.goal (through ctx.view), vcm.camera (torso height and tilt), mcm.motion
        (state, playing), Body (time, joint commands, joints and IMU for the fallback).
Writes: Body HeadYaw/HeadPitch commands; vcm.camera.command; gcm.fsm.head_* through the Fsm.
The kick kind for headKickFollow comes from ctx.extra["kick_kind"] (the body's bodyKick sets it).
Params: configs/behaviour/head.toml (`HeadParams`, runtime/behaviour/head_params.py).
"""
from __future__ import annotations

import math

import numpy as np

from runtime.behaviour.head_params import HeadParams, load_head_params
from runtime.fsm import Fsm, State
from runtime.motion import kinematics as K
from runtime.nao import JOINT_INDEX, NUM_JOINTS
from runtime.ports import Camera

READS = ("wcm.ball", "wcm.goal", "vcm.camera", "mcm.motion")
WRITES = ("vcm.camera", "gcm.fsm")

HEAD_YAW, HEAD_PITCH = JOINT_INDEX["HeadYaw"], JOINT_INDEX["HeadPitch"]
HEAD_MASK = np.zeros(NUM_JOINTS, dtype=bool)
HEAD_MASK[[HEAD_YAW, HEAD_PITCH]] = True
# motion states in which nothing else commands the head (once no keyframe is playing)
HEAD_FREE_MOTION = ("stance", "walk", "sit")
LEG_JOINTS = {side: [JOINT_INDEX[f"{side}{j}"] for j in
                     ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")]
              for side in "LR"}
CAMERA_INDEX = {"top": 0, "bottom": 1}
D = math.radians

STATES = ("headIdle", "headStart", "headReady", "headReadyLookGoal", "headScan", "headTrack",
          "headTrackGoalie", "headLookGoal", "headSweep", "headKick", "headKickFollow")

# UPenn HeadFSM.lua (§6.4); headIdle, headKick and headTrackGoalie have no incoming transitions here:
# they are forced (set_state) by the Game and Body FSMs
PLAYER_TRANSITIONS = (
    ("headStart", "done", "headTrack"),
    ("headReady", "done", "headReadyLookGoal"),
    ("headReadyLookGoal", "timeout", "headReady"),
    ("headReadyLookGoal", "lost", "headReady"),
    ("headTrack", "lost", "headScan"),
    ("headTrack", "timeout", "headLookGoal"),
    ("headLookGoal", "timeout", "headTrack"),
    ("headLookGoal", "lost", "headSweep"),
    ("headSweep", "lost", "headTrack"),
    ("headSweep", "done", "headLookGoal"),
    ("headScan", "ball", "headTrack"),
    ("headScan", "timeout", "headScan"),
    ("headKickFollow", "lost", "headScan"),
    ("headKickFollow", "ball", "headTrack"),
)
# the goalie: headTrackGoalie wherever the player returns to headTrack; a forced headTrack (game set)
# hands over to it at once
GOALIE_TRANSITIONS = tuple((s, e, "headTrackGoalie" if d == "headTrack" else d) for s, e, d in PLAYER_TRANSITIONS) + (
    ("headTrack", "goalie", "headTrackGoalie"),
    ("headTrackGoalie", "lost", "headScan"),
    ("headTrackGoalie", "timeout", "headLookGoal"),
)


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


class HeadControl:
    """What the head states share: the rate-limited head command, the ball IK, the camera request."""

    def __init__(self, ctx, params: HeadParams, goalie: bool):
        self.ctx = ctx
        self.p = params
        self.goalie = goalie
        self.body = ctx.body
        self.view = ctx.view
        self.blackboard = getattr(ctx, "blackboard", None)
        self.q = np.zeros(NUM_JOINTS)
        self.yaw: float | None = None   # last command; None: the head was not ours (start from its command)
        self.pitch = 0.0
        self.t_last = 0.0
        self.aimed = "bottom"           # camera aimed at the ball while tracking
        self.camera_command: int | None = None
        lim = params.limits
        self.yaw_max, self.pitch_min, self.pitch_max = D(lim.yaw_max_deg), D(lim.pitch_min_deg), D(lim.pitch_max_deg)
        self.yaw_rate, self.pitch_rate = D(lim.yaw_speed_deg_s), D(lim.pitch_speed_deg_s)
        self.ball_z = params.track.ball_diameter_m / 2
        self.cameras = {name: self._camera_pose(name) for name in CAMERA_INDEX}
        self._motion = self._camera = None
        if self.blackboard is not None:
            if "mcm.motion" in self.blackboard:
                t = self.blackboard["mcm.motion"]
                self._motion = t.view("playing")
            if "vcm.camera" in self.blackboard:
                self._camera = self.blackboard["vcm.camera"]
                self._camera_views = {k: self._camera.view(k) for k in ("bodyHeight", "bodyTilt", "rollAngle")}

    # ---------------------------------------------------------------- geometry
    def _camera_pose(self, name: str) -> tuple[float, float, float]:
        """(x, z, pitch) of the camera in the HeadPitch frame: from the Camera port if there is one."""
        cam = getattr(self.ctx, "camera", None)
        if cam is None and isinstance(self.body, Camera):
            cam = self.body
        if cam is not None:
            try:
                t = np.asarray(cam.info(name).pose_in_head, float)
                return float(t[0, 3]), float(t[2, 3]), float(math.asin(_clamp(-t[2, 0], -1.0, 1.0)))
            except (KeyError, ValueError, AttributeError):
                pass
        c = getattr(self.p.cameras, name)
        return c.x_m, c.z_m, D(c.pitch_deg)

    def torso(self) -> tuple[float, float, float]:
        """(height, pitch, roll) of the torso: the cognition loop's (kinematics + IMU), else the legs now."""
        if self._camera is not None:
            v = self._camera_views
            h = float(v["bodyHeight"][()])
            if h > 0.05:
                return h, float(v["bodyTilt"][()]), float(v["rollAngle"][()])
        return self._torso_from_legs()

    def _torso_from_legs(self) -> tuple[float, float, float]:
        try:
            q = np.asarray(self.body.joint_positions_rad(), float)
            roll, pitch = (float(a) for a in self.body.imu().angle_rad)
        except (AttributeError, TypeError, ValueError):
            return self.p.cameras.body_height_m, 0.0, 0.0
        rot = K.rot_y(pitch) @ K.rot_x(roll)
        low = math.inf
        for side in "LR":
            foot = K.forward_leg(side, q[LEG_JOINTS[side]])
            corners = K.sole_corners(side) @ foot[:3, :3].T + foot[:3, 3]
            low = min(low, float((corners @ rot.T)[:, 2].min()))
        return (-low if math.isfinite(low) and low < -0.05 else self.p.cameras.body_height_m), pitch, roll

    def aim(self, x: float, y: float, z: float, camera: str) -> tuple[float, float]:
        """(yaw, pitch) that put the ground-frame point (x, y, z) on `camera`'s optical axis."""
        height, tilt, roll = self.torso()
        # into the torso frame: R = Ry(tilt)·Rx(roll) at (0, 0, height); p_torso = Rᵀ (p − origin)
        vz = z - height
        cp, sp, cr, sr = math.cos(tilt), math.sin(tilt), math.cos(roll), math.sin(roll)
        tx = cp * x - sp * vz
        ty = sp * sr * x + cr * y + cp * sr * vz
        tz = sp * cr * x - sr * y + cp * cr * vz - K.NECK_OFFSET_Z_M
        yaw = math.atan2(ty, tx)
        d = math.hypot(tx, ty)
        rho = math.hypot(d, tz)
        cx, cz, cam_pitch = self.cameras[camera]
        below = math.atan2(-tz, d)  # the point's angle below the neck's horizontal plane
        # the camera sits off the pitch axis: pitch so that the ray from the camera meets the point
        offset = math.asin(_clamp((cx * math.sin(cam_pitch) + cz * math.cos(cam_pitch)) / max(rho, 1e-3), -1.0, 1.0))
        return yaw, below - cam_pitch + offset

    def ball_target(self) -> tuple[float, float, float]:
        """The ball now: its estimate moved along its velocity for its age (capped), and its range."""
        v = self.view
        dt = min(v.ball_age, self.p.track.predict_max_s) if math.isfinite(v.ball_age) else 0.0
        x, y = v.ball_x + v.ball_vx * dt, v.ball_y + v.ball_vy * dt
        return x, y, math.hypot(x, y)

    # ---------------------------------------------------------------- commands
    def free(self) -> bool:
        """True when no keyframe motion owns the head (it commands all 22 joints)."""
        v = self.view
        if v.motion_state and v.motion_state not in HEAD_FREE_MOTION:
            return False
        if self._motion is not None:
            return not self._motion[()] > 0.5
        player = getattr(getattr(self.ctx, "motion", None), "player", None)
        return not (player is not None and player.playing)

    def move(self, yaw: float, pitch: float) -> bool:
        """Head toward (yaw, pitch), clamped and rate limited; False (nothing sent) if the head is not free."""
        if not self.free():
            self.yaw = None
            return False
        now = self.body.time_s()
        if self.yaw is None:
            q = self.body.joint_commands_rad()
            self.yaw, self.pitch, dt = float(q[HEAD_YAW]), float(q[HEAD_PITCH]), 0.0
        else:
            dt = _clamp(now - self.t_last, 0.0, 0.1)
        self.t_last = now
        yaw = _clamp(yaw, -self.yaw_max, self.yaw_max)
        pitch = _clamp(pitch, self.pitch_min, self.pitch_max)
        step = self.yaw_rate * dt
        self.yaw += _clamp(yaw - self.yaw, -step, step)
        step = self.pitch_rate * dt
        self.pitch += _clamp(pitch - self.pitch, -step, step)
        self.q[HEAD_YAW], self.q[HEAD_PITCH] = self.yaw, self.pitch
        self.body.set_joint_commands_rad(self.q, HEAD_MASK)
        return True

    def track_ball(self) -> None:
        """Aim the fitting camera at the ball (and ask for that camera)."""
        t = self.p.track
        x, y, r = self.ball_target()
        if r > t.top_beyond_m:
            self.aimed = "top"
        elif r < t.bottom_within_m:
            self.aimed = "bottom"
        self.move(*self.aim(x, y, self.ball_z, self.aimed))
        self.set_camera(CAMERA_INDEX[self.aimed] if t.select_camera else -1)

    def set_camera(self, command: int) -> None:
        if command != self.camera_command and self._camera is not None:
            self._camera.write(command=float(command))
        self.camera_command = command

    def nearer_goal_bearing(self) -> float:
        v = self.view
        return v.attack_bearing if abs(v.attack_bearing) <= abs(v.defend_bearing) else v.defend_bearing


class HeadState(State):
    def __init__(self, h: HeadControl):
        self.h = h
        self.p = h.p


class HeadIdle(HeadState):
    def update(self, fsm):
        self.h.move(D(self.p.idle.yaw_deg), D(self.p.idle.pitch_deg))


class HeadStart(HeadState):
    def update(self, fsm):
        return "done"


class HeadReady(HeadState):
    """Look left and right for landmarks while walking to the set position."""

    def __init__(self, h):
        super().__init__(h)
        self.direction = 1.0

    def entry(self, fsm):
        self.direction = -self.direction
        self.h.set_camera(self.p.ready.camera)

    def update(self, fsm):
        t, p = fsm.time_in_state(), self.p.ready
        self.h.move(self.direction * self.h.yaw_max * math.cos(math.pi * t / p.period_s), D(p.pitch_deg))
        if t >= p.period_s:
            return "done", {"t": t}


class HeadLookGoal(HeadState):
    """Look at the nearer goal; timeout if a post was seen meanwhile, else lost."""

    def entry(self, fsm):
        self.h.set_camera(self.p.look_goal.camera)

    def update(self, fsm):
        p, v = self.p.look_goal, self.h.view
        t = fsm.time_in_state()
        self.h.move(self.h.nearer_goal_bearing(), D(p.pitch_deg))
        if t >= p.duration_s:
            if v.since_post <= t:
                return "timeout", {"since_post": v.since_post}
            return "lost", {"since_post": v.since_post}


class HeadTrack(HeadState):
    def entry(self, fsm):
        self.h.set_camera(-1)

    def timeout(self, r: float) -> float:
        t = self.p.track
        return t.timeout_base_s / (1.0 + r / t.timeout_r0_m) + t.timeout_add_s

    def update(self, fsm):
        h, v = self.h, self.h.view
        if v.ball_age > self.p.track.lost_s:
            return "lost", {"ball_age": v.ball_age}
        if h.goalie:
            return "goalie"
        h.track_ball()
        t = fsm.time_in_state()
        if t > self.timeout(v.ball_r):
            return "timeout", {"t": t, "ball_r": v.ball_r}


class HeadTrackGoalie(HeadTrack):
    """Track the ball; look at a goal only after a long while with the ball far and not coming."""

    def update(self, fsm):
        h, v, p = self.h, self.h.view, self.p.track_goalie
        if v.ball_age > self.p.track.lost_s:
            return "lost", {"ball_age": v.ball_age}
        h.track_ball()
        t = fsm.time_in_state()
        r = max(v.ball_r, 1e-6)
        coming = -(v.ball_x * v.ball_vx + v.ball_y * v.ball_vy) / r
        if t > p.look_goal_after_s and v.ball_r > p.far_m and coming < p.coming_m_s:
            return "timeout", {"t": t, "ball_r": v.ball_r, "coming_m_s": coming}


class HeadScan(HeadState):
    """Look around for the ball, starting toward the side it was last seen on."""

    def __init__(self, h):
        super().__init__(h)
        self.direction = 1.0

    def entry(self, fsm):
        self.direction = 1.0 if self.h.view.ball_y >= 0.0 else -1.0
        self.h.set_camera(self.p.scan.camera)

    def period(self) -> float:
        return self.p.scan.period_goalie_s if self.h.goalie else self.p.scan.period_s

    def update(self, fsm):
        p, v = self.p.scan, self.h.view
        t, period = fsm.time_in_state(), self.period()
        w = 2.0 * math.pi * t / period
        self.h.move(self.direction * D(p.yaw_deg) * math.sin(w), p.pitch0_rad + p.pitch1_rad * math.cos(w))
        if v.ball_age < p.ball_s:
            return "ball", {"ball_age": v.ball_age, "ball_r": v.ball_r}
        if t >= 2.0 * period:
            return "timeout", {"t": t}


class HeadSweep(HeadState):
    """A slow side-to-side look for goal posts (localisation)."""

    def __init__(self, h):
        super().__init__(h)
        self.direction = 1.0
        self.post_t: float | None = None

    def entry(self, fsm):
        self.direction = 1.0 if self.h.yaw is None or self.h.yaw <= 0.0 else -1.0
        self.post_t = None
        self.h.set_camera(self.p.sweep.camera)

    def update(self, fsm):
        p, v = self.p.sweep, self.h.view
        t = fsm.time_in_state()
        duration = p.duration_goalie_s if self.h.goalie else p.duration_s
        self.h.move(-self.direction * self.h.yaw_max * math.cos(math.pi * min(t / duration, 1.0)), D(p.pitch_deg))
        if self.post_t is None and v.since_post <= t:
            self.post_t = t
        if self.post_t is not None and t - self.post_t >= p.done_after_goal_s:
            return "done", {"since_post": v.since_post}
        if t >= duration:
            return "lost", {"t": t}


class HeadKick(HeadState):
    """Eyes down on the ball at the feet (approach, orbit and kick). While the body orbits, the
    cameras alternate (kick.orbit_camera): the orbit steers by the heading, which needs landmarks."""

    def camera(self) -> int:
        body = getattr(self.h.ctx, "body_fsm", None)
        return self.p.kick.orbit_camera if getattr(body, "state", "") == "bodyOrbit" else self.p.kick.camera

    def entry(self, fsm):
        self.h.set_camera(self.camera())

    def update(self, fsm):
        h, p = self.h, self.p.kick
        h.set_camera(self.camera())
        x, y, _ = h.ball_target()
        yaw, _ = h.aim(x, y, h.ball_z, "bottom")
        lim = D(p.yaw_max_deg)
        h.move(_clamp(yaw, -lim, lim), D(p.pitch_deg))


class HeadKickFollow(HeadState):
    """After a kick: the eyes follow where the ball went (ahead, or to the side after a side kick)."""

    def entry(self, fsm):
        extra = getattr(self.h.ctx, "extra", None)
        kind = str((extra or {}).get("kick_kind", "") if isinstance(extra, dict) else "")
        self.side = 1.0 if kind == "side_left" else -1.0 if kind == "side_right" else 0.0
        self.h.set_camera(-1)

    def update(self, fsm):
        h, p, v = self.h, self.p.kick, self.h.view
        t = fsm.time_in_state()
        s = min(t / p.follow_s, 1.0)
        h.move(self.side * D(p.follow_side_yaw_deg) * s, D(p.pitch_deg + (p.follow_pitch_deg - p.pitch_deg) * s))
        if v.ball_t > fsm.t_entry and v.ball_age < p.follow_ball_s:
            return "ball", {"ball_age": v.ball_age, "ball_r": v.ball_r}
        if t >= p.follow_s:
            return "lost", {"t": t}


def _params(ctx) -> HeadParams:
    given = getattr(ctx, "params", None)
    for candidate in (given, getattr(given, "head", None)):
        if isinstance(candidate, HeadParams):
            return candidate
    return load_head_params()


def _is_goalie(ctx) -> bool:
    goalie = getattr(ctx, "goalie", None)
    if goalie is not None:
        return bool(goalie)
    return getattr(ctx.view, "player", 0) == 1


def build_head_fsm(ctx, params: HeadParams | None = None) -> Fsm:
    """The head FSM on `ctx` (the goalie's variant when ctx.goalie, or player 1)."""
    params = params or _params(ctx)
    goalie = _is_goalie(ctx)
    h = HeadControl(ctx, params, goalie)
    classes = {"headIdle": HeadIdle, "headStart": HeadStart, "headReady": HeadReady,
               "headReadyLookGoal": HeadLookGoal, "headScan": HeadScan, "headTrack": HeadTrack,
               "headTrackGoalie": HeadTrackGoalie, "headLookGoal": HeadLookGoal, "headSweep": HeadSweep,
               "headKick": HeadKick, "headKickFollow": HeadKickFollow}
    states = {name: classes[name](h) for name in STATES}
    bb = getattr(ctx, "blackboard", None)
    table = bb["gcm.fsm"] if bb is not None and "gcm.fsm" in bb else None
    fsm = Fsm("head", states, GOALIE_TRANSITIONS if goalie else PLAYER_TRANSITIONS, initial="headIdle",
              clock=ctx.body.time_s, table=table)
    fsm.ctx = ctx
    fsm.control = h
    return fsm
