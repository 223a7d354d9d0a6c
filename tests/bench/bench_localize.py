"""Localization benchmark (issue 14): robots walking seeded random paths on the 2013 field, their
world model's pose estimate measured against the simulator's ground truth every cognition frame,
with oracle percepts and with rendered vision.

World. One world per mode (`--modes oracle,vision`): the 2013 field (scene `single`'s robot
and timestep), `robots` robots (default 3, at most 4: on the project's 2-core machine the
bench is one busy core, 3 robots 2.7 min of CPU for both modes, 4 robots 3.9 min, which took
5.2 min of wall time with other work running; vision's rendering is two thirds of it) whose scene `perception` is the mode, the ball far off the
field (it plays no part). The robots alternate between the teams (blue2, red2,
blue3, red3) so that each starts in its own quarter of the field, at a sideline initialisation
pose of its team (WORLD.md: the filter's two initial clusters): x = defended-goal x / 2 (blue
-2.25, red +2.25) ± 0.3 m, y = -3.0 facing +90 deg or y = +3.0 facing -90 deg; of a team's two
robots one takes each sideline, which one and the x offsets are drawn from `--seed` (default 1,
not a seed anyone tunes on). Their software is `sim.software.install_software` (motion, walk,
cognition with the world model), unchanged; the head stays as the walk leaves it (there is no
head control yet).

Driving (through the motion interface, as behaviour will): once a robot stands (stance) the
bench requests `walk`, and every tick sets the velocity towards its current target with
`Motion.set_velocity`: turning on the spot (up to 1 rad/s) while the target is more than 25 deg
off the heading, else walking forward at 0.8 × velLimitXFwd (slower within 0.5 m) and steering.
The bench steers by the ground truth, not by the estimate, so every filter walks the same paths.
Targets are drawn (seeded per robot) inside |x| <= 3.5 m, |y| <= 2.5 m (1 m inside the goal
lines, so no path comes near a goal's net), 1.5-3 m from the robot and at least 1.5 m from every
other robot's target; a target within 0.3 m is reached and a new one drawn. A robot about to walk
forward with another robot within 0.9 m less than 60 deg off its heading draws a new target more
than 90 deg away from that robot's direction and turns to it (a detour). A
fallen robot gets up by itself (the motion state machine's get-up); the bench requests `walk`
again once it stands. Falls: the larger of the ground-truth count (torso tilted > ~45 deg or
below 0.2 m) and the state machine's `fall_count`.

Kidnap: once per robot (unless `--no-kidnap`), at a seeded time in 40-60 % of the run, the bench
moves the robot by hand (World.place_robot, standing) to a spot inside |x| <= 3 m, |y| <= 2.2 m,
2-4 m from where it was, at least 1 m from the other robots, facing 60-300 deg away from its old
heading, and such that the spot's mirror (-x, -y) lies at least 1.5 m farther from where it was
than the spot itself: on the symmetric field (both goals yellow) the new pose and its mirror fit
every observation alike, and the only thing that tells them apart is how far a hand moves a
robot, so a kidnap to a spot whose mirror is the nearer explanation could not be recovered by
any filter (the world model puts its injected poses on the lost estimate's side for this reason).
Where no such spot exists (e.g. kidnapped from near the centre) the kidnap waits 1 s and tries
again, until 80 % of the run (then that robot has no kidnap, and says so). Recovery time:
from the kidnap until the position error has been < 0.5 m for 2 s on end (the start of that
stretch); a robot that does not get there within the run counts the remaining time and is
reported LOST. The 5 s after a kidnap are left out of the mean and p95 figures and reported on
their own.

Measuring. Every cognition frame (33 Hz) the bench takes the torso's true pose as the frame
sensed it (`World.torso_pose` before the tick: cognition runs first in a tick, on the state of
the previous tick's end) and, if the world model updated in that frame, its estimate
`wcm.robot.pose` right after `software[rid].cognition.world.update()` returned (the bench wraps
that call; the wrapper also times it with time.perf_counter: update_ms). A frame without an
update keeps the last estimate for up to 0.5 s (a skipped camera frame); a frame with no update
for longer (no world model, software stopped by a fault) or with a non-finite estimate counts as
the maximal error: the field's diagonal (10.8 m) and 180 deg (and not flipped). Per
frame: position error (m), heading error |wrap(estimate - truth)|, flipped (position error > 1 m
and the mirrored estimate (-x, -y, heading + 180 deg) lies nearer the true position).

Output: per mode a table with one row per robot and one for all of them, the bars of issue 14
(oracle <= 15 cm and <= 6 deg, vision <= 25 cm and <= 10 deg, update <= 2 ms) with PASS/FAIL,
and the summary line last: `localize oracle_pos_cm= oracle_head_deg= oracle_p95_cm= vision_pos_cm=
vision_head_deg= vision_p95_cm= flipped_pct= kidnap_s= kidnap_lost= falls= update_ms=
update_p95_ms=` (pos/head: mean over the frames of every robot of the mode, kidnap windows
excluded; p95 of the position error; flipped: share of those frames over every mode; kidnap_s:
median recovery time over every kidnap (lost ones count their remaining time); kidnap_lost:
kidnaps not recovered; falls: over every robot and mode; update_ms: mean and p95 over every call
of every mode; a mode not run gives nan).
"""

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
import typer

from harness import bench_world
from runtime.motion.walk import pose_relative, wrap
from runtime.shm.blackboard import Blackboard
from runtime.world.params import load_localization_params
from runtime.world.world_model import READS as WORLD_READS, WorldModel
from sim.scene import BallPlacement, RobotPlacement, SceneConfig, SceneInfo, load_scene
from sim.software import install_software
from sim.world import World

TICK_S = 0.01
MODES = ("oracle", "vision")
ROBOT_ORDER = (("blue", 2), ("red", 2), ("blue", 3), ("red", 3))  # one per quarter of the field
MAX_ROBOTS = len(ROBOT_ORDER)
FIELD_HALF_LENGTH_M, FIELD_HALF_WIDTH_M = 4.5, 3.0  # the 2013 field
MAX_POS_ERR_M = math.hypot(2 * FIELD_HALF_LENGTH_M, 2 * FIELD_HALF_WIDTH_M)  # no estimate
MAX_HEAD_ERR_RAD = math.pi
SIDELINE_X_M = 2.25  # defended-goal x / 2
SIDELINE_Y_M = 3.0
SIDELINE_X_SPREAD_M = 0.3
BALL_AWAY_XY_M = (0.0, 30.0)
TARGET_X_M, TARGET_Y_M = 3.5, 2.5
TARGET_MIN_M = 1.5  # from the robot and from the other robots' targets
TARGET_MAX_M = 3.0  # from the robot (paths of a few metres: turns every ~10-15 s)
TARGET_REACHED_M = 0.3
TURN_FIRST_RAD = math.radians(25.0)
TURN_RATE_RAD_S = 1.0
SPEED_FRACTION = 0.8
AVOID_M, AVOID_CONE_RAD = 0.9, math.radians(60.0)
KIDNAP_WINDOW = (0.4, 0.6)  # share of the run
KIDNAP_MIN_M, KIDNAP_MAX_M, KIDNAP_MIRROR_MARGIN_M, KIDNAP_CLEAR_M = 2.0, 4.0, 1.5, 1.0
KIDNAP_RETRY_S, KIDNAP_LATEST = 1.0, 0.8
KIDNAP_X_M, KIDNAP_Y_M = 3.0, 2.2
KIDNAP_TURN_DEG = (60.0, 300.0)
RECOVERED_M, RECOVERED_HOLD_S = 0.5, 2.0
KIDNAP_EXCLUDE_S = 5.0
STALE_S = 0.5  # a frame without an update keeps the last estimate this long (a skipped frame)
FLIPPED_M = 1.0
BARS = {"oracle": (0.15, 6.0), "vision": (0.25, 10.0)}  # mean position (m), heading (deg)
UPDATE_BAR_MS = 2.0
SEED_STREAM = 0x6C6F63  # "loc"

# options of a run of a few seconds (tests/server/test_bench_faults.py): oracle only
QUICK = {"seconds": 4.0, "modes": "oracle", "robots": 2}
FILTERS = (("pf", "particles"), ("rb", "rao_blackwellized"))
SWEEP = (25, 50, 100, 200)
MATCH_TOLERANCE = 0.05  # rb_n_for_pf_accuracy: mean position error within 5 % of the particle filter's


# ============================================================== pure logic (tests/sim/test_bench_localize.py)
def pose_errors(est: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame (rows of x, y, heading): position error (m), heading error (rad, wrapped,
    absolute) and flipped (position error > 1 m and the mirrored estimate (-x, -y, h + pi) lies
    nearer the true position). A row of `est` with a non-finite value (no estimate that frame)
    is the maximal error, not flipped."""
    est, truth = np.atleast_2d(np.asarray(est, float)), np.atleast_2d(np.asarray(truth, float))
    ok = np.all(np.isfinite(est), axis=1)
    e = np.where(ok[:, None], est, 0.0)
    pos = np.hypot(e[:, 0] - truth[:, 0], e[:, 1] - truth[:, 1])
    head = np.abs((e[:, 2] - truth[:, 2] + np.pi) % (2 * np.pi) - np.pi)
    mirror = np.hypot(-e[:, 0] - truth[:, 0], -e[:, 1] - truth[:, 1])
    flipped = ok & (pos > FLIPPED_M) & (mirror < pos)
    return np.where(ok, pos, MAX_POS_ERR_M), np.where(ok, head, MAX_HEAD_ERR_RAD), flipped


def recovery_time(t: np.ndarray, pos_err: np.ndarray, t_kidnap: float, t_end: float,
                  good_m: float = RECOVERED_M, hold_s: float = RECOVERED_HOLD_S) -> tuple[float, bool]:
    """(seconds from the kidnap until the start of the first stretch of frames with position
    error < good_m lasting hold_s, True), or (t_end - t_kidnap, False) when no such stretch lies
    within the run. Frames before the kidnap do not count."""
    t, err = np.asarray(t, float), np.asarray(pos_err, float)
    start = None
    for ti, ei in zip(t, err):
        if ti < t_kidnap:
            continue
        if ei < good_m:
            if start is None:
                start = ti
            if ti - start >= hold_s - 1e-9:
                return float(start - t_kidnap), True
        else:
            start = None
    return float(t_end - t_kidnap), False


def excluded(t: np.ndarray, kidnaps: list[float], window_s: float = KIDNAP_EXCLUDE_S) -> np.ndarray:
    """Frames within window_s after a kidnap (left out of the mean and p95)."""
    t = np.asarray(t, float)
    mask = np.zeros(len(t), bool)
    for k in kidnaps:
        mask |= (t >= k) & (t < k + window_s)
    return mask


def sideline_starts(n: int, rng: np.random.Generator) -> list[tuple[str, int, tuple[float, float, float]]]:
    """(team, number, pose (x, y, heading deg)) of the first n robots of ROBOT_ORDER at a
    sideline initialisation pose of their team; a team's two robots take both sidelines."""
    sides = {team: list(rng.permutation([-1, 1])) for team in ("blue", "red")}
    out = []
    for team, number in ROBOT_ORDER[:n]:
        side = sides[team].pop()
        x = (-1 if team == "blue" else 1) * SIDELINE_X_M + rng.uniform(-SIDELINE_X_SPREAD_M, SIDELINE_X_SPREAD_M)
        y = side * SIDELINE_Y_M
        out.append((team, number, (float(x), float(y), -90.0 * side)))
    return out


def drive_command(pose: np.ndarray, target: np.ndarray, vx_max: float) -> tuple[float, float, float]:
    """Velocity (vx, vy, va) towards `target` (x, y) from `pose`: turn on the spot while it lies
    more than 25 deg off the heading, else forward (slower within 0.5 m) and steer."""
    rel = pose_relative(np.array([target[0], target[1], 0.0]), pose)
    dist, bearing = math.hypot(rel[0], rel[1]), math.atan2(rel[1], rel[0])
    if abs(bearing) > TURN_FIRST_RAD:
        return 0.0, 0.0, math.copysign(TURN_RATE_RAD_S, bearing)
    vx = min(vx_max, 0.05 + 0.4 * dist)
    return vx, 0.0, float(np.clip(1.5 * bearing, -0.5, 0.5))


def _mean(v) -> float:
    return float(np.mean(v)) if len(v) else float("nan")


def _p95(v) -> float:
    return float(np.percentile(v, 95)) if len(v) else float("nan")


# ============================================================== one robot's run
@dataclass
class Track:
    """What the bench records about one robot."""

    rid: str
    start: tuple[float, float, float]
    has_world_model: bool = False
    updates: int = 0
    last_pose: np.ndarray | None = None
    last_update_t: float | None = None
    update_s: list = field(default_factory=list)
    t: list = field(default_factory=list)
    truth: list = field(default_factory=list)
    est: list = field(default_factory=list)
    kidnap_t: float | None = None
    wanted_kidnap: bool = False
    kidnap_from: tuple | None = None
    kidnap_to: tuple | None = None
    target: np.ndarray | None = None
    targets_reached: int = 0
    detours: int = 0
    walked_m: float = 0.0
    prev_xy: np.ndarray | None = None
    falls_truth: int = 0
    down: bool = False
    falls_motion: int = 0
    status_updates: int | None = None  # the world model's own count (wcm.status.updates) at the end
    variants: dict = field(default_factory=dict)  # --compare: name -> Shadow

    @property
    def falls(self) -> int:
        return max(self.falls_truth, self.falls_motion)


@dataclass
class Shadow:
    """--compare: a second world model of a robot, with another filter, on a shadow blackboard."""

    name: str          # e.g. rb100
    kind: str          # particles | rao_blackwellized
    n: int
    world: WorldModel
    update_s: list = field(default_factory=list)
    est: list = field(default_factory=list)


def variant_params(kind: str, n: int):
    """localization.toml with filter `kind` at n particles / hypotheses."""
    p = load_localization_params()
    if kind == "particles":
        return p.model_copy(update={"filter": "particles", "filter_by_robot": {}, "n": n})
    rb = p.rao_blackwellized.model_copy(update={"n": n})
    return p.model_copy(update={"filter": kind, "filter_by_robot": {}, "rao_blackwellized": rb})


def add_shadows(track: Track, software, seed: int, index: int, sweep: tuple[int, ...]) -> Blackboard:
    """--compare: one shadow world model per filter and n of `sweep`, on one shadow blackboard
    (its own seeded RNG each). Before they update, the tables the world model reads are copied
    from the robot's blackboard, so every model sees the same percepts, odometry and game state."""
    wm = software.cognition.world
    shadow = Blackboard(f"{track.rid}-compare", namespace=software.blackboard.namespace, tables=[t for t in WORLD_READS if t in software.blackboard])
    for k, (short, kind) in enumerate(FILTERS):
        for n in sweep:
            model = WorldModel(f"{track.rid}-{short}{n}", wm.body, shadow, wm.field, params=variant_params(kind, n),
                               rng=np.random.default_rng([seed, SEED_STREAM, index, k, n]), color=wm.color,
                               player=wm.player)
            track.variants[f"{short}{n}"] = Shadow(f"{short}{n}", kind, n, model)
    return shadow


def _wrap_update(track: Track, software, shadow: Blackboard | None = None) -> None:
    """Time the world model's per-frame update and keep its estimate (wcm.robot.pose) after it;
    with a shadow blackboard, then update (and time) every shadow world model on the same input."""
    cognition = software.cognition
    wm = getattr(cognition, "world", None) if cognition is not None else None
    if wm is None or not callable(getattr(wm, "update", None)):
        return
    board = software.blackboard
    original = wm.update
    copied = [t for t in WORLD_READS if shadow is not None and t in board and t in shadow]

    def update(*args, **kwargs):
        t0 = time.perf_counter()
        result = original(*args, **kwargs)
        track.update_s.append(time.perf_counter() - t0)
        track.updates += 1
        track.last_pose = (np.array(board["wcm.robot"].read()["pose"], float)
                           if board is not None and "wcm.robot" in board else None)
        for table in copied:
            shadow[table].write_raw(board[table].read_raw())
        for v in track.variants.values():
            t0 = time.perf_counter()
            v.world.update()
            v.update_s.append(time.perf_counter() - t0)
        return result

    wm.update = update
    track.has_world_model = True


def _fallen(world: World, rid: str) -> bool:
    return world.torso_upright(rid) < 0.7 or world.torso_height(rid) < 0.2


def _upright_again(world: World, rid: str) -> bool:
    return world.torso_upright(rid) > 0.9 and world.torso_height(rid) > 0.25


def _new_target(track: Track, tracks: dict[str, Track], pose: np.ndarray, rng: np.random.Generator,
                away_from: float | None = None) -> np.ndarray:
    """A random target 1.5-3 m from the robot inside the target area, 1.5 m from the other robots'
    targets; with `away_from` (a field direction, rad) more than 90 deg from it."""
    others = [o.target for o in tracks.values() if o is not track and o.target is not None]
    candidate = None
    for _ in range(500):
        candidate = np.array([rng.uniform(-TARGET_X_M, TARGET_X_M), rng.uniform(-TARGET_Y_M, TARGET_Y_M)])
        d = math.dist(candidate, pose[:2])
        direction = math.atan2(candidate[1] - pose[1], candidate[0] - pose[0])
        if (TARGET_MIN_M <= d <= TARGET_MAX_M and all(math.dist(candidate, o) >= TARGET_MIN_M for o in others)
                and (away_from is None or abs(wrap(direction - away_from)) > math.pi / 2)):
            break
    return candidate


def kidnap_spot_ok(old_xy, new_xy, others_xy=()) -> bool:
    """A kidnap from old_xy to new_xy: 2-4 m, the mirror of the new spot at least 1.5 m farther
    from the old one than the new spot itself, 1 m clear of the other robots."""
    d = math.dist(new_xy, old_xy)
    d_mirror = math.dist((-new_xy[0], -new_xy[1]), old_xy)
    return (KIDNAP_MIN_M <= d <= KIDNAP_MAX_M and d_mirror >= d + KIDNAP_MIRROR_MARGIN_M
            and all(math.dist(new_xy, o) >= KIDNAP_CLEAR_M for o in others_xy))


def _kidnap_spot(world: World, track: Track, tracks: dict[str, Track],
                 rng: np.random.Generator) -> tuple[float, float, float] | None:
    x0, y0, h0 = world.torso_pose(track.rid)
    others = [world.torso_pose(o.rid)[:2] for o in tracks.values() if o is not track]
    for _ in range(1000):
        x, y = rng.uniform(-KIDNAP_X_M, KIDNAP_X_M), rng.uniform(-KIDNAP_Y_M, KIDNAP_Y_M)
        if kidnap_spot_ok((x0, y0), (x, y), others):
            heading = math.degrees(h0) + rng.uniform(*KIDNAP_TURN_DEG)
            return float(x), float(y), float((heading + 180.0) % 360.0 - 180.0)
    return None


def _drive(world: World, software, track: Track, tracks: dict[str, Track], rng: np.random.Generator) -> None:
    rid = track.rid
    if rid not in software or not software.running(rid):
        return
    motion = software[rid].motion
    pose = world.torso_pose(rid)
    if track.target is None or math.dist(track.target, pose[:2]) < TARGET_REACHED_M:
        if track.target is not None:
            track.targets_reached += 1
        track.target = _new_target(track, tracks, pose, rng)
    if motion.state != "walk":
        if motion.state == "stance" and not motion.player.playing:
            motion.request("walk")
            motion.set_velocity(0.0, 0.0, 0.0)
        return
    vx_max = SPEED_FRACTION * software[rid].walk.p.limits.velLimitXFwd
    command = drive_command(pose, track.target, vx_max)
    if command[0] > 0.0:  # walking forward: is another robot in the way?
        for o in tracks.values():
            other = world.torso_pose(o.rid)
            rel = pose_relative(other, pose)
            if o is not track and math.hypot(rel[0], rel[1]) < AVOID_M and abs(math.atan2(rel[1], rel[0])) < AVOID_CONE_RAD:
                track.detours += 1
                track.target = _new_target(track, tracks, pose, rng,
                                           away_from=math.atan2(other[1] - pose[1], other[0] - pose[0]))
                command = drive_command(pose, track.target, vx_max)
                break
    motion.set_velocity(*command)


def run_mode(mode: str, seconds: float, n_robots: int, seed: int, kidnap: bool,
             sweep: tuple[int, ...] = ()) -> list[Track]:
    """One world with n_robots robots perceiving with `mode`, driven and measured for `seconds`;
    with `sweep` each robot also carries shadow world models (both filters, each n)."""
    rng = np.random.default_rng([seed, SEED_STREAM])
    starts = sideline_starts(n_robots, rng)
    base = load_scene("single").scene
    scene = SceneConfig(
        scene=SceneInfo(name="localize", description=f"bench localize, {mode}", field="spl2013", robot=base.robot,
                        timestep_s=base.timestep_s, seed=seed, perception=mode),
        ball=BallPlacement(position_m=BALL_AWAY_XY_M),
        robots=[RobotPlacement(team=team, number=number, pose=pose) for team, number, pose in starts])
    steps = round(seconds / TICK_S)
    shadows: list[Blackboard] = []
    with bench_world(scene) as world, install_software(world) as software:
        tracks = {p.robot_id: Track(p.robot_id, tuple(p.pose)) for p in scene.robots}
        rngs = {rid: np.random.default_rng([seed, SEED_STREAM, k]) for k, rid in enumerate(tracks)}
        for k, (rid, track) in enumerate(tracks.items()):
            shadow = None
            if sweep and software[rid].cognition is not None:
                shadow = add_shadows(track, software[rid], seed, k, sweep)
                shadows.append(shadow)
            _wrap_update(track, software[rid], shadow)
            if kidnap:
                track.wanted_kidnap = True
                track.kidnap_t = round(rngs[rid].uniform(*KIDNAP_WINDOW) * seconds / TICK_S) * TICK_S
        period = max((software[rid].cognition.period_ticks for rid in tracks if software[rid].cognition), default=3)
        for _ in range(steps):
            now = world.time_s
            for rid, track in tracks.items():
                if track.kidnap_t is not None and track.kidnap_to is None and now >= track.kidnap_t - 1e-9:
                    spot = _kidnap_spot(world, track, tracks, rngs[rid])
                    if spot is not None:
                        track.kidnap_from = tuple(float(v) for v in world.torso_pose(rid))
                        track.kidnap_to = spot
                        world.place_robot(rid, *spot)
                        track.target = None
                        track.prev_xy = None
                    elif now + KIDNAP_RETRY_S <= KIDNAP_LATEST * seconds:
                        track.kidnap_t = round((now + KIDNAP_RETRY_S) / TICK_S) * TICK_S
                    else:
                        track.kidnap_t = None  # no spot: no kidnap for this robot
                _drive(world, software, track, tracks, rngs[rid])
            frame = world.tick % period == 0
            if frame:
                before = {rid: (world.torso_pose(rid), tr.updates) for rid, tr in tracks.items()}
            world.step(1)
            for rid, track in tracks.items():
                if frame:
                    truth, n = before[rid]
                    if track.updates > n:
                        track.last_update_t = now
                    fresh = track.last_update_t is not None and now - track.last_update_t <= STALE_S + 1e-9
                    est = track.last_pose if fresh else None
                    track.t.append(now)
                    track.truth.append(truth)
                    track.est.append(est if est is not None else np.full(3, np.nan))
                    for v in track.variants.values():
                        v.est.append(np.array(v.world.pose, float) if fresh else np.full(3, np.nan))
                xy = world.torso_pose(rid)[:2]
                if track.prev_xy is not None:
                    track.walked_m += float(np.hypot(*(xy - track.prev_xy)))
                track.prev_xy = xy
                if not track.down and _fallen(world, rid):
                    track.down = True
                    track.falls_truth += 1
                elif track.down and _upright_again(world, rid):
                    track.down = False
        for rid, track in tracks.items():
            track.falls_motion = software[rid].motion.fall_count
            board = software[rid].blackboard
            if board is not None and "wcm.status" in board:
                track.status_updates = int(board["wcm.status"].read()["updates"])
    for shadow in shadows:
        shadow.close()
    return tracks


# ============================================================== figures
@dataclass
class Figures:
    frames: int = 0
    missing: int = 0
    pos: np.ndarray = field(default_factory=lambda: np.zeros(0))  # kidnap windows excluded
    head: np.ndarray = field(default_factory=lambda: np.zeros(0))
    flipped: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    after_kidnap: np.ndarray = field(default_factory=lambda: np.zeros(0))  # position error in the windows
    kidnap_s: list = field(default_factory=list)
    kidnap_ok: list = field(default_factory=list)
    update_s: list = field(default_factory=list)
    falls: int = 0

    def add(self, other: "Figures") -> "Figures":
        return Figures(self.frames + other.frames, self.missing + other.missing,
                       np.concatenate([self.pos, other.pos]), np.concatenate([self.head, other.head]),
                       np.concatenate([self.flipped, other.flipped]),
                       np.concatenate([self.after_kidnap, other.after_kidnap]),
                       self.kidnap_s + other.kidnap_s, self.kidnap_ok + other.kidnap_ok,
                       self.update_s + other.update_s, self.falls + other.falls)


def figures(track: Track, t_end: float) -> Figures:
    t = np.array(track.t, float)
    if len(t) == 0:
        return Figures(falls=track.falls, update_s=list(track.update_s))
    est, truth = np.array(track.est, float), np.array(track.truth, float)
    pos, head, flipped = pose_errors(est, truth)
    kidnaps = [track.kidnap_t] if track.kidnap_to is not None else []
    out_mask = excluded(t, kidnaps)
    f = Figures(frames=len(t), missing=int(np.sum(~np.all(np.isfinite(est), axis=1))),
                pos=pos[~out_mask], head=head[~out_mask], flipped=flipped[~out_mask], after_kidnap=pos[out_mask],
                update_s=list(track.update_s), falls=track.falls)
    for k in kidnaps:
        s, ok = recovery_time(t, pos, k, t_end)
        f.kidnap_s.append(s)
        f.kidnap_ok.append(ok)
    return f


def _f(v: float, nd: int = 1) -> str:
    return "nan" if v is None or not np.isfinite(v) else f"{v:.{nd}f}"


def _verdict(value: float, bar: float) -> str:
    return "PASS" if np.isfinite(value) and value <= bar else "FAIL"


HEADER = (f"{'robot':7s} {'start (x, y, deg)':>20s} {'frames':>6s} {'no est':>6s} {'pos cm':>7s} {'p95 cm':>7s} "
          f"{'head deg':>8s} {'flip %':>6s} {'kidnap at':>9s} {'recovery':>9s} {'5s after cm':>11s} {'falls':>5s} "
          f"{'upd ms':>6s} {'p95 ms':>6s} {'walked m':>8s} {'targets':>7s} {'detours':>7s}")


def _row(name: str, start: str, f: Figures, kidnap_at: str, walked: str, targets: str, detours: str) -> str:
    upd = np.array(f.update_s) * 1000.0
    if f.kidnap_s:
        rec = " ".join(f"{s:.1f}s" if ok else f"LOST{s:.0f}s" for s, ok in zip(f.kidnap_s, f.kidnap_ok))
        rec = rec if len(f.kidnap_s) == 1 else f"{np.median(f.kidnap_s):.1f}s med"
    else:
        rec = "-"
    missing = f"{100.0 * f.missing / f.frames:.0f}%" if f.frames else "-"
    return (f"{name:7s} {start:>20s} {f.frames:6d} {missing:>6s} {_f(100 * _mean(f.pos)):>7s} {_f(100 * _p95(f.pos)):>7s} "
            f"{_f(math.degrees(_mean(f.head)) if len(f.head) else float('nan')):>8s} "
            f"{_f(100 * _mean(f.flipped)):>6s} {kidnap_at:>9s} {rec:>9s} {_f(100 * _mean(f.after_kidnap)):>11s} "
            f"{f.falls:5d} {_f(_mean(upd), 2):>6s} {_f(_p95(upd), 2):>6s} {walked:>8s} {targets:>7s} {detours:>7s}")


def report_mode(mode: str, tracks: dict[str, Track], seconds: float, wall_s: float, cpu_s: float) -> Figures:
    print(f"localize {mode}: {len(tracks)} robots, {seconds:g} s each, {wall_s:.0f} s wall, {cpu_s:.0f} s CPU "
          f"(estimate against ground truth every cognition frame; 'no est' = frames without a world-model "
          f"update, counted as {MAX_POS_ERR_M * 100:.0f} cm / 180 deg)")
    print(HEADER)
    total = Figures()
    for rid, track in tracks.items():
        f = figures(track, seconds)
        total = total.add(f)
        x, y, h = track.start
        kidnap_at = f"{track.kidnap_t:.1f}s" if track.kidnap_to is not None else "-"
        print(_row(rid, f"({x:+.2f}, {y:+.1f}, {h:+.0f})", f, kidnap_at, f"{track.walked_m:.1f}",
                   str(track.targets_reached), str(track.detours)))
        if not track.has_world_model:
            print(f"localize {mode} {rid}: NO WORLD MODEL (software[{rid!r}].cognition.world missing): "
                  f"every frame counts as the maximal error")
        if track.status_updates is not None and track.status_updates != track.updates:
            print(f"localize {mode} {rid}: WARNING: the world model counts {track.status_updates} updates "
                  f"(wcm.status.updates), the bench's wrapper of cognition.world.update saw {track.updates}")
        if track.kidnap_to is None and track.wanted_kidnap:
            print(f"localize {mode} {rid}: NOT KIDNAPPED: no kidnap spot found (see the module's docstring)")
        if track.kidnap_to is not None:
            (fx, fy, fh), (tx, ty, th) = track.kidnap_from, track.kidnap_to
            print(f"localize {mode} {rid}: kidnapped at {track.kidnap_t:.1f} s from ({fx:+.2f}, {fy:+.2f}, "
                  f"{math.degrees(fh):+.0f} deg) to ({tx:+.2f}, {ty:+.2f}, {th:+.0f} deg)")
    print(_row("all", "", total, "", f"{sum(t.walked_m for t in tracks.values()):.1f}",
               str(sum(t.targets_reached for t in tracks.values())), str(sum(t.detours for t in tracks.values()))))
    bar_pos, bar_head = BARS[mode]
    pos_cm, head_deg = 100 * _mean(total.pos), math.degrees(_mean(total.head)) if len(total.head) else float("nan")
    upd = 1000.0 * _mean(total.update_s)
    print(f"localize {mode} bars (issue 14): position mean {_f(pos_cm)} cm <= {bar_pos * 100:.0f}: "
          f"{_verdict(pos_cm, bar_pos * 100)}; heading mean {_f(head_deg)} deg <= {bar_head:.0f}: "
          f"{_verdict(head_deg, bar_head)}; update {_f(upd, 2)} ms <= {UPDATE_BAR_MS:g}: {_verdict(upd, UPDATE_BAR_MS)}")
    return total


def compare_figures(tracks: dict[str, Track], seconds: float) -> dict[str, Figures]:
    """--compare: per shadow variant (pf25, rb100, ...) its figures over every robot."""
    out: dict[str, Figures] = {}
    for track in tracks.values():
        for name, v in track.variants.items():
            f = figures(dataclasses.replace(track, est=v.est, update_s=v.update_s, variants={}), seconds)
            out[name] = out[name].add(f) if name in out else f
    return out


COMPARE_HEADER = (f"{'filter':7s} {'n':>4s} {'pos cm':>7s} {'p95 cm':>7s} {'head deg':>8s} {'flip %':>6s} "
                  f"{'recovery':>9s} {'lost':>4s} {'5s after cm':>11s} {'upd ms':>6s} {'p95 ms':>6s}")


def _compare_row(name: str, f: Figures) -> str:
    upd = np.array(f.update_s) * 1000.0
    head = math.degrees(_mean(f.head)) if len(f.head) else float("nan")
    rec = f"{np.median(f.kidnap_s):.1f}s" if f.kidnap_s else "-"
    kind = "particles" if name.startswith("pf") else "RB"
    return (f"{kind:7s} {name[2:]:>4s} {_f(100 * _mean(f.pos)):>7s} {_f(100 * _p95(f.pos)):>7s} {_f(head):>8s} "
            f"{_f(100 * _mean(f.flipped)):>6s} {rec:>9s} {sum(not ok for ok in f.kidnap_ok):4d} "
            f"{_f(100 * _mean(f.after_kidnap)):>11s} {_f(_mean(upd), 2):>6s} {_f(_p95(upd), 2):>6s}")


def report_compare(mode: str, results: dict[str, Figures]) -> None:
    print(f"localize compare {mode}: both filters on the same percepts (shadow world models), per n "
          f"(particles / heading hypotheses); recovery: median over the kidnaps")
    print(COMPARE_HEADER)
    for name in sorted(results, key=lambda k: (k[:2], int(k[2:]))):
        print(_compare_row(name, results[name]))


def compare_summary(per_mode: dict[str, dict[str, Figures]], sweep: tuple[int, ...], pf_n: int, rb_n: int) -> str:
    """The last line of --compare: the particle filter at its configured n against the paper's
    filter at its configured n, over every mode; rb_n_for_pf_accuracy: the smallest n of the
    sweep at which the paper's filter's mean position error is within 5 % of the particle
    filter's (nan if none)."""
    every: dict[str, Figures] = {}
    for results in per_mode.values():
        for name, f in results.items():
            every[name] = every[name].add(f) if name in every else f

    def keys(short: str, n: int) -> str:
        f = every[f"{short}{n}"]
        head = math.degrees(_mean(f.head)) if len(f.head) else float("nan")
        kid = float(np.median(f.kidnap_s)) if f.kidnap_s else float("nan")
        return (f"{short}_pos_cm={_f(100 * _mean(f.pos))} {short}_p95_cm={_f(100 * _p95(f.pos))} "
                f"{short}_head_deg={_f(head)} {short}_flipped_pct={_f(100 * _mean(f.flipped))} "
                f"{short}_kidnap_s={_f(kid)} {short}_kidnap_lost={sum(not ok for ok in f.kidnap_ok)} "
                f"{short}_ms={_f(1000 * _mean(f.update_s), 2)}")

    target = _mean(every[f"pf{pf_n}"].pos) * (1 + MATCH_TOLERANCE)
    match = next((n for n in sorted(sweep) if _mean(every[f"rb{n}"].pos) <= target), float("nan"))
    return (f"localize_compare modes={','.join(per_mode)} pf_n={pf_n} rb_n={rb_n} {keys('pf', pf_n)} "
            f"{keys('rb', rb_n)} rb_n_for_pf_accuracy={match}")


def run(seconds: float = 60.0, modes: str = "oracle,vision", robots: int = 3, seed: int = 1,
        kidnap: bool = True, compare: bool = False, sweep: str = "25,50,100,200") -> str:
    """Robots (`robots`, 1-4, alternating blue and red) walking seeded random paths (`seed`) for
    `seconds` from a sideline initialisation pose, with each perception of `modes` (oracle,
    vision), kidnapped once each: the world model's position and heading error against ground
    truth every cognition frame, time flipped to the mirrored pose, kidnap recovery time, falls
    and the world model's update time. With `compare`, every robot also carries shadow world
    models fed the same input, the particle filter and the paper's Rao-Blackwellized filter at
    each n of `sweep` (and at the n of localization.toml): their figures side by side, and the
    last line `localize_compare ...`."""
    wanted = [m.strip() for m in modes.split(",") if m.strip()]
    bad = [m for m in wanted if m not in MODES]
    if bad or not wanted:
        raise typer.BadParameter(f"{', '.join(bad) or 'nothing given'}: give a comma-separated list of "
                                 f"{', '.join(MODES)}", param_hint="--modes")
    if not 1 <= robots <= MAX_ROBOTS:
        raise typer.BadParameter(f"{robots}: must be 1 to {MAX_ROBOTS}", param_hint="--robots")
    if seconds <= 0:
        raise typer.BadParameter(f"{seconds:g}: must be > 0", param_hint="--seconds")
    ns: tuple[int, ...] = ()
    if compare:
        try:
            ns = tuple(int(v) for v in sweep.split(",") if v.strip())
        except ValueError:
            ns = ()
        if not ns or any(not 1 <= n <= 1000 for n in ns):
            raise typer.BadParameter(f"{sweep!r}: give a comma-separated list of n, each 1 to 1000",
                                     param_hint="--sweep")
        config = load_localization_params()
        pf_n, rb_n = config.n, config.rao_blackwellized.n
        ns = tuple(sorted(set(ns) | {pf_n, rb_n}))
    t_start, c_start = time.monotonic(), time.process_time()
    results: dict[str, Figures] = {}
    compared: dict[str, dict[str, Figures]] = {}
    for mode in wanted:
        t0, c0 = time.monotonic(), time.process_time()
        tracks = run_mode(mode, seconds, robots, seed, kidnap, ns)
        results[mode] = report_mode(mode, tracks, seconds, time.monotonic() - t0, time.process_time() - c0)
        if compare:
            compared[mode] = compare_figures(tracks, seconds)
            report_compare(mode, compared[mode])
    every = Figures()
    for f in results.values():
        every = every.add(f)
    print(f"localize bench: {time.monotonic() - t_start:.0f} s wall, {time.process_time() - c_start:.0f} s CPU")

    def mode_keys(mode: str) -> str:
        f = results.get(mode)
        if f is None:
            return f"{mode}_pos_cm=nan {mode}_head_deg=nan {mode}_p95_cm=nan"
        head = math.degrees(_mean(f.head)) if len(f.head) else float("nan")
        return f"{mode}_pos_cm={_f(100 * _mean(f.pos))} {mode}_head_deg={_f(head)} {mode}_p95_cm={_f(100 * _p95(f.pos))}"

    kidnap_s = float(np.median(every.kidnap_s)) if every.kidnap_s else float("nan")
    upd = np.array(every.update_s) * 1000.0
    line = (f"localize {mode_keys('oracle')} {mode_keys('vision')} flipped_pct={_f(100 * _mean(every.flipped))} "
            f"kidnap_s={_f(kidnap_s)} kidnap_lost={sum(not ok for ok in every.kidnap_ok)} falls={every.falls} "
            f"update_ms={_f(_mean(upd), 2)} update_p95_ms={_f(_p95(upd), 2)}")
    if not compare:
        return line
    print(line)
    return compare_summary(compared, ns, pf_n, rb_n)


if __name__ == "__main__":
    print(run())
