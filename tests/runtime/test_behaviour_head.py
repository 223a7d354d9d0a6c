"""Head FSM without MuJoCo: the ball IK against HeadTransform, the rate limit and limits, the
keyframe hands-off rule, the graphs as data, and the parameter file's error messages."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from runtime.behaviour import head as H
from runtime.behaviour.head_params import HeadParams, load_head_params
from runtime.config import ConfigError
from runtime.motion import kinematics as K
from runtime.ports import Imu
from runtime.vision.head_transform import HeadTransform

from tests.runtime.test_head_transform import BOTTOM, TOP, standing


class StubBody:
    """The Body port as the head uses it: time, joints, commands, IMU; records every command."""

    def __init__(self, q, roll=0.0, pitch=0.0):
        self.q = np.array(q, float)
        self.cmd = self.q.copy()
        self.t = 0.0
        self.angle = (roll, pitch)
        self.sent: list[tuple[np.ndarray, np.ndarray]] = []

    def time_s(self):
        return self.t

    def joint_positions_rad(self):
        return self.q.copy()

    def joint_commands_rad(self):
        return self.cmd.copy()

    def set_joint_commands_rad(self, q, mask=None):
        mask = np.ones(22, bool) if mask is None else np.asarray(mask)
        self.cmd[mask] = np.asarray(q)[mask]
        self.sent.append((np.asarray(q).copy(), mask.copy()))

    def imu(self):
        return Imu(np.zeros(3), np.zeros(3), np.array(self.angle))

    def info(self, name):
        return TOP if name == "top" else BOTTOM


def make(q, roll=0.0, pitch=0.0, goalie=False, **view):
    body = StubBody(q, roll, pitch)
    v = dict(ball_x=1.0, ball_y=0.0, ball_vx=0.0, ball_vy=0.0, ball_age=0.0, ball_r=1.0, ball_t=0.0,
             motion_state="stance", attack_bearing=0.0, defend_bearing=math.pi, since_post=math.inf, player=2)
    v.update(view)
    ctx = SimpleNamespace(view=SimpleNamespace(**v), body=body, blackboard=None, params=HeadParams(),
                          motion=SimpleNamespace(player=SimpleNamespace(playing=False)), goalie=goalie, extra={})
    return ctx, H.build_head_fsm(ctx)


@pytest.mark.parametrize("camera", ["top", "bottom"])
@pytest.mark.parametrize("target", [(1.5, 0.4), (0.6, -0.3), (3.0, 1.0), (0.4, 0.25)])
@pytest.mark.parametrize("tilt", [(0.0, 0.0), (0.03, 0.08)])
def test_aim_puts_the_ball_on_the_cameras_optical_axis(camera, target, tilt):
    roll, pitch = tilt
    torso, q = standing(height=0.31, pitch=pitch, roll=roll)
    ctx, fsm = make(q, roll, pitch)
    h = fsm.control
    z = 0.0325
    yaw, head_pitch = h.aim(target[0], target[1], z, camera)
    q[H.HEAD_YAW], q[H.HEAD_PITCH] = yaw, head_pitch
    ht = HeadTransform.from_measurements(TOP if camera == "top" else BOTTOM, q, (roll, pitch))
    px, py = ht.pixel_of(target[0], target[1], z)
    cx, cy = ht.centre_px()
    assert px == pytest.approx(cx, abs=0.5) and py == pytest.approx(cy, abs=0.5)


def test_camera_geometry_comes_from_the_camera_port_and_the_height_from_the_legs():
    torso, q = standing(height=0.29)
    ctx, fsm = make(q)
    h = fsm.control
    assert h.cameras["bottom"] == pytest.approx((0.05071, 0.01774, math.radians(39.7)))
    assert h.torso()[0] == pytest.approx(0.29, abs=1e-6)


def test_head_turns_at_the_rate_limit_within_the_joint_limits_and_only_the_head():
    torso, q = standing()
    ctx, fsm = make(q, ball_x=-2.0, ball_y=1.0, ball_r=2.24)  # behind on the left, beyond the yaw limit
    fsm.set_state("headTrack")
    body, p = ctx.body, HeadParams().limits
    yaws = []
    for k in range(200):
        body.t = 0.01 * k
        fsm.update()
        yaws.append(body.cmd[H.HEAD_YAW])
    steps = np.abs(np.diff(yaws))
    assert steps.max() <= math.radians(p.yaw_speed_deg_s) * 0.01 + 1e-9
    assert max(yaws) == pytest.approx(math.radians(p.yaw_max_deg))  # clamped at the limit
    assert all(m.sum() == 2 and m[H.HEAD_YAW] and m[H.HEAD_PITCH] for _, m in body.sent)
    pitch = body.cmd[H.HEAD_PITCH]
    assert math.radians(p.pitch_min_deg) <= pitch <= math.radians(p.pitch_max_deg)


def test_no_head_command_while_a_keyframe_motion_owns_the_joints():
    torso, q = standing()
    ctx, fsm = make(q)
    fsm.set_state("headScan")
    for state, playing in (("kick", False), ("standup", False), ("dive", False), ("stance", True)):
        ctx.view.motion_state, ctx.motion.player.playing = state, playing
        ctx.body.sent.clear()
        for k in range(5):
            ctx.body.t += 0.01
            fsm.update()
        assert ctx.body.sent == [], state
    ctx.view.motion_state, ctx.motion.player.playing = "walk", False
    ctx.body.cmd[H.HEAD_YAW] = 0.7  # where the keyframe left the head: the head moves on from there
    ctx.body.t += 0.01
    fsm.update()
    assert ctx.body.sent and abs(ctx.body.cmd[H.HEAD_YAW] - 0.7) < 0.05


def test_track_loses_the_ball_and_scan_finds_it_with_trigger_values():
    torso, q = standing()
    ctx, fsm = make(q)
    fsm.set_state("headStart")
    fsm.update()
    assert fsm.state == "headTrack"
    ctx.view.ball_age = 2.5
    ctx.body.t += 0.01
    fsm.update()
    assert fsm.state == "headScan"
    assert fsm.history[-1].event == "lost" and fsm.history[-1].values == {"ball_age": 2.5}
    ctx.view.ball_age = 0.1
    ctx.body.t += 0.01
    fsm.update()
    assert fsm.state == "headTrack"


def test_goalie_graph_tracks_with_headTrackGoalie_and_keeps_the_contract_states():
    torso, q = standing()
    ctx, goalie = make(q, goalie=True)
    _, player = make(q)
    for fsm in (goalie, player):
        assert set(H.STATES) <= set(fsm.states)
        assert {"headIdle", "headStart", "headReady", "headTrack", "headKick"} <= set(fsm.states)
    edges = {(t["from"], t["event"]): t["to"] for t in goalie.graph()["transitions"]}
    assert edges[("headStart", "done")] == edges[("headScan", "ball")] == "headTrackGoalie"
    assert edges[("headTrack", "goalie")] == "headTrackGoalie"  # the game's forced headTrack hands over
    assert {(t["from"], t["event"]): t["to"] for t in player.graph()["transitions"]}[("headScan", "ball")] == "headTrack"
    goalie.set_state("headStart")
    goalie.update()
    assert goalie.state == "headTrackGoalie"
    # a near ball keeps the goalie's eyes on it long after the player's timeout
    for k in range(1500):
        ctx.body.t += 0.01
        goalie.update()
    assert goalie.state == "headTrackGoalie"


def test_head_params_reject_bad_values_naming_file_and_key(tmp_path):
    assert load_head_params().track.lost_s == 2.0
    bad = tmp_path / "head.toml"
    bad.write_text("[limits]\nyaw_max_deg = 150.0\n")
    with pytest.raises(ConfigError, match=r"head.toml.*limits\.yaw_max_deg.*119\.5"):
        load_head_params(bad)
    bad.write_text("[track]\ntop_beyond_m = 1.0\nbottom_within_m = 1.2\n")
    with pytest.raises(ConfigError, match="bottom_within_m"):
        load_head_params(bad)
