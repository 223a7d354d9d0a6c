"""The robots' software on the simulated robots: motion state machine with the walk plugged in."""
import uuid

import numpy as np
import pytest

from sim.publish import ShmPublisher
from sim.software import install_software
from sim.world import World


@pytest.fixture
def walker():
    ns = f"t{uuid.uuid4().hex[:8]}"
    with World("single") as world, ShmPublisher(world, ns), install_software(world, ns) as software:
        world.move_ball(3.0, 3.0)
        yield world, software["blue1"]


def test_walks_again_after_standing_in_between(walker):
    world, robot = walker
    world.step(100)
    for _ in range(2):  # walk, stand, walk again: the second walk must not be a stale plan
        start = world.torso_pose("blue1")[0]
        robot.motion.request("walk")
        robot.motion.set_velocity(0.15, 0.0, 0.0)
        world.step(400)
        assert robot.motion.state == "walk"
        assert world.torso_pose("blue1")[0] - start > 0.2
        robot.motion.request("stance")
        world.step(150)
        assert robot.motion.state == "stance" and not robot.walk.active()
    assert world.torso_upright("blue1") > 0.95
    assert np.all(np.isfinite(robot.walk.odometry))


def test_walks_again_after_a_fall_and_get_up(walker):
    world, robot = walker
    world.step(100)
    robot.motion.request("walk")
    robot.motion.set_velocity(0.15, 0.0, 0.0)
    world.step(200)
    world.push("blue1", (-4.0, 0.0, 0.0))  # knocked onto its back while walking
    for _ in range(40):
        world.step(50)
        if robot.motion.standup_count and robot.motion.state == "stance":
            break
    assert robot.motion.fall_count >= 1 and robot.motion.state == "stance", robot.motion.history
    start = world.torso_pose("blue1")
    robot.motion.request("walk")
    robot.motion.set_velocity(0.15, 0.0, 0.0)
    world.step(400)
    heading = start[2]
    moved = (world.torso_pose("blue1")[:2] - start[:2]) @ np.array([np.cos(heading), np.sin(heading)])
    assert robot.motion.state == "walk" and moved > 0.2


def test_a_trial_takes_the_robot_and_gives_it_back_and_restart_revives_a_fault():
    with World("single") as world, install_software(world) as software:
        sw = software["blue1"]
        assert software.running("blue1") and sw.blackboard is None
        ticks = []
        software.take("blue1", lambda: ticks.append(world.tick))
        world.step(3)
        assert ticks == [0, 1, 2] and not software.running("blue1")
        software.give_back("blue1")
        world.step(1)
        assert software.running("blue1") and len(ticks) == 3

        def broken():
            raise RuntimeError("injected")

        sw.runtime.modules.insert(0, type("Broken", (), {"tick": staticmethod(broken)})())
        world.step(2)
        assert not software.running("blue1") and world.faults[-1][1] == "blue1"
        fresh = software.restart("blue1")
        assert fresh is software["blue1"] and fresh.motion is not sw.motion and software.running("blue1")
        world.step(5)
        assert len(world.faults) == 1
    assert world.controllers == {}


def test_a_walk_kick_through_motion_only_while_walking(walker):
    world, robot = walker
    world.step(100)
    assert robot.motion.walk_kick("front_left") is False  # standing: no walk to kick from
    with pytest.raises(ValueError, match="unknown kick"):
        robot.motion.walk_kick("scissor")
    robot.motion.request("walk")
    world.step(250)
    assert robot.motion.state == "walk" and robot.walk.active()
    assert robot.motion.walk_kick("front_right") is True
    assert robot.motion.walk_kick("front_left") is False  # one kick at a time
    world.step(300)
    assert robot.motion.state == "walk" and world.torso_upright("blue1") > 0.9
