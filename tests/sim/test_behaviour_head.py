"""The Head FSM on a simulated robot with oracle percepts (what a camera sees depends on where the
head points): it keeps a ball rolling left and right in view, and its scan finds a ball
outside the view. The robot stands (a body machine that only holds the stance)."""
import math

import numpy as np
import pytest

from runtime.behaviour.head import HEAD_PITCH, HEAD_YAW, build_head_fsm
from runtime.behaviour.head_params import load_head_params
from runtime.fsm import Fsm, State
from sim.software import install_software
from sim.world import World

SCENE = """
[scene]
name = "head"
field = "spl2013"
robot = "nao"
timestep_s = 0.002
seed = {seed}
perception = "oracle"
behaviour = true

[ball]
position_m = [1.0, 0.0]

[[robots]]
team = "blue"
number = 1
pose = [0.0, 0.0, 0.0]
"""
BODY = ("bodyIdle", "bodyStart", "bodyStop", "bodyReady", "bodyUnpenalized")


class Stand(State):
    def __init__(self, ctx):
        self.ctx = ctx

    def entry(self, fsm):
        self.ctx.motion.request("stance")


@pytest.fixture
def standing_robot(request, tmp_path):
    path = tmp_path / "head.toml"
    path.write_text(SCENE.format(seed=getattr(request, "param", 3)))
    with World(path) as world, install_software(world) as software:
        sw = software["blue1"]
        beh = sw.behaviour
        ctx = beh.ctx
        # a player's head (not the goalie's) on a robot that only stands; no look at the goal
        # after the track timeout (that is the machine's business, not the tracking's)
        params = load_head_params()
        params.track.timeout_add_s = 60.0
        ctx.goalie = False
        ctx.head = beh.fsms["head"] = build_head_fsm(ctx, params)
        ctx.body_fsm = beh.fsms["body"] = Fsm("body", {s: Stand(ctx) for s in BODY}, (), "bodyIdle",
                                              ctx.clock, table=ctx.fsm_table)
        yield world, sw, beh


def run(world, sw, ticks):
    """Step `ticks`, sampling (ball age, head yaw command, head yaw measured) every tick."""
    robot, ball = world.robots["blue1"], sw.blackboard["wcm.ball"]
    out = []
    for _ in range(ticks):
        world.step(1)
        out.append((float(ball.read()["age"]), float(robot.joint_commands_rad()[HEAD_YAW]),
                    float(robot.joint_positions_rad()[HEAD_YAW])))
    return np.array(out)


def bearing_of_ball(world) -> float:
    x, y, a = world.torso_pose("blue1")
    bx, by = world.ball_position()[:2]
    return math.atan2(by - y, bx - x) - a


@pytest.mark.parametrize("standing_robot", [3, 11], indirect=True)
def test_head_tracks_a_ball_rolling_left_and_right(standing_robot):
    world, sw, beh = standing_robot
    limits = load_head_params().limits
    world.move_ball(1.2, 0.0)
    world.step(300)  # the stand motion (2.4 s) owns the head first
    assert world.faults == []
    assert beh.fsms["head"].state == "headTrack"
    for vy in (0.7, -1.1, 0.6):  # rolls ~0.6 m left, ~1.3 m right, ~0.5 m left
        x, y = world.ball_position()[:2]
        world.move_ball(x, y, 0.0, vy)
        trace = run(world, sw, 250)
        assert beh.fsms["head"].state == "headTrack", beh.fsms["head"].history
        # the ball stays seen all the way: never older than a few frames
        assert trace[:, 0].max() < 0.25, (vy, trace[:, 0].max())
        # and the head points at it (the camera is ahead of the yaw axis: within a few degrees)
        assert trace[-1, 2] == pytest.approx(bearing_of_ball(world), abs=math.radians(6))
    assert abs(trace[:, 2]).max() > math.radians(20)  # it did turn
    assert world.faults == []
    q = world.robots["blue1"].joint_commands_rad()
    assert abs(q[HEAD_YAW]) <= math.radians(limits.yaw_max_deg) + 1e-9
    assert math.radians(limits.pitch_min_deg) - 1e-9 <= q[HEAD_PITCH] <= math.radians(limits.pitch_max_deg) + 1e-9


def test_head_command_steps_stay_within_the_rate_limit(standing_robot):
    world, sw, beh = standing_robot
    world.step(300)
    world.move_ball(0.4, -1.2)  # out of view at once: lost, then the scan swings the head both ways
    trace = run(world, sw, 500)
    rate = math.radians(load_head_params().limits.yaw_speed_deg_s)
    steps = np.abs(np.diff(trace[:, 1]))
    assert steps.max() <= rate * 0.01 + 1e-6
    assert steps.max() > 0.5 * rate * 0.01  # it did turn at speed
    assert trace[:, 1].max() - trace[:, 1].min() > math.radians(60)


def test_scan_finds_a_ball_outside_the_view(standing_robot):
    world, sw, beh = standing_robot
    world.step(300)
    head = beh.fsms["head"]
    world.move_ball(-0.35, -1.0)  # behind on the right (bearing -109 deg): no camera sees it now
    trace = run(world, sw, 1200)
    events = [(t.source, t.event, t.target) for t in head.history]
    assert ("headTrack", "lost", "headScan") in events
    assert ("headScan", "ball", "headTrack") in events, events
    assert head.state == "headTrack"
    assert trace[-100:, 0].max() < 0.25  # found and kept
    assert trace[-1, 2] < -math.radians(80)  # looking back over its right shoulder
