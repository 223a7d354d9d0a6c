"""The goalie's Body FSM (UPenn BodyFSM NaoGoalie, upenn-runtime.md §6.3; paper §6.1 and §6.5).

    body = build_goalie_fsm(ctx)   # ctx: .view (WorldView), .motion, .body, .blackboard, .params, .head
    body.update()                  # once per main-loop tick, after the game FSM, before the head FSM

The goalie stays in and around its goal (bodyPositionGoalie: home = 0.98 × the defended goal centre,
pulled toward the ball by at most 0.55 m, facing the ball), watches a ball rolling at the goal
(bodyAnticipate: the walk stops, feet together, so a block can start at once), blocks it or dives
for it (bodyDive: `motion.request("dive", side=...)`, or standing still when it comes at the middle),
and clears a ball that is close (bodyChase → bodyOrbit → bodyApproach → bodyKick, which kicks it
up the field). bodyIdle, bodyStart, bodyStop, bodyReady and bodyUnpenalized are set by the Game FSM.

Shot prediction (bodyAnticipate). From wcm.ball in the robot's frame: the estimate moved along its
velocity for its age; a ball approaching faster than `min_speed` passes the robot's y axis after
t_pass = x/(−vx) at y_pass = y + vy·t_pass; it reaches the goalie when its predicted resting point
(wcm.ball.v_inf) is not in front of `reach_line`; it is a shot at the goal when, in the field frame
(wcm.ball field, fieldVel), it crosses the defended goal line within the posts plus `goal_margin`.
A shot passing within `shot_time` stops the walk; at t_pass < `dive_lead` the goalie blocks (|y_pass|
< `block_half_width`: stays standing, the legs together are the wall) or dives to that side. Every
event carries the numbers that made it fire (t_pass, y_pass, speeds, distances).

Reads:  wcm.ball (v_inf; the rest through ctx.view: wcm.ball, wcm.robot, wcm.goal, gcm, mcm.motion).
Writes: motion commands (request, set_velocity, the walk's start/stop), ctx.extra["kick_kind"], head FSM
        states (headKick, headKickFollow); gcm.fsm.body_* through the Fsm.
Params: configs/behaviour/goalie.toml (`GoalieParams`, runtime/behaviour/goalie_params.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from runtime.behaviour.goalie_params import GoalieParams, load_goalie_params
from runtime.fsm import Fsm, State

READS = ("wcm.ball", "wcm.robot", "wcm.goal", "gcm.game", "gcm.team", "mcm.motion")
WRITES = ("gcm.fsm",)

STATES = ("bodyIdle", "bodyStart", "bodyStop", "bodyReady", "bodyUnpenalized", "bodyPositionGoalie",
          "bodyAnticipate", "bodyDive", "bodyChase", "bodyOrbit", "bodyApproach", "bodyKick", "bodyGotoCenter")

P = "bodyPositionGoalie"
# UPenn BodyFSM NaoGoalie (§6.3) with bodyPosition as the goalie's bodyPositionGoalie (2016 name),
# plus bodyAnticipate/bodyDive (2016 names) for the shot, and bodyUnpenalized
GOALIE_TRANSITIONS = (
    ("bodyStart", "done", P),
    ("bodyUnpenalized", "done", P),
    (P, "timeout", P),
    (P, "ballClose", "bodyChase"),
    (P, "ballLost", "bodyGotoCenter"),
    (P, "fall", P),
    (P, "shot", "bodyAnticipate"),
    ("bodyAnticipate", "dive", "bodyDive"),
    ("bodyAnticipate", "block", "bodyDive"),
    ("bodyAnticipate", "done", P),
    ("bodyAnticipate", "timeout", P),
    ("bodyAnticipate", "fall", P),
    ("bodyDive", "done", P),
    ("bodyDive", "fall", P),
    ("bodyGotoCenter", "ballFound", P),
    ("bodyGotoCenter", "done", "bodyGotoCenter"),
    ("bodyGotoCenter", "timeout", "bodyGotoCenter"),
    ("bodyGotoCenter", "ballClose", "bodyChase"),
    ("bodyGotoCenter", "shot", "bodyAnticipate"),
    ("bodyOrbit", "timeout", P),
    ("bodyOrbit", "ballLost", P),
    ("bodyOrbit", "ballFar", P),
    ("bodyOrbit", "done", "bodyApproach"),
    ("bodyApproach", "ballFar", P),
    ("bodyApproach", "ballLost", P),
    ("bodyApproach", "timeout", P),
    ("bodyApproach", "kick", "bodyKick"),
    ("bodyApproach", "ballAlign", "bodyOrbit"),
    ("bodyApproach", "fall", P),
    ("bodyChase", "ballClose", "bodyOrbit"),
    ("bodyChase", "ballFar", P),
    ("bodyChase", "ballLost", P),
    ("bodyChase", "timeout", P),
    ("bodyChase", "shot", "bodyAnticipate"),
    ("bodyKick", "done", P),
    ("bodyKick", "fall", P),
    ("bodyKick", "timeout", P),
)


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


@dataclass
class Shot:
    """What the goalie expects of the ball (robot frame unless named field)."""

    t_pass: float        # s until it passes the robot's y axis (inf if it does not come)
    y_pass: float        # m, where it passes
    speed: float         # m/s toward the robot (−vx)
    rest_x: float        # m, wcm.ball.v_inf x: where it will stop
    y_line: float        # field y where it crosses the defended goal line (nan if it does not)
    shot: bool

    def values(self) -> dict[str, float]:
        return {"t_pass": self.t_pass, "y_pass": self.y_pass, "speed": self.speed, "rest_x": self.rest_x,
                "y_line": self.y_line}


class GoalieControl:
    """What the goalie's states share: walking, the home position, the shot prediction."""

    def __init__(self, ctx, params: GoalieParams):
        self.ctx = ctx
        self.p = params
        self.view = ctx.view
        self.motion = ctx.motion
        self.stopped = False      # we stopped the walk (bodyStop, bodyAnticipate, bodyReady)
        self._was_fallen = False
        self.dive_side = ""       # set by bodyAnticipate for bodyDive
        bb = getattr(ctx, "blackboard", None)
        self._v_inf = bb["wcm.ball"].view("v_inf") if bb is not None and "wcm.ball" in bb else None

    # ---------------------------------------------------------------- motion
    def walk(self, vx: float, vy: float, va: float) -> None:
        """Walk with this velocity (asking for the walk if the motion is not walking)."""
        if self.stopped or self.view.motion_state != "walk":
            self.motion.request("walk")
            self.stopped = False
        self.motion.set_velocity(vx, vy, va)

    def stop(self) -> None:
        """Stand still, feet together, the walk ready to go on (UPenn walk.stop)."""
        self.motion.set_velocity(0.0, 0.0, 0.0)
        if not self.stopped:
            self.motion.stop_walking()
        self.stopped = True

    def walk_to_robot(self, rx: float, ry: float, va: float, gain: float, max_speed: float) -> float:
        """Walk toward a robot-frame point at gain·r/(r + 0.1) (UPenn), turning at va; returns r."""
        r = math.hypot(rx, ry)
        speed = min(gain * r / (r + 0.1), max_speed)
        k = speed / r if r > 1e-6 else 0.0
        w = self.p.walk.max_turn_rad_s
        self.walk(k * rx, k * ry, _clamp(va, -w, w))
        return r

    def fell(self) -> bool:
        """True once when the robot has fallen (the motion gets it up; positioning starts afresh)."""
        fallen = self.view.is_fallen
        edge = fallen and not self._was_fallen
        self._was_fallen = fallen
        return edge

    # ---------------------------------------------------------------- where to be
    def goal_sign(self) -> float:
        return 1.0 if self.view.defend_goal[0] >= 0.0 else -1.0

    def home(self) -> tuple[float, float]:
        """UPenn goalie home: goal_factor × goal, plus (ball − home) weighted by the ball's age, capped."""
        v, p = self.view, self.p.position
        gx, gy = v.defend_goal
        hx, hy = p.goal_factor * gx, p.goal_factor * gy
        if math.isfinite(v.ball_age):
            w = math.exp(-max(v.ball_age - p.weight_hold_s, 0.0) / p.weight_tau_s)
            dx, dy = (v.ball_field[0] - hx) * w, (v.ball_field[1] - hy) * w
            d = math.hypot(dx, dy)
            if d > p.offset_max_m:
                dx, dy = dx * p.offset_max_m / d, dy * p.offset_max_m / d
            hx, hy = hx + dx, hy + dy
        return hx, hy

    def v_inf(self) -> tuple[float, float]:
        if self._v_inf is None:
            return math.inf, math.inf
        return float(self._v_inf[0]), float(self._v_inf[1])

    def shot(self) -> Shot:
        """The ball's pass of the goalie and whether it is a shot at the goal (see the module text)."""
        v, a = self.view, self.p.anticipate
        none = Shot(math.inf, math.nan, 0.0, math.nan, math.nan, False)
        if not v.ball_age < a.seen_s:
            return none
        dt = min(v.ball_age, 0.3)
        x, y = v.ball_x + v.ball_vx * dt, v.ball_y + v.ball_vy * dt
        speed = -v.ball_vx
        rest_x = self.v_inf()[0]
        if speed < a.min_speed_m_s:
            return Shot(math.inf, math.nan, speed, rest_x, math.nan, False)
        t_pass = max(x, 0.0) / speed
        y_pass = y + v.ball_vy * t_pass
        # on target: the field crossing of the defended goal line
        gx, gy = v.defend_goal
        (bx, by), (fvx, fvy) = v.ball_field, v.ball_field_vel
        y_line, on_goal = math.nan, True
        if fvx * self.goal_sign() > 1e-3:
            y_line = by + fvy * (gx - bx) / fvx
            on_goal = abs(y_line - gy) < self.p.post_y_m + a.goal_margin_m
        reaches = not rest_x > a.reach_line_m   # nan (no estimate) counts as reaching
        shot = reaches and on_goal and t_pass < a.shot_time_s and abs(y_pass) < a.reach_m
        return Shot(t_pass, y_pass, speed, rest_x, y_line, shot)


class BodyState(State):
    def __init__(self, g: GoalieControl):
        self.g = g
        self.p = g.p
        self.v = g.view


class BodyIdle(BodyState):
    def entry(self, fsm):
        self.g.motion.request("sit")

    def exit(self, fsm):
        self.g.motion.request("stance")


class BodyStart(BodyState):
    def update(self, fsm):
        self.g.walk(0.0, 0.0, 0.0)
        return "done"


class BodyStop(BodyState):
    def entry(self, fsm):
        self.g.stop()

    def update(self, fsm):
        self.g.motion.set_velocity(0.0, 0.0, 0.0)

    def exit(self, fsm):
        self.g.motion.start_walking()
        self.g.stopped = False


class BodyReady(BodyState):
    """Let localisation settle, walk to the goal, face the attacked goal, stop."""

    def update(self, fsm):
        g, p, v = self.g, self.p.ready, self.v
        if fsm.time_in_state() < p.settle_s:
            g.walk(0.0, 0.0, 0.0)
            return
        f = self.p.position.goal_factor
        rx, ry = v.to_robot(f * v.defend_goal[0], f * v.defend_goal[1])
        r = math.hypot(rx, ry)
        if r >= p.r_turn_m:
            g.walk_to_robot(rx, ry, p.turn_gain * math.atan2(ry, rx), p.max_speed_m_s, p.max_speed_m_s)
        elif abs(v.attack_bearing) > math.radians(p.th_done_deg):
            g.walk(0.0, 0.0, self.p.walk.turn_gain * v.attack_bearing)
        else:
            g.stop()


class BodyUnpenalized(BodyState):
    def update(self, fsm):
        t = fsm.time_in_state()
        if t >= self.p.unpenalized.walk_in_s:
            return "done", {"t": t}
        self.g.walk(self.p.unpenalized.speed_m_s, 0.0, 0.0)


class BodyPositionGoalie(BodyState):
    def update(self, fsm):
        g, p, v = self.g, self.p.position, self.v
        t = fsm.time_in_state()
        if g.fell():
            return "fall"
        shot = g.shot()
        if shot.shot:
            return "shot", shot.values()
        if v.ball_age < p.ball_close_seen_s and v.ball_r < p.ball_close_m:
            return "ballClose", {"ball_r": v.ball_r, "ball_age": v.ball_age}
        if t > p.lost_after_s and v.ball_age > p.lost_ball_s:
            return "ballLost", {"ball_age": v.ball_age}
        if t > p.timeout_s:
            return "timeout", {"t": t}
        hx, hy = g.home()
        rx, ry = v.to_robot(hx, hy)
        if v.ball_age < p.face_attack_after_s:
            va = self.p.walk.turn_gain * v.ball_a
        else:
            va = p.attack_turn_gain * v.attack_bearing
        # at home and facing the ball: stand still with the feet together (a block or a dive can
        # start at once; a walk must first finish its step); go again when home moves away
        d = math.hypot(rx, ry)
        facing = abs(va) < self.p.walk.turn_gain * math.radians(p.ready_bearing_deg)
        if d < p.arrived_m and facing:
            g.stop()
            return
        if g.stopped and d < p.resume_m and facing:
            return
        g.walk_to_robot(rx, ry, va, self.p.walk.speed_gain, self.p.walk.max_speed_m_s)


class BodyAnticipate(BodyState):
    """A shot is coming: step sideways onto its line while there is time, then block (stand firm,
    feet together) or dive when it arrives. Our blocks do not reach the ground beyond the feet, so
    the legs in the ball's way are the save; the dive is for a ball passing just beside them."""

    def entry(self, fsm):
        self.calm_since: float | None = None

    def update(self, fsm):
        g, a = self.g, self.p.anticipate
        t = fsm.time_in_state()
        if g.fell():
            return "fall"
        shot = g.shot()
        if shot.shot:
            self.calm_since = None
            if shot.t_pass < a.dive_lead_s:
                if abs(shot.y_pass) < a.block_half_width_m:
                    g.dive_side = "block"
                    return "block", shot.values()
                if abs(shot.y_pass) < a.dive_reach_m:
                    g.dive_side = "left" if shot.y_pass > 0.0 else "right"
                    return "dive", shot.values()
        else:
            if self.calm_since is None:
                self.calm_since = t
            if t - self.calm_since >= a.calm_s:
                return "done", {**shot.values(), "ball_r": self.v.ball_r}
        if t > a.timeout_s:
            return "timeout", {"t": t}
        if shot.shot and abs(shot.y_pass) > a.block_half_width_m and shot.t_pass > a.stop_before_s:
            # onto the ball's line (sideways only: the ball is about to arrive)
            vy = _clamp(a.step_gain * shot.y_pass, -a.step_speed_m_s, a.step_speed_m_s)
            g.walk(0.0, vy, 0.0)
        else:
            g.stop()


class BodyDive(BodyState):
    """The block (motion "dive" to one side) or, at the middle, standing firm until the ball is past."""

    def entry(self, fsm):
        self.side = self.g.dive_side
        self.started = False
        if self.side in ("left", "right"):
            self.g.motion.request("dive", side=self.side)
            self.g.stopped = True  # the walk must be asked for again afterwards

    def update(self, fsm):
        t = fsm.time_in_state()
        if self.side == "block":
            self.g.motion.set_velocity(0.0, 0.0, 0.0)
            if t >= self.p.anticipate.dive_lead_s + self.p.anticipate.calm_s:
                return "done", {"t": t, "ball_r": self.v.ball_r}
            return
        state = self.v.motion_state
        if state == "dive":
            self.started = True
        elif self.started or t > 1.0:  # the block is over (or never started: a fall took over)
            return "done", {"t": t, "ball_r": self.v.ball_r}


class BodyChase(BodyState):
    def update(self, fsm):
        g, p, v = self.g, self.p.chase, self.v
        t = fsm.time_in_state()
        if v.ball_age > p.lost_s:
            return "ballLost", {"ball_age": v.ball_age}
        shot = g.shot()
        if shot.shot and shot.t_pass < self.p.anticipate.shot_time_s:
            return "shot", shot.values()
        if v.ball_r < p.r_close_m:
            return "ballClose", {"ball_r": v.ball_r}
        if v.ball_r > p.r_far_m:
            return "ballFar", {"ball_r": v.ball_r}
        if t > p.timeout_s:
            return "timeout", {"t": t}
        speed = p.speed_m_s * min(1.0, v.ball_r / p.slow_within_m)
        k = speed / max(v.ball_r, 1e-6)
        g.walk(k * v.ball_x, k * v.ball_y, _clamp(p.turn_gain * v.ball_a, -1.0, 1.0))


class BodyOrbit(BodyState):
    """Circle the ball until the attacked goal is behind it (UPenn bodyOrbit, with the radial part of
    its direction used for vx too, so the radius holds: Touchline)."""

    def update(self, fsm):
        g, p, v = self.g, self.p.orbit, self.v
        t = fsm.time_in_state()
        if v.ball_age > p.lost_s:
            return "ballLost", {"ball_age": v.ball_age}
        if t > p.timeout_s:
            return "timeout", {"t": t}
        if v.ball_r > p.r_far_m:
            return "ballFar", {"ball_r": v.ball_r}
        bearing = v.ball_attack_bearing
        if abs(bearing) < math.radians(p.th_align_deg):
            return "done", {"ball_attack_bearing": bearing, "ball_r": v.ball_r}
        ball_a = math.atan2(v.ball_y, v.ball_x + 0.10)
        direction = 1.0 if bearing > 0.0 else -1.0
        heading = ball_a - direction * (math.pi / 2 - (v.ball_r - p.r_orbit_m) / p.radius_gain_m)
        g.walk(p.side_speed_m_s * math.cos(heading), p.side_speed_m_s * math.sin(heading), p.turn_gain * ball_a)


class BodyApproach(BodyState):
    """The last steps: the ball in front of the kicking foot (UPenn bodyApproach, goalie thresholds)."""

    def update(self, fsm):
        g, p, v = self.g, self.p.approach, self.v
        t = fsm.time_in_state()
        if g.fell():
            return "fall"
        if v.ball_age > p.lost_s:
            return "ballLost", {"ball_age": v.ball_age}
        if v.ball_r > p.r_far_m:
            return "ballFar", {"ball_r": v.ball_r}
        if t > p.timeout_s:
            return "timeout", {"t": t}
        x, y = v.ball_x, v.ball_y
        if abs(v.ball_attack_bearing) > math.radians(p.th_align_deg):
            return "ballAlign", {"ball_attack_bearing": v.ball_attack_bearing}
        if v.ball_age < 0.5 and x < p.x_kick_m and p.y_kick_min_m < abs(y) < p.y_kick_max_m:
            return "kick", {"ball_x": x, "ball_y": y}
        ty = p.y_target_m if y > 0.0 else -p.y_target_m
        vx, vy = p.gain_x * (x - p.x_target_m), p.gain_y * (y - ty)
        s = math.hypot(vx, vy)
        if s > p.max_speed_m_s:
            vx, vy = vx * p.max_speed_m_s / s, vy * p.max_speed_m_s / s
        va = p.turn_gain * math.atan2(y - _clamp(y, -p.y_target_m, p.y_target_m), max(x + 0.1, 0.1))
        g.walk(vx, vy, va)


class BodyKick(BodyState):
    """A standing kick with the foot on the ball's side: the ball goes up the field."""

    def entry(self, fsm):
        kind = "front_left" if self.v.ball_y > 0.0 else "front_right"
        extra = getattr(self.g.ctx, "extra", None)
        if isinstance(extra, dict):
            extra["kick_kind"] = kind  # headKickFollow looks where this kick sends the ball
        self.started = False
        self.g.motion.set_velocity(0.0, 0.0, 0.0)
        self.g.motion.request("kick", kind=kind)
        head = getattr(self.g.ctx, "head", None)
        if head is not None:
            head.set_state("headKick")

    def update(self, fsm):
        t = fsm.time_in_state()
        if self.g.fell():
            return "fall"
        if self.v.motion_state == "kick":
            self.started = True
        elif self.started:
            return "done", {"t": t}
        if t > self.p.kick.timeout_s:
            return "timeout", {"t": t}

    def exit(self, fsm):
        head = getattr(self.g.ctx, "head", None)
        if head is not None:
            head.set_state("headKickFollow")


class BodyGotoCenter(BodyState):
    """Ball lost: back to the middle of the goal, a little into the field."""

    def update(self, fsm):
        g, p, v = self.g, self.p.goto_center, self.v
        t = fsm.time_in_state()
        shot = g.shot()
        if shot.shot:
            return "shot", shot.values()
        if v.ball_age < p.ball_close_seen_s and v.ball_r < p.ball_close_m:
            return "ballClose", {"ball_r": v.ball_r, "ball_age": v.ball_age}
        if v.ball_age < p.ball_found_s:
            return "ballFound", {"ball_age": v.ball_age}
        gx, gy = v.defend_goal
        rx, ry = v.to_robot(gx - g.goal_sign() * p.goal_offset_m, gy)
        r = math.hypot(rx, ry)
        if t > p.done_after_s and r < p.r_close_m:
            return "done", {"r": r}
        if t > p.timeout_s:
            return "timeout", {"t": t}
        # walk there facing up the field (the ball is most likely there)
        g.walk_to_robot(rx, ry, self.p.walk.turn_gain * v.attack_bearing, self.p.walk.speed_gain,
                        self.p.walk.max_speed_m_s)


def _params(ctx) -> GoalieParams:
    given = getattr(ctx, "params", None)
    for candidate in (given, getattr(given, "goalie", None)):
        if isinstance(candidate, GoalieParams):
            return candidate
    return load_goalie_params()


def build_goalie_fsm(ctx, params: GoalieParams | None = None) -> Fsm:
    """The goalie's body FSM on `ctx`."""
    params = params or _params(ctx)
    g = GoalieControl(ctx, params)
    classes = {"bodyIdle": BodyIdle, "bodyStart": BodyStart, "bodyStop": BodyStop, "bodyReady": BodyReady,
               "bodyUnpenalized": BodyUnpenalized, P: BodyPositionGoalie, "bodyAnticipate": BodyAnticipate,
               "bodyDive": BodyDive, "bodyChase": BodyChase, "bodyOrbit": BodyOrbit,
               "bodyApproach": BodyApproach, "bodyKick": BodyKick, "bodyGotoCenter": BodyGotoCenter}
    states = {name: classes[name](g) for name in STATES}
    bb = getattr(ctx, "blackboard", None)
    table = bb["gcm.fsm"] if bb is not None and "gcm.fsm" in bb else None
    fsm = Fsm("body", states, GOALIE_TRANSITIONS, initial="bodyIdle", clock=ctx.body.time_s, table=table)
    fsm.ctx = ctx
    fsm.control = g
    return fsm
