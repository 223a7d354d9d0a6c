"""Walk benchmark in MuJoCo physics: speeds (ground truth), falls, odometry error, pushes, walk-kicks.

Every pattern starts from standing in the walk's stance 2 m beside the centre of the field (so
that no pattern walks into a goal). The servo
delay, torque and speed limits of configs/robot/nao.toml stay on. Speeds are measured after a
2 s run-up; odometry error compares the walk's scaled feet-midpoint odometry with the ground
truth displacement of the torso over the same window (per cent of the distance walked, and
degrees for the heading).
"""
from __future__ import annotations

import math

import numpy as np

from runtime.motion.walk import Walk, pose_global, pose_relative
from runtime.motion.walk_params import load_walk_params
from sim.scene import CONFIGS, load_scene
from runtime.nao import JOINT_NAMES
from sim.world import World

ROBOT = "blue1"
RUN_UP_S = 2.0
# Start 2 m off the field's long axis: a 30 s pattern covers up to ~10 m, and walking along the
# axis would run into a goal (at x = ±4.5 m, posts at y = ±0.8 m). The carpet is an infinite plane.
START_XY_M = (0.0, 2.0)
FOOT_TOE_M = 0.11  # the sole's front edge ahead of the ankle (sole box 0.16 m long, centred 0.03 m ahead)
BALL_RADIUS_M = 0.0325
BALL_AWAY_XY_M = (0.0, -20.0)  # the ball far from every path


SETUP = {"robot": "nao", "params": "default"}  # set by run(): robot config and walk preset


def _params():
    return load_walk_params(CONFIGS / "walk" / f"{SETUP['params']}.toml")


def _world() -> World:
    scene = load_scene("single")
    scene.scene.robot = SETUP["robot"]
    return World(scene)


def _walk(world: World) -> Walk:
    return Walk(world.robots[ROBOT], params=_params())


def _stand(world: World, walk: Walk) -> None:
    q = walk.stance_pose_rad()
    world.place_robot(ROBOT, *START_XY_M, 0.0, joints_deg={n: math.degrees(q[i]) for i, n in enumerate(JOINT_NAMES)
                                                       if not n.startswith("Head")})
    world.controllers[ROBOT] = walk.update
    world.step(30)


def _fallen(world: World) -> bool:
    return world.torso_upright(ROBOT) < 0.7 or world.torso_height(ROBOT) < 0.2


class Tracker:
    """Unwrapped ground-truth heading and odometry over a window."""

    def __init__(self, world: World, walk: Walk):
        self.world, self.walk = world, walk
        self.start = world.torso_pose(ROBOT)
        self.odo_start = walk.odometry.copy()
        self.heading = 0.0
        self.odo_heading = 0.0
        self._prev = self.start[2]
        self._prev_odo = walk.odometry[2]

    def tick(self) -> None:
        yaw = self.world.torso_pose(ROBOT)[2]
        self.heading += (yaw - self._prev + math.pi) % (2 * math.pi) - math.pi
        self._prev = yaw
        o = self.walk.odometry[2]
        self.odo_heading += (o - self._prev_odo + math.pi) % (2 * math.pi) - math.pi
        self._prev_odo = o

    def result(self, seconds: float) -> dict:
        truth = pose_relative(self.world.torso_pose(ROBOT), self.start)
        odo = pose_relative(self.walk.odometry, self.odo_start)
        dist = float(np.hypot(*truth[:2]))
        err_m = float(np.hypot(*(odo[:2] - truth[:2])))
        return {"vx": truth[0] / seconds, "vy": truth[1] / seconds, "va_deg": math.degrees(self.heading) / seconds,
                # per cent of the distance only where the robot went somewhere (not turning on the spot)
                "odo_err_pct": 100.0 * err_m / dist if dist > 0.5 else float("nan"), "odo_err_m": err_m,
                "odo_err_heading_deg": math.degrees(self.odo_heading - self.heading),
                "turned_deg": math.degrees(self.heading)}


def run_pattern(vel, seconds: float) -> dict:
    with _world() as world:
        world.move_ball(*BALL_AWAY_XY_M)
        walk = _walk(world)
        _stand(world, walk)
        walk.start()
        walk.set_velocity(*vel)
        world.step(round(RUN_UP_S * 100))
        if _fallen(world):
            return {"fell": True}
        track = Tracker(world, walk)
        for _ in range(round(seconds * 100)):
            world.step(1)
            track.tick()
            if _fallen(world):
                return {"fell": True, "at_s": world.time_s}
        return {"fell": False, **track.result(seconds)}


def run_random(seconds: float, seed: int = 2013) -> tuple[int, float]:
    """Random velocity commands (uniform within the limits) changed every 2 s; a fallen robot is
    counted, stood up again and continues. Returns (falls, seconds walked)."""
    rng = np.random.default_rng(seed)
    lim = _params().limits
    falls = 0
    with _world() as world:
        world.move_ball(*BALL_AWAY_XY_M)
        walk = _walk(world)
        _stand(world, walk)
        walk.start()
        for _ in range(max(1, round(seconds / 2.0))):
            walk.set_velocity(rng.uniform(lim.velLimitXBack, lim.velLimitXFwd), rng.uniform(-lim.velLimitY, lim.velLimitY),
                              rng.uniform(-lim.velLimitA, lim.velLimitA))
            for _ in range(20):
                world.step(10)
                if _fallen(world):
                    falls += 1
                    walk = _walk(world)
                    _stand(world, walk)
                    walk.start()
                    break
    return falls, seconds


def push_survives(impulse_n_s: tuple[float, float, float], speed_m_s: float = 0.15) -> bool:
    with _world() as world:
        world.move_ball(*BALL_AWAY_XY_M)
        walk = _walk(world)
        _stand(world, walk)
        walk.start()
        walk.set_velocity(speed_m_s, 0.0, 0.0)
        world.step(300)
        # push at the start of a left-support step
        while not (walk.support_leg == 0 and walk.ph < 0.05):
            world.step(1)
        world.push(ROBOT, impulse_n_s)
        for _ in range(300):
            world.step(1)
            if _fallen(world):
                return False
        return True


def largest_push(axis: int, step_n_s: float = 0.25, limit_n_s: float = 6.0) -> float:
    survived = 0.0
    impulse = step_n_s
    while impulse <= limit_n_s + 1e-9:
        vec = [0.0, 0.0, 0.0]
        vec[axis] = impulse
        if not push_survives(tuple(vec)):
            break
        survived = impulse
        impulse += step_n_s
    return survived


def run_kick(kind: str) -> dict:
    with _world() as world:
        walk = _walk(world)
        _stand(world, walk)
        walk.start()
        world.step(150)
        foot = walk.u_left if kind.endswith("left") else walk.u_right
        if kind.startswith("front"):  # ball straight ahead of the foot, 3 cm clear of its toe
            ball_in_foot = (FOOT_TOE_M + BALL_RADIUS_M + 0.03, 0.0)
        else:  # side kicks sweep the foot inward: ball ahead of the toe (1 cm clear), in front of its inner half
            inward = -1.0 if kind.endswith("left") else 1.0
            ball_in_foot = (FOOT_TOE_M + BALL_RADIUS_M + 0.01, inward * 0.04)
        # walk frame -> field: re-express around the planned torso, then put that on the true torso
        ball_in_torso = pose_relative(pose_global((*ball_in_foot, 0.0), foot), walk.u_torso)
        ball = pose_global(ball_in_torso, world.torso_pose(ROBOT))[:2]
        world.move_ball(*ball)
        start = world.ball_position()
        accepted = walk.request_kick(kind)
        world.step(400)
        moved = world.ball_position() - start
        return {"accepted": accepted, "travel_m": float(np.hypot(*moved[:2])),
                "direction_deg": math.degrees(math.atan2(moved[1], moved[0])), "fell": _fallen(world)}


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


def run(seconds: float = 30.0, random_s: float = 300.0, pushes: bool = True, kicks: bool = True,
        robot: str = "nao", params: str = "default") -> str:
    """Walk patterns for `seconds` each, `random_s` of random commands, pushes and walk-kicks,
    with robot config `robot` (configs/robot) and walk parameters `params` (configs/walk)."""
    SETUP.update(robot=robot, params=params)
    lim = _params().limits
    patterns = {
        "forward": (lim.velLimitXFwd, 0.0, 0.0),
        "backward": (lim.velLimitXBack, 0.0, 0.0),
        "sideways": (0.0, lim.velLimitY, 0.0),
        "turning": (0.0, 0.0, lim.velLimitA),
        "diagonal": (0.7 * lim.velLimitXFwd, 0.7 * lim.velLimitY, 0.0),
    }
    got = {}
    for name, vel in patterns.items():
        r = run_pattern(vel, seconds)
        got[name] = r
        if r["fell"]:
            print(f"walk {name:9s} command {vel}: FELL")
        else:
            print(f"walk {name:9s} command ({vel[0]:.2f} m/s, {vel[1]:.2f} m/s, {math.degrees(vel[2]):.0f} deg/s): "
                  f"achieved vx={r['vx']:.3f} m/s vy={r['vy']:.3f} m/s turn={r['va_deg']:.1f} deg/s; falls 0; "
                  f"odometry error {r['odo_err_m']:.2f} m ({r['odo_err_pct']:.1f}% of distance), "
                  f"heading {r['odo_err_heading_deg']:.1f} deg of {r['turned_deg']:.0f} deg turned")
    falls, walked = run_random(random_s)
    print(f"walk random commands every 2 s for {walked:.0f} s: falls {falls}")
    push_x = push_y = float("nan")
    if pushes:
        push_x, push_y = largest_push(0), largest_push(1)
        print(f"walk push while walking forward 0.15 m/s: largest survived sagittal {push_x:.2f} N·s, lateral {push_y:.2f} N·s")
    kicks_ok = 0
    if kicks:
        for kind in ("front_left", "front_right", "side_left", "side_right"):
            k = run_kick(kind)
            ok = kick_ok(kind, k)
            kicks_ok += ok
            print(f"walk-kick {kind:11s}: accepted={k['accepted']} ball travel {k['travel_m']:.2f} m direction "
                  f"{k['direction_deg']:.0f} deg (want {KICK_DIRECTION_DEG[kind]:.0f} ± {KICK_DIRECTION_TOLERANCE_DEG:.0f}, "
                  f">= {KICK_MIN_TRAVEL_M} m) fell={k['fell']}: {'ok' if ok else 'FAIL'}")

    def speed(name, key):
        r = got[name]
        return "FELL" if r["fell"] else f"{abs(r[key]):.3f}"

    return (f"walk fwd={speed('forward', 'vx')} m/s back={speed('backward', 'vx')} side={speed('sideways', 'vy')} "
            f"turn={'FELL' if got['turning']['fell'] else format(got['turning']['va_deg'], '.0f')} deg/s "
            f"falls_random={falls} push_x={push_x:.2f} N·s push_y={push_y:.2f} N·s"
            + (f" kicks_ok={kicks_ok}/4" if kicks else ""))


if __name__ == "__main__":
    print(run())
