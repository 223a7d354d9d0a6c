"""Torque limits: the motors' torque-speed line (default) or the flat URDF effort (nao_urdf)."""
import numpy as np
import pytest

from runtime.nao import JOINT_INDEX, JOINTS, STALL_TORQUE_NM
from sim.scene import load_scene
from sim.world import World


def world_with(robot: str) -> World:
    scene = load_scene("single")
    scene.scene.robot = robot
    return World(scene)


def test_urdf_limits_are_the_efforts():
    with world_with("nao_urdf") as w:
        a = w.model.actuator("blue1/LKneePitch").id
        assert w.model.actuator_forcerange[a] == pytest.approx([-3.023, 3.023])


def test_motor_limit_falls_with_speed_while_driving_and_keeps_the_peak_braking():
    with world_with("nao") as w:
        knee = "LKneePitch"
        a = w.model.actuator(f"blue1/{knee}").id
        peak = STALL_TORQUE_NM[knee] * w.robot_config.servo.gear_efficiency
        assert peak == pytest.approx(0.0595 * 130.85 * 0.75)
        w._update_torque_limits()
        lo, hi = w.model.actuator_forcerange[a]
        assert abs(w.data.qvel[w.model.joint(f"blue1/{knee}").dofadr[0]]) < 0.5
        no_load = JOINTS[JOINT_INDEX[knee]].velocity_rad_s
        w.data.qvel[w.model.joint(f"blue1/{knee}").dofadr[0]] = 0.5 * no_load  # bending at half speed
        w._update_torque_limits()
        lo, hi = w.model.actuator_forcerange[a]
        assert hi == pytest.approx(0.5 * peak) and lo == pytest.approx(-peak)
        w.data.qvel[w.model.joint(f"blue1/{knee}").dofadr[0]] = -2 * no_load  # faster than the motor can drive
        w._update_torque_limits()
        lo, hi = w.model.actuator_forcerange[a]
        assert lo == pytest.approx(0.0) and hi == pytest.approx(peak)


def test_motor_model_stands_within_its_torque_limits():
    with world_with("nao") as w:
        w.step(200)
        assert w.torso_upright("blue1") > 0.98 and w.torso_height("blue1") > 0.3
        torque = np.abs(w.robots["blue1"].joint_torques_nm())
        assert np.all(torque <= np.array([STALL_TORQUE_NM[j.name] for j in JOINTS]) * 0.75 + 1e-6)
