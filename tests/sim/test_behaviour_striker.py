"""Scenario (issue 15): a striker 2 m from the ball reaches it and kicks it toward the opponent goal.

Real MuJoCo physics, the robot's whole software (cognition on oracle percepts with the world model,
Game -> Body -> Head FSMs, motion and walk), started in playing with our kick-off. The ball lies at
(-0.5, 0), 5 m from the attacked goal's posts, so the post-distance rule picks the standing kick.
Seeds move the robot's start (x, y, heading) and every noise stream; the test holds for each.
"""
import math

import numpy as np
import pytest

from sim.scene import BallPlacement, RobotPlacement, SceneConfig, SceneInfo, load_scene
from sim.software import install_software
from sim.world import World

BALL = (-0.5, 0.0)
GOAL = (4.5, 0.0)
CONE_DEG = 25.0       # the ball's travel direction within this of the line ball -> goal centre
MIN_TRAVEL_M = 1.0
SIM_LIMIT_S = 40.0


def striker_scene(seed: int) -> SceneConfig:
    rng = np.random.default_rng([seed, 0x737472])
    heading = rng.uniform(-30.0, 30.0)
    # 2 m from the ball, from behind-ish: bearing from the ball within +-20 deg of straight back
    a = math.radians(180.0 + rng.uniform(-20.0, 20.0))
    x, y = BALL[0] + 2.0 * math.cos(a), BALL[1] + 2.0 * math.sin(a)
    base = load_scene("single").scene
    return SceneConfig(
        scene=SceneInfo(name="striker", description="behaviour test: striker", field="spl2013", robot=base.robot,
                        timestep_s=base.timestep_s, seed=seed, perception="oracle", behaviour=True),
        ball=BallPlacement(position_m=BALL),
        robots=[RobotPlacement(team="blue", number=2, pose=(x, y, heading))])


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_striker_reaches_the_ball_and_kicks_it_toward_the_goal(seed):
    scene = striker_scene(seed)
    with World(scene) as world, install_software(world) as software:
        rid = scene.robots[0].robot_id
        body = software[rid].behaviour.fsms["body"]
        entered = []
        body.listeners.append(lambda fsm, tr: entered.append(tr.target))
        b0 = world.ball_position()[:2].copy()
        kicked_at = None
        while world.time_s < SIM_LIMIT_S:
            world.step(10)
            assert not world.faults, world.faults
            if kicked_at is None and body.state in ("bodyKick", "bodyWalkKick"):
                kicked_at = world.time_s
            if kicked_at is not None and body.state not in ("bodyKick", "bodyWalkKick") \
                    and np.linalg.norm(world.ball_velocity()[:2]) < 0.05:
                break
        d = world.ball_position()[:2] - b0
        travel = float(np.hypot(*d))
        to_goal = math.atan2(GOAL[1] - b0[1], GOAL[0] - b0[0])
        err = abs(math.degrees((math.atan2(d[1], d[0]) - to_goal + math.pi) % (2 * math.pi) - math.pi))
        assert kicked_at is not None, f"never kicked; states entered: {entered}"
        assert "bodyApproach" in entered
        assert travel >= MIN_TRAVEL_M, f"ball moved {travel:.2f} m; states: {entered}"
        assert err <= CONE_DEG, f"ball went {err:.0f} deg off the goal direction"
        assert world.torso_upright(rid) > 0.9 and software[rid].motion.fall_count == 0, "the striker fell"
