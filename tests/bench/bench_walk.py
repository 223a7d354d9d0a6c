"""Walk benchmark in MuJoCo physics, the walk driven through the motion state machine as the
behaviour will drive it: tracking of every walk pattern, falls under random commands, pushes
from 8 directions at 3 gait phases, walk-kicks from a ball placed at random within reach.

Every trial is a fresh world: robot `blue1` standing 12 m beside the centre of the field, so
that no pattern can walk into a goal (the carpet is an infinite plane; a pattern that comes
within 1 m of a goal anyway is reported as OBSTRUCTED, not measured), its software made by `sim.software.install_software` with the
walk parameters of `--params` on the robot config of `--robot` (the servo delay, torque and speed
limits stay on). The motion state machine starts in `stance`; once the stand is played the bench
requests `walk` and sets the velocity through `Motion.set_velocity`. Every wait on the robot's
state is bounded in sim time, and a robot whose software stopped (a fault) ends its trial.

Falls are counted from the ground truth (torso tilted more than ~45 deg or below 0.2 m) and from
the motion state machine's own fall detection (`Motion.fall_count`); a trial fails on either.

Patterns (`seconds` each): forward, backward, left, right, turn left, turn right and both
forward diagonals (0.7 of the forward and sideways limits). Each is measured after a run-up that
lasts until the walk's rate-limited velocity has reached the command, plus 1 s (at least 2 s).
Achieved velocity is the ground-truth torso motion, tick by tick rotated into the torso's heading
(the robot frame) and averaged over the window; tracking = achieved · command / |command|²
(achieved / commanded along the commanded axis; for a diagonal the projection of the achieved
velocity on the command over the command's length). Off-axis drift is the achieved velocity
across the command (m/s) and, for the straight patterns, the heading drift (deg/s); for the turns
the translation speed. Odometry error compares the walk's scaled feet-midpoint odometry with the
ground-truth displacement of the torso over the same window (per cent of the distance walked,
and degrees for the heading).

Random commands: uniform within the limits, a new one after every 2 s of walking; after a fall
the state machine gets the robot up (the bench requests `walk` again once it stands), and only
time spent walking counts towards `random_s` (bounded: at most 3 × random_s + 60 s of sim time; a
robot that has not walked again 30 s after a fall is put back on its feet by hand and counted as
stuck).

Pushes: walking at the forward limit (velLimitXFwd), an impulse on the torso's centre of mass
horizontally at 0, 45, ..., 315 deg from the robot's heading (0 from behind towards the front,
90 towards its left), in a left-support step at early, mid and late single support (15, 50 and
85 % of it; by the robot's left-right symmetry a push to the right in left support stands for a
push to the left in right support). Impulses go up in `push_step` steps to `push_max`; a cell's
figure is the largest impulse below the first one that made it fall (every smaller one on the
grid survived 3 s). Per direction the minimum over the phases is reported. A control trial per
phase with no push shows that the walk itself survives the trial.

Walk-kicks: `kicks_n` of each kind from walking in place, requested at a random moment of the
gait (the walk-kick is requested from the walk itself: `Motion` has no walk-kick request, its
`kick` state is the standing keyframe kick). The ball is placed at random within the kick's reach
around the kicking foot's true (ground-truth) pose at the moment of the request; the reach is
derived from the walk's kick geometry (see `kick_reach`). A kick is ok when accepted, the ball
travelled at least 0.3 m within 45 deg of the intended direction (relative to the robot's heading
at the request) and the kicker never fell.

Summary keys: fwd, back (|vx| of forward and backward), side (vy of the LEFT sideways pattern,
the same pattern as before the right one was added), turn (deg/s of the LEFT turn), falls_random
(the larger of the ground-truth and the state machine's counts), push_x (sagittal: the smaller
of the 0 and 180 deg pushes), push_y (lateral: the smaller of 90 and 270 deg), kicks_ok
(ok/total), track_min (the smallest tracking ratio over all patterns; 0 when one fell) and
push_min (the weakest direction).
"""

import contextlib
import math
import time
from collections.abc import Callable, Iterator

import numpy as np

from harness import bench_world
from runtime.motion.walk import Walk, pose_global, pose_relative, wrap
from runtime.motion.walk_params import WalkParams, load_walk_params
from sim.field import post_centre_x, post_centre_y
from sim.scene import CONFIGS, load_scene
from sim.software import InstalledSoftware, install_software
from sim.world import World

ROBOT = "blue1"
TICK_S = 0.01
# Start 12 m off the field's long axis: a 30 s pattern covers up to ~10 m in any direction, and the
# goals (at x = ±4.5 m, posts at y = ±0.8 m) are the only obstacles. (From 2 m off the axis the
# forward-right diagonal walked into a goal.) The carpet is an infinite plane.
START_XY_M = (0.0, 12.0)
GOAL_CLEARANCE_M = 1.0
BALL_AWAY_XY_M = (0.0, -20.0)  # the ball far from every path
STANCE_TIMEOUT_S = 10.0  # the stand motion takes ~2.4 s
RUN_UP_MIN_S = 2.0
RUN_UP_MAX_S = 10.0  # the walk's rate limit reaches any command within ~4 s
SETTLE_S = 1.0  # after the walk has reached the command
RANDOM_COMMAND_S = 2.0
STUCK_S = 30.0  # not walking again this long after a fall: put back on the feet by hand
PUSH_DIRECTIONS_DEG = (0, 45, 90, 135, 180, 225, 270, 315)
PUSH_PHASES = {"early": 0.15, "mid": 0.5, "late": 0.85}  # fraction of single support
PUSH_WATCH_S = 3.0
KICK_WATCH_S = 4.0
WALK_IN_PLACE_S = 1.5  # before a walk-kick, then a random part of two steps more
KICK_CLEAR_M = 0.005  # the ball at least this clear of the standing foot
FRONT_KICK_HALF_BAND_M = 0.02  # front kicks: ball centre within this of the sole's centre line
SIDE_KICK_X_MARGIN_M = 0.02  # side kicks: ball centre this far inside the toe of the swept sole

SETUP = {"robot": "nao", "params": "default"}  # set by run(): robot config and walk preset (a name, or a WalkParams: the tuner's trials)

# options that make the whole bench run in a few seconds (the fault-injection test uses them)
QUICK = {"seconds": 1.0, "random_s": 2.0, "pushes": False, "kicks": False}


def _params() -> WalkParams:
    if isinstance(SETUP["params"], WalkParams):  # a parameter set in memory (sim/batch/tune.py's trials)
        return SETUP["params"]
    return load_walk_params(CONFIGS / "walk" / f"{SETUP['params']}.toml")


def _fallen(world: World) -> bool:
    return world.torso_upright(ROBOT) < 0.7 or world.torso_height(ROBOT) < 0.2


def _near_goal(world: World) -> bool:
    """The torso within GOAL_CLEARANCE_M of a goal's footprint (posts to back frame)."""
    x, y, _ = world.torso_pose(ROBOT)
    px, py = post_centre_x(world.field), post_centre_y(world.field)
    dx = max(px - abs(x), abs(x) - (px + world.field.goal.depth_m), 0.0)
    dy = max(abs(y) - py, 0.0)
    return math.hypot(dx, dy) < GOAL_CLEARANCE_M


def _upright_again(world: World) -> bool:
    return world.torso_upright(ROBOT) > 0.9 and world.torso_height(ROBOT) > 0.25


class Session:
    """One world with the robot's software installed and helpers to drive it through Motion."""

    def __init__(self, world: World, software: InstalledSoftware, params: WalkParams):
        self.world, self.software, self.params = world, software, params

    @property
    def motion(self):
        return self.software[ROBOT].motion

    @property
    def walk(self) -> Walk:
        return self.software[ROBOT].motion.walk

    def alive(self) -> bool:
        """The robot's software has not raised (the world then stops it and records the fault)."""
        return ROBOT in self.world.controllers and not any(rid == ROBOT for _, rid, _, _ in self.world.faults)

    def fell(self, falls_before: int = 0) -> bool:
        return _fallen(self.world) or self.motion.fall_count > falls_before

    def wait(self, until: Callable[[], bool], timeout_s: float) -> bool:
        """Step until `until()` (True), `timeout_s` of sim time, a fall or a fault (False)."""
        for _ in range(round(timeout_s / TICK_S)):
            if until():
                return True
            if not self.alive() or self.fell():
                return False
            self.world.step(1)
        return until()

    def stance_ready(self) -> bool:
        return self.motion.state == "stance" and not self.motion.player.playing

    def start_walk(self, vel) -> str:
        """From the start of the world: stance, walk, velocity, run-up until the walk reached the
        command and settled. '' when walking at the command, else why not."""
        if not self.wait(self.stance_ready, STANCE_TIMEOUT_S):
            return self.why("did not reach the stance")
        self.motion.request("walk")
        self.motion.set_velocity(*vel)
        t0 = self.world.time_s
        reached = self.wait(lambda: self.motion.state == "walk" and self.walk.active()
                            and bool(np.allclose(self.walk.vel_current, self.walk.vel_command)), RUN_UP_MAX_S)
        if not reached:
            return self.why("did not reach the commanded velocity")
        if not self.run_for(max(SETTLE_S, RUN_UP_MIN_S - (self.world.time_s - t0))):
            return self.why("")
        return ""

    def run_for(self, seconds: float) -> bool:
        """Step `seconds` of sim time; False as soon as the robot fell or its software stopped."""
        for _ in range(round(seconds / TICK_S)):
            self.world.step(1)
            if not self.alive() or self.fell():
                return False
        return True

    def why(self, what: str) -> str:
        if not self.alive():
            return "FAULT"
        if self.fell():
            return "FELL"
        return f"STUCK ({what})"


@contextlib.contextmanager
def _session(xy=START_XY_M) -> Iterator[Session]:
    scene = load_scene("single")
    scene.scene.robot = SETUP["robot"]
    params = _params()
    with bench_world(scene) as world:
        world.move_ball(*BALL_AWAY_XY_M)
        world.place_robot(ROBOT, *xy, 0.0)
        with install_software(world, walk_params=params) as software:
            yield Session(world, software, params)


# ---------------------------------------------------------------- patterns
class Tracker:
    """Ground-truth velocity in the robot frame, unwrapped heading and odometry over a window."""

    def __init__(self, s: Session):
        self.s = s
        self.start = s.world.torso_pose(ROBOT)
        self.odo_start = s.walk.odometry.copy()
        self.prev = self.start.copy()
        self.prev_odo = s.walk.odometry[2]
        self.fwd = self.left = 0.0  # m, summed in the torso's heading
        self.heading = self.odo_heading = 0.0  # rad, unwrapped

    def tick(self) -> None:
        now = self.s.world.torso_pose(ROBOT)
        turn = wrap(now[2] - self.prev[2])
        yaw = self.prev[2] + 0.5 * turn
        dx, dy = now[:2] - self.prev[:2]
        self.fwd += math.cos(yaw) * dx + math.sin(yaw) * dy
        self.left += -math.sin(yaw) * dx + math.cos(yaw) * dy
        self.heading += turn
        self.prev = now
        o = self.s.walk.odometry[2]
        self.odo_heading += wrap(o - self.prev_odo)
        self.prev_odo = o

    def result(self, seconds: float) -> dict:
        truth = pose_relative(self.s.world.torso_pose(ROBOT), self.start)
        odo = pose_relative(self.s.walk.odometry, self.odo_start)
        dist = float(np.hypot(*truth[:2]))
        err_m = float(np.hypot(*(odo[:2] - truth[:2])))
        return {"vx": self.fwd / seconds, "vy": self.left / seconds, "va_deg": math.degrees(self.heading) / seconds,
                # per cent of the distance only where the robot went somewhere (not turning on the spot)
                "odo_err_pct": 100.0 * err_m / dist if dist > 0.5 else float("nan"), "odo_err_m": err_m,
                "odo_err_heading_deg": math.degrees(self.odo_heading - self.heading),
                "turned_deg": math.degrees(self.heading)}


def tracking(command, r: dict) -> float:
    """achieved · command / |command|² over the commanded components (0 if the pattern failed)."""
    if r.get("failed"):
        return 0.0
    c = np.asarray(command, float)
    a = np.array([r["vx"], r["vy"], math.radians(r["va_deg"])])
    on = c != 0.0
    return float(a[on] @ c[on] / (c[on] @ c[on]))


def drift(command, r: dict) -> str:
    """Achieved motion the command did not ask for."""
    c = np.asarray(command, float)
    if c[2] != 0.0:
        return f"translation {math.hypot(r['vx'], r['vy']):.3f} m/s"
    u = c[:2] / np.linalg.norm(c[:2])
    across = -u[1] * r["vx"] + u[0] * r["vy"]  # to the left of the commanded direction
    return f"across {across:+.3f} m/s, heading {r['va_deg']:+.1f} deg/s"


def run_pattern(vel, seconds: float) -> dict:
    with _session() as s:
        why = s.start_walk(vel)
        if why:
            return {"failed": why}
        command = s.walk.vel_command.copy()  # as the walk clamped it
        track = Tracker(s)
        t0 = s.world.time_s
        for _ in range(round(seconds / TICK_S)):
            s.world.step(1)
            track.tick()
            if s.fell() or not s.alive():
                return {"failed": s.why(""), "at_s": s.world.time_s - t0}
            if _near_goal(s.world):
                return {"failed": "OBSTRUCTED (came near a goal)", "at_s": s.world.time_s - t0}
        return {"command": command, **track.result(seconds)}


# ---------------------------------------------------------------- random commands
def run_random(seconds: float, seed: int, stop_after_falls: int | None = None) -> dict:
    """Random velocity commands (uniform within the limits), a new one after every 2 s of walking;
    the state machine gets a fallen robot up and the bench asks it to walk on. With
    `stop_after_falls` the run ends (out["stopped"]) once the robot fell more often than that
    (the tuner: a trial whose constraint allows no more falls need not walk on)."""
    rng = np.random.default_rng([seed, 0])
    out = {"falls_truth": 0, "falls_motion": 0, "stuck": 0, "walked_s": 0.0, "sim_s": 0.0, "fault": False,
           "near_goal": False}
    with _session() as s:
        lim = s.params.limits
        command = (0.0, 0.0, 0.0)
        next_command_s = 0.0
        down = False  # ground truth: lying since the last fall
        not_walking_s = 0.0
        falls_motion_done = 0  # fall counts of software replaced after getting stuck
        budget = round((3.0 * seconds + 60.0) / TICK_S)
        for _ in range(budget):
            if out["walked_s"] >= seconds - 1e-9:
                break
            if stop_after_falls is not None and \
                    max(out["falls_truth"], falls_motion_done + s.motion.fall_count) > stop_after_falls:
                out["stopped"] = True
                break
            if not s.alive():
                out["fault"] = True
                break
            m = s.motion
            if m.state == "walk" and s.walk.active():
                not_walking_s = 0.0
                if out["walked_s"] >= next_command_s - 1e-9:
                    command = (rng.uniform(lim.velLimitXBack, lim.velLimitXFwd), rng.uniform(-lim.velLimitY, lim.velLimitY),
                               rng.uniform(-lim.velLimitA, lim.velLimitA))
                    next_command_s += RANDOM_COMMAND_S
                    m.set_velocity(*command)
                out["walked_s"] += TICK_S
            else:
                not_walking_s += TICK_S
                if s.stance_ready() and not down:
                    m.request("walk")
                    m.set_velocity(*command)
                elif not_walking_s > STUCK_S:
                    # the state machine did not get it walking again: back on its feet by hand
                    out["stuck"] += 1
                    falls_motion_done += m.fall_count
                    s.world.place_robot(ROBOT, *s.world.torso_pose(ROBOT)[:2], math.degrees(s.world.torso_pose(ROBOT)[2]))
                    s.software.restart(ROBOT, walk_params=s.params)
                    down, not_walking_s = False, 0.0
            s.world.step(1)
            out["near_goal"] |= _near_goal(s.world)
            if not down and _fallen(s.world):
                down = True
                out["falls_truth"] += 1
            elif down and _upright_again(s.world):
                down = False
        out["falls_motion"] = falls_motion_done + s.motion.fall_count
        out["sim_s"] = s.world.time_s
    return out


# ---------------------------------------------------------------- pushes
def push_trial(direction_deg: float, phase: float, impulse_n_s: float) -> str:
    """'ok' if the robot, walking at the forward limit, survives `impulse_n_s` at `direction_deg`
    from its heading at `phase` of single support of a left-support step; else why not."""
    with _session() as s:
        lim, tm = s.params.limits, s.params.timing
        why = s.start_walk((lim.velLimitXFwd, 0.0, 0.0))
        if why:
            return f"{why} before the push"
        ph = tm.phSingle1 + phase * (tm.phSingle2 - tm.phSingle1)
        window = max(0.1, 2 * TICK_S / tm.tStep)
        at_phase = s.wait(lambda: s.walk.support_leg == 0 and ph <= s.walk.ph < ph + window, 3 * tm.tStep + 0.5)
        if not at_phase:
            return f"{s.why('the gait phase never came')} before the push"
        yaw = s.world.torso_pose(ROBOT)[2] + math.radians(direction_deg)
        s.world.push(ROBOT, (impulse_n_s * math.cos(yaw), impulse_n_s * math.sin(yaw), 0.0))
        falls = s.motion.fall_count
        for _ in range(round(PUSH_WATCH_S / TICK_S)):
            s.world.step(1)
            if s.fell(falls):
                return "FELL"
            if not s.alive():
                return "FAULT"
        return "ok"


def largest_push(direction_deg: float, phase: float, step_n_s: float, limit_n_s: float) -> tuple[float, str]:
    """(largest impulse survived below the first that was not, what happened at that one)."""
    survived, impulse = 0.0, step_n_s
    while impulse <= limit_n_s + 1e-9:
        result = push_trial(direction_deg, phase, impulse)
        if result != "ok":
            return survived, f"{result} at {impulse:.2f}"
        survived = impulse
        impulse += step_n_s
    return survived, f"survived up to the limit {limit_n_s:.2f}"


# ---------------------------------------------------------------- walk-kicks
# where each walk-kick should send the ball: front kicks straight ahead; side kicks sweep the foot
# inward, so the left foot sends the ball to the right (-y) and the right foot to the left
KICK_DIRECTION_DEG = {"front_left": 0.0, "front_right": 0.0, "side_left": -90.0, "side_right": 90.0}
KICK_DIRECTION_TOLERANCE_DEG = 45.0
KICK_MIN_TRAVEL_M = 0.3


def kick_ok(kind: str, k: dict) -> bool:
    """Accepted, the ball travelled at least KICK_MIN_TRAVEL_M within 45° of the intended direction,
    and the kicker is still upright."""
    off = abs((k["direction_deg"] - KICK_DIRECTION_DEG[kind] + 180.0) % 360.0 - 180.0)
    return k["accepted"] and not k["fell"] and k["travel_m"] >= KICK_MIN_TRAVEL_M and off <= KICK_DIRECTION_TOLERANCE_DEG


def sole_geometry(world: World) -> dict:
    """The left sole box in its foot's frame (the ankle): toe and heel x, outer and inner edge y."""
    m = world.model
    g = m.geom(f"{ROBOT}/LSole").id
    (cx, cy, _), (hx, hy, _) = m.geom_pos[g], m.geom_size[g]
    return {"toe": float(cx + hx), "heel": float(cx - hx), "outer": float(cy + hy), "inner": float(hy - cy),
            "centre_y": float(cy)}


def kick_reach(kind: str, p: WalkParams, sole: dict, ball_r: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Ball-centre region ((x min, x max), (y min, y max)) in the kicking foot's frame (ankle;
    x forward, y to the robot's left) from which the walk-kick of `kind` should work, from the walk's
    kick geometry (runtime/motion/walk.py, Walk._kick_step and _move):

    front: the kicking foot steps walkKickVel1 + walkKickVel2 forward (the support foot went
        walkKickVel1 ahead and the kick lands walkKickVel2 ahead of it); the ball lies ahead of
        the toe (KICK_CLEAR_M clear) by at most half that travel, so the toe meets it while fast,
        within ±2 cm of the sole's centre line (the flat toe face; UPenn's 4 cm wide kick band).
    side: the support foot stays level with the kicking foot, which swings sideKickOut outward and
        sideKickX forward, then sweeps inward to sideKickIn; the ball lies ahead of the standing toe
        and at least SIDE_KICK_X_MARGIN_M inside the swept sole's toe, and inward of the foot so that
        the sole's inner edge meets it in the first (faster) half of the sweep and not while the
        foot moves forward (KICK_CLEAR_M clear of the edge's outermost line).
    """
    g = p.geometry
    outward = 1.0 if kind.endswith("left") else -1.0
    x0 = sole["toe"] + ball_r + KICK_CLEAR_M
    if kind.startswith("front"):
        travel = g.walkKickVel1 + g.walkKickVel2
        yc = outward * sole["centre_y"]
        return (x0, x0 - KICK_CLEAR_M + 0.5 * travel), (yc - FRONT_KICK_HALF_BAND_M, yc + FRONT_KICK_HALF_BAND_M)
    # a preset whose side kick reaches less far than the toe (x1 < x0) leaves one spot: the toe's
    x1 = max(x0, g.sideKickX + sole["toe"] - SIDE_KICK_X_MARGIN_M)
    edge_out = g.sideKickOut - sole["inner"]  # the inner edge, outward of the ankle's start line
    edge_mid = 0.5 * (edge_out + g.sideKickIn - sole["inner"])
    inward_min, inward_max = ball_r - edge_out + KICK_CLEAR_M, ball_r - edge_mid  # ball centre inward of the ankle
    ys = sorted((-outward * inward_min, -outward * inward_max))
    return (x0, x1), (ys[0], ys[1])


def _foot_pose(world: World, side: str) -> np.ndarray:
    """Ground truth (x, y, yaw) of a foot (its ankle) in the field."""
    b = world.model.body(f"{ROBOT}/{side}Foot").id
    rot = world.data.xmat[b].reshape(3, 3)
    x, y, _ = world.data.xpos[b]
    return np.array([x, y, math.atan2(rot[1, 0], rot[0, 0])])


def run_kick(kind: str, rng: np.random.Generator) -> dict:
    with _session() as s:
        out = {"accepted": False, "travel_m": 0.0, "direction_deg": float("nan"), "fell": False, "why": ""}
        why = s.start_walk((0.0, 0.0, 0.0))
        if not why and not s.run_for(WALK_IN_PLACE_S + rng.uniform(0.0, 2.0 * s.params.timing.tStep)):
            why = s.why("")
        if why:
            out.update(fell=why == "FELL", why=why)
            return out
        sole = sole_geometry(s.world)
        (x0, x1), (y0, y1) = kick_reach(kind, s.params, sole, s.world.field.ball.radius_m)
        ball_in_foot = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0])
        foot = _foot_pose(s.world, "L" if kind.endswith("left") else "R")
        ball = pose_global(ball_in_foot, foot)
        torso = s.world.torso_pose(ROBOT)
        s.world.move_ball(*ball[:2])
        start = s.world.ball_position()
        out["reach"] = ((x0, x1), (y0, y1))
        out["ball_in_foot_m"] = ball_in_foot[:2]
        out["ball_in_robot_m"] = pose_relative(ball, torso)[:2]
        out["accepted"] = s.motion.walk_kick(kind)
        falls = s.motion.fall_count
        for _ in range(round(KICK_WATCH_S / TICK_S)):
            s.world.step(1)
            if s.fell(falls):
                out["fell"] = True
            if not s.alive():
                out["why"] = "FAULT"
                break
        moved = s.world.ball_position() - start
        out["travel_m"] = float(np.hypot(*moved[:2]))
        out["direction_deg"] = math.degrees(wrap(math.atan2(moved[1], moved[0]) - torso[2]))
        return out


# ---------------------------------------------------------------- the benchmark
def _fmt_speed(r: dict, key: str, absolute: bool = False) -> str:
    if r.get("failed"):
        return r["failed"].split()[0]
    v = abs(r[key]) if absolute else r[key]
    return f"{v:.0f}" if key == "va_deg" else f"{v:.3f}"


def run(seconds: float = 30.0, random_s: float = 300.0, pushes: bool = True, kicks: bool = True,
        robot: str = "nao", params: str = "default", seed: int = 2013, push_step: float = 0.25,
        push_max: float = 6.0, kicks_n: int = 5) -> str:
    """Walk patterns for `seconds` each (tracking, drift, odometry), `random_s` of random commands,
    pushes from 8 directions at 3 gait phases while walking at the forward limit (impulses in
    `push_step` N·s steps up to `push_max`) and `kicks_n` walk-kicks of each kind from a random ball,
    with robot config `robot` (configs/robot) and walk parameters `params` (configs/walk); `seed`
    drives the random commands and ball placements."""
    SETUP.update(robot=robot, params=params)
    lim = _params().limits
    t_start = time.monotonic()
    patterns = {
        "forward": (lim.velLimitXFwd, 0.0, 0.0),
        "backward": (lim.velLimitXBack, 0.0, 0.0),
        "left": (0.0, lim.velLimitY, 0.0),
        "right": (0.0, -lim.velLimitY, 0.0),
        "turn_left": (0.0, 0.0, lim.velLimitA),
        "turn_right": (0.0, 0.0, -lim.velLimitA),
        "diag_left": (0.7 * lim.velLimitXFwd, 0.7 * lim.velLimitY, 0.0),
        "diag_right": (0.7 * lim.velLimitXFwd, -0.7 * lim.velLimitY, 0.0),
    }
    got, track = {}, {}
    for name, vel in patterns.items():
        r = run_pattern(vel, seconds)
        got[name] = r
        cmd = r.get("command", np.asarray(vel))
        track[name] = tracking(cmd, r)
        head = (f"walk {name:10s} command ({cmd[0]:+.2f} m/s, {cmd[1]:+.2f} m/s, {math.degrees(cmd[2]):+.0f} deg/s):")
        if r.get("failed"):
            print(f"{head} {r['failed']}" + (f" {r['at_s']:.1f} s into the {seconds:.0f} s window" if "at_s" in r else "")
                  + "; tracking 0")
            continue
        print(f"{head} achieved vx={r['vx']:+.3f} m/s vy={r['vy']:+.3f} m/s turn={r['va_deg']:+.1f} deg/s; "
              f"tracking {track[name]:.2f}; off-axis {drift(cmd, r)}; falls 0; "
              f"odometry error {r['odo_err_m']:.2f} m "
              + (f"({r['odo_err_pct']:.1f}% of distance), " if math.isfinite(r["odo_err_pct"]) else "(under 0.5 m walked), ") +
              f"heading {r['odo_err_heading_deg']:+.1f} deg of {r['turned_deg']:+.0f} deg turned")
    track_min = min(track.values())
    worst = min(track, key=track.get)
    print(f"walk tracking (achieved / commanded): min {track_min:.2f} ({worst}), max {max(track.values()):.2f} "
          f"({max(track, key=track.get)})  [{time.monotonic() - t_start:.0f} s wall so far]")

    rnd = run_random(random_s, seed)
    falls = max(rnd["falls_truth"], rnd["falls_motion"])
    print(f"walk random commands, a new one every {RANDOM_COMMAND_S:.0f} s of walking: {rnd['walked_s']:.0f} s walked "
          f"of {random_s:.0f} s asked ({rnd['sim_s']:.0f} s of sim time): falls {rnd['falls_truth']} (ground truth), "
          f"{rnd['falls_motion']} (motion state machine), stuck {rnd['stuck']}"
          + (", software FAULT" if rnd["fault"] else "")
          + (", WARNING: came within 1 m of a goal" if rnd["near_goal"] else "") + f"  [{time.monotonic() - t_start:.0f} s wall so far]")

    push_x = push_y = push_min = float("nan")
    if pushes:
        # the control: the same trial without a push (a walk that falls by itself voids the figures)
        control = {name: push_trial(0.0, phase, 0.0) for name, phase in PUSH_PHASES.items()}
        print("walk push control (no push, 3 s watched): " + ", ".join(f"{n} {r}" for n, r in control.items()))
        by_dir = {}
        for d in PUSH_DIRECTIONS_DEG:
            cells = {name: largest_push(d, phase, push_step, push_max) for name, phase in PUSH_PHASES.items()}
            by_dir[d] = min(v for v, _ in cells.values())
            print(f"walk push {d:3d} deg while walking {lim.velLimitXFwd:.2f} m/s: largest survived {by_dir[d]:.2f} N·s "
                  f"(" + ", ".join(f"{n} {v:.2f}: {w}" for n, (v, w) in cells.items()) + ")"
                  f"  [{time.monotonic() - t_start:.0f} s wall so far]")
        push_x, push_y = min(by_dir[0], by_dir[180]), min(by_dir[90], by_dir[270])
        push_min = min(by_dir.values())
        print(f"walk push: sagittal {push_x:.2f} N·s, lateral {push_y:.2f} N·s, weakest {push_min:.2f} N·s "
              f"at {min(by_dir, key=by_dir.get)} deg (0 = from behind, 90 = towards the left)")

    kicks_ok = kicks_total = 0
    if kicks:
        rng = np.random.default_rng([seed, 1])
        for kind in ("front_left", "front_right", "side_left", "side_right"):
            results = [run_kick(kind, rng) for _ in range(kicks_n)]
            oks = [kick_ok(kind, k) for k in results]
            kicks_ok += sum(oks)
            kicks_total += len(results)
            for k, ok in zip(results, oks):
                where = (f"ball at ({k['ball_in_foot_m'][0]:.3f}, {k['ball_in_foot_m'][1]:+.3f}) m from the foot, "
                         f"({k['ball_in_robot_m'][0]:.3f}, {k['ball_in_robot_m'][1]:+.3f}) m from the torso: "
                         if "ball_in_foot_m" in k else "")
                print(f"walk-kick {kind:11s}: {where}accepted={k['accepted']} travel {k['travel_m']:.2f} m direction "
                      f"{k['direction_deg']:+.0f} deg fell={k['fell']}{' ' + k['why'] if k['why'] else ''}: "
                      f"{'ok' if ok else 'FAIL'}")
            travel = [k["travel_m"] for k in results]
            direction = [k["direction_deg"] for k in results]
            reach = next((k["reach"] for k in results if "reach" in k), None)
            if reach is not None:
                (x0, x1), (y0, y1) = reach
                print(f"walk-kick {kind:11s}: reach (ball centre from the kicking ankle) x {x0:.3f}..{x1:.3f} m, "
                      f"y {y0:+.3f}..{y1:+.3f} m")
            print(f"walk-kick {kind:11s}: ok {sum(oks)}/{len(results)}, travel mean {np.mean(travel):.2f} m "
                  f"(min {np.min(travel):.2f}, max {np.max(travel):.2f}), direction mean {np.nanmean(direction):+.0f} deg "
                  f"(min {np.nanmin(direction):+.0f}, max {np.nanmax(direction):+.0f}; want "
                  f"{KICK_DIRECTION_DEG[kind]:+.0f} ± {KICK_DIRECTION_TOLERANCE_DEG:.0f}, >= {KICK_MIN_TRAVEL_M} m)"
                  f"  [{time.monotonic() - t_start:.0f} s wall so far]")

    print(f"walk bench: {time.monotonic() - t_start:.0f} s wall")
    g = got
    return (f"walk fwd={_fmt_speed(g['forward'], 'vx', True)} m/s back={_fmt_speed(g['backward'], 'vx', True)} "
            f"side={_fmt_speed(g['left'], 'vy')} turn={_fmt_speed(g['turn_left'], 'va_deg')} deg/s "
            f"falls_random={falls} push_x={push_x:.2f} N·s push_y={push_y:.2f} N·s"
            + (f" kicks_ok={kicks_ok}/{kicks_total}" if kicks else "")
            + f" track_min={track_min:.2f} push_min={push_min:.2f} N·s")


if __name__ == "__main__":
    print(run())
