"""Leg kinematics: IK→FK round trip over the walking workspace, and FK against the MuJoCo model."""
from pathlib import Path

import mujoco
import numpy as np
import pytest

from runtime.motion import kinematics as K
from runtime.nao import JOINT_INDEX, JOINT_MAX_RAD, JOINT_MIN_RAD

LEG = ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")
NAO_XML = Path(__file__).resolve().parents[2] / "sim" / "models" / "nao.xml"


def leg_limits(side: str) -> tuple[np.ndarray, np.ndarray]:
    idx = [JOINT_INDEX[side + n] for n in LEG]
    lo, hi = JOINT_MIN_RAD[idx].copy(), JOINT_MAX_RAD[idx].copy()
    lo[3] = max(lo[3], 0.02)  # a straight or over-stretched knee has two mirror solutions
    return lo, hi


def in_workspace(side: str, foot: np.ndarray) -> bool:
    """Sole below the hip, hip above the ankle seen from the foot, sole tilted < 72 deg: the legs'
    working region (outside it the leg has other, mirrored solutions)."""
    ankle = foot[:3, 3] + foot[:3, :3] @ [0, 0, K.FOOT_HEIGHT_M]
    hip_from_ankle_in_foot = foot[:3, :3].T @ (K.hip_position(side) - ankle)
    return hip_from_ankle_in_foot[2] > 0.02 and ankle[2] - K.hip_position(side)[2] < -0.02 and foot[2, 2] > 0.3


def random_leg_pairs(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = {s: rng.uniform(*leg_limits(s)) for s in "LR"}
        q["R"][0] = q["L"][0]  # one motor
        feet = {s: K.forward_leg(s, q[s]) for s in "LR"}
        if all(in_workspace(s, feet[s]) for s in "LR"):
            out.append((q, feet))
    return out


@pytest.mark.parametrize("support", ["L", "R"])
def test_ik_then_fk_returns_the_foot_pose_within_0_1_mm(support):
    worst_m = worst_rot = 0.0
    for q, feet in random_leg_pairs(800):
        q_l, q_r = K.inverse_legs(feet["L"], feet["R"], support)
        assert q_l[0] == q_r[0]
        for side, qs in (("L", q_l), ("R", q_r)):
            got = K.forward_leg(side, qs)
            worst_m = max(worst_m, float(np.abs(got[:3, 3] - feet[side][:3, 3]).max()))
            worst_rot = max(worst_rot, float(np.abs(got[:3, :3] - feet[side][:3, :3]).max()))
    assert worst_m < 1e-4
    assert worst_rot < 1e-6


def test_swing_leg_with_a_foreign_hip_yaw_reaches_position_and_keeps_the_sole_flat():
    torso = K.pose6(0.0, 0.0, 0.31)
    left = K.pose6(0.02, 0.05, 0.0, yaw=0.3)
    right = K.pose6(-0.03, -0.06, 0.03, yaw=-0.1)
    t_left, t_right = K.leg_targets_in_torso(torso, left, right)
    q_l, q_r = K.inverse_legs(t_left, t_right, support="L")
    got_l, got_r = K.forward_leg("L", q_l), K.forward_leg("R", q_r)
    assert np.allclose(got_l, t_left, atol=1e-9)  # support leg: exact pose
    assert np.allclose(got_r[:3, 3], t_right[:3, 3], atol=1e-9)  # swing leg: exact position
    assert np.allclose(got_r[:3, 2], t_right[:3, 2], atol=1e-9)  # and a sole parallel to the target


def test_forward_kinematics_matches_the_simulated_model():
    model = mujoco.MjModel.from_xml_path(str(NAO_XML))
    data = mujoco.MjData(model)
    torso = model.body("torso").id
    for q, _ in random_leg_pairs(50, seed=3):
        for side in "LR":
            for name, value in zip(LEG, q[side]):
                data.qpos[model.joint(side + name).qposadr[0]] = value
        mujoco.mj_kinematics(model, data)
        r_torso = data.xmat[torso].reshape(3, 3)
        for side in "LR":
            foot = model.body(f"{side}Foot").id
            r_foot = data.xmat[foot].reshape(3, 3)
            sole = data.xpos[foot] + r_foot @ [0, 0, -K.FOOT_HEIGHT_M]
            pos_in_torso = r_torso.T @ (sole - data.xpos[torso])
            got = K.forward_leg(side, q[side])
            assert np.allclose(got[:3, 3], pos_in_torso, atol=1e-6), side
            assert np.allclose(got[:3, :3], r_torso.T @ r_foot, atol=1e-6), side


def test_unreachable_target_is_clamped_not_nan():
    far = K.pose6(0.0, 0.05, -0.5)
    q_l, q_r = K.inverse_legs(far, K.pose6(0.0, -0.05, -0.3), "L")
    assert np.all(np.isfinite(q_l)) and np.all(np.isfinite(q_r))
    assert abs(q_l[3]) < 1e-3  # stretched knee


def test_foot_in_torso_equals_the_pose6_chain():
    rng = np.random.default_rng(4)
    for _ in range(50):
        tx, ty, tz, pitch, yaw, fx, fy, fz, fyaw = rng.uniform(-1.0, 1.0, 9)
        torso = K.pose6(tx, ty, tz, 0.0, pitch, yaw)
        foot = K.pose6(fx, fy, fz, 0.0, 0.0, fyaw)
        expected, _ = K.leg_targets_in_torso(torso, foot, foot)
        got = K.foot_in_torso(tx, ty, tz, pitch, yaw, fx, fy, fz, fyaw)
        assert np.allclose(got, expected, atol=1e-12), (got, expected)
