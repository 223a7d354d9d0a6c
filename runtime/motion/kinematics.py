"""NAO leg kinematics: forward kinematics and analytic inverse kinematics with the shared hip;
the head chain (torso -> HeadPitch frame) and the sole outline for vision's HeadTransform.

Frames (x forward, y left, z up, metres, radians):
- torso: the torso body origin (HipOffsetZ above the hip joints), as in the MuJoCo model;
- foot: the point on the sole plane straight below the ankle joints, axes of the foot link.
A pose is a 4x4 homogeneous transform. Link lengths are the model's (shared/reference/nao.md §3).

The chain of the left leg is HipYawPitch about (0, √½, −√½), HipRoll x, HipPitch y, thigh,
KneePitch y, tibia, AnklePitch y, AnkleRoll x, foot height; the right leg mirrors y and its
HipYawPitch axis is (0, √½, √½). Because both HipYawPitch slots are one motor, `inverse_legs`
solves it on the support leg (six joints, exact pose) and gives the same angle to the other leg,
whose remaining five joints reach the foot position exactly and keep its sole parallel to the
target (only that foot's yaw can then differ from the request).

Joint vectors per leg are (HipYawPitch, HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll).
"""
from __future__ import annotations

import math

import numpy as np

HIP_OFFSET_Y_M = 0.050
HIP_OFFSET_Z_M = 0.085
THIGH_LENGTH_M = 0.100
TIBIA_LENGTH_M = 0.1029
FOOT_HEIGHT_M = 0.04519
NECK_OFFSET_Z_M = 0.1265  # torso origin -> HeadYaw (the HeadPitch frame has the same origin)
# Sole outline around the foot frame's origin (nao.md §7): ahead of / behind the ankle, inner and
# outer edge; the sole plane lies FOOT_HEIGHT_M below the ankle joints (the foot frame's z = 0).
SOLE_FRONT_M, SOLE_BACK_M = 0.110, 0.050
SOLE_INNER_M, SOLE_OUTER_M = 0.03878, 0.05002

_Q45 = np.pi / 4
# Rotating the hip frame about x by this angle turns the HipYawPitch axis into -z (left) / +z (right).
_HYP_TILT_RAD = {"L": _Q45, "R": -_Q45}
_HYP_SIGN = {"L": -1.0, "R": 1.0}


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def transform(rot: np.ndarray, pos) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


def pose6(x: float, y: float, z: float, roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """Transform from position and roll-pitch-yaw (R = Rz(yaw)·Ry(pitch)·Rx(roll))."""
    return transform(rot_z(yaw) @ rot_y(pitch) @ rot_x(roll), (x, y, z))


def _side_sign(side: str) -> float:
    if side not in ("L", "R"):
        raise ValueError(f"side must be 'L' or 'R', got {side!r}")
    return 1.0 if side == "L" else -1.0


def hip_position(side: str) -> np.ndarray:
    return np.array([0.0, _side_sign(side) * HIP_OFFSET_Y_M, -HIP_OFFSET_Z_M])




def sole_corners(side: str) -> np.ndarray:
    """(4, 3) corners of one sole in its foot frame: front-outer, front-inner, back-inner, back-outer."""
    s = _side_sign(side)
    outer, inner = s * SOLE_OUTER_M, -s * SOLE_INNER_M
    return np.array([[SOLE_FRONT_M, outer, 0.0], [SOLE_FRONT_M, inner, 0.0],
                     [-SOLE_BACK_M, inner, 0.0], [-SOLE_BACK_M, outer, 0.0]])


def head_in_torso(yaw: float, pitch: float) -> np.ndarray:
    """The HeadPitch frame in the torso frame for HeadYaw `yaw` and HeadPitch `pitch`."""
    return transform(rot_z(yaw) @ rot_y(pitch), (0.0, 0.0, NECK_OFFSET_Z_M))


def _hyp_rotation(side: str, q_hyp: float) -> np.ndarray:
    """Rotation of the HipYawPitch joint: Rx(tilt)·Rz(sign·q)·Rx(−tilt)."""
    t = _HYP_TILT_RAD[side]
    return rot_x(t) @ rot_z(_HYP_SIGN[side] * q_hyp) @ rot_x(-t)


def _mm3(a, b) -> tuple:
    """3x3 product on row tuples (numpy's per-call cost is ~20x a 3x3 product's arithmetic)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b
    return ((a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21, a00 * b02 + a01 * b12 + a02 * b22),
            (a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21, a10 * b02 + a11 * b12 + a12 * b22),
            (a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21, a20 * b02 + a21 * b12 + a22 * b22))


def _rx3(a: float) -> tuple:
    c, s = math.cos(a), math.sin(a)
    return ((1.0, 0.0, 0.0), (0.0, c, -s), (0.0, s, c))


def _ry3(a: float) -> tuple:
    c, s = math.cos(a), math.sin(a)
    return ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))


def _rz3(a: float) -> tuple:
    c, s = math.cos(a), math.sin(a)
    return ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))


def forward_leg(side: str, q) -> np.ndarray:
    """Foot pose in the torso frame for one leg's six joint angles (on floats: vision and the head
    FSM call it every frame)."""
    q0, q1, q2, q3, q4, q5 = (float(v) for v in q)
    sign = _side_sign(side)
    t = _HYP_TILT_RAD[side]
    rot = _mm3(_mm3(_mm3(_mm3(_rx3(t), _rz3(_HYP_SIGN[side] * q0)), _rx3(-t)), _rx3(q1)), _ry3(q2))
    # pos += rot·(0, 0, −length): minus length times rot's column 2
    px, py, pz = -THIGH_LENGTH_M * rot[0][2], sign * HIP_OFFSET_Y_M - THIGH_LENGTH_M * rot[1][2], \
        -HIP_OFFSET_Z_M - THIGH_LENGTH_M * rot[2][2]
    rot = _mm3(rot, _ry3(q3))
    px, py, pz = px - TIBIA_LENGTH_M * rot[0][2], py - TIBIA_LENGTH_M * rot[1][2], pz - TIBIA_LENGTH_M * rot[2][2]
    rot = _mm3(_mm3(rot, _ry3(q4)), _rx3(q5))
    px, py, pz = px - FOOT_HEIGHT_M * rot[0][2], py - FOOT_HEIGHT_M * rot[1][2], pz - FOOT_HEIGHT_M * rot[2][2]
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot
    return np.array([[r00, r01, r02, px], [r10, r11, r12, py], [r20, r21, r22, pz], [0.0, 0.0, 0.0, 1.0]])


# cos, sin of -tilt: the rows of Rx(-tilt), the hip frame's rotation, as numbers (the IK runs at 100 Hz)
_TILT_INV_CS = {side: (math.cos(-t), math.sin(-t)) for side, t in _HYP_TILT_RAD.items()}


def _in_hip_frame(side: str, foot_in_torso) -> tuple[tuple[float, float, float], tuple]:
    """Ankle position and foot rotation (rows) in the tilted hip frame (HipYawPitch axis = ∓z), on
    plain floats: Rx(−tilt)·R and Rx(−tilt)·(p + R·(0, 0, h) − hip)."""
    m = foot_in_torso.tolist() if isinstance(foot_in_torso, np.ndarray) else foot_in_torso
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = m[0], m[1], m[2]
    c, s = _TILT_INV_CS[side]
    h = FOOT_HEIGHT_M
    hip_y = HIP_OFFSET_Y_M if side == "L" else -HIP_OFFSET_Y_M
    ax, ay, az = px + h * r02, py + h * r12 - hip_y, pz + h * r22 + HIP_OFFSET_Z_M
    ankle = (ax, c * ay - s * az, s * ay + c * az)
    rot = ((r00, r01, r02), (c * r10 - s * r20, c * r11 - s * r21, c * r12 - s * r22),
           (s * r10 + c * r20, s * r11 + c * r21, s * r12 + c * r22))
    return ankle, rot


def clamp(x: float, lo: float, hi: float) -> float:
    """A scalar clamped to [lo, hi] (np.clip costs ~5 us on a scalar; this ~0.1)."""
    return float(lo if x < lo else hi if x > hi else x)


def _knee_rad(dist_m: float) -> float:
    l1, l2 = THIGH_LENGTH_M, TIBIA_LENGTH_M
    d = clamp(dist_m, abs(l1 - l2) + 1e-9, l1 + l2)
    cos_inner = clamp((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0)
    return math.pi - math.acos(cos_inner)


def hip_yaw_pitch_for(side: str, foot_in_torso) -> float:
    """The HipYawPitch angle that lets this leg reach `foot_in_torso` exactly (six-joint IK)."""
    (a0, a1, a2), ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22)) = _in_hip_frame(side, foot_in_torso)
    # Hip seen from the ankle, in the foot frame (Rᵀ·(−ankle)): fixes knee, ankle pitch and ankle roll.
    vx = -(r00 * a0 + r10 * a1 + r20 * a2)
    vy = -(r01 * a0 + r11 * a1 + r21 * a2)
    vz = -(r02 * a0 + r12 * a1 + r22 * a2)
    knee = _knee_rad(math.sqrt(vx * vx + vy * vy + vz * vz))
    ankle_roll = math.atan2(vy, vz)
    # the shank-thigh pair seen from the ankle: angle between the hip direction and the tibia
    l1, l2 = THIGH_LENGTH_M, TIBIA_LENGTH_M
    w0, w1 = -l1 * math.sin(knee), l2 + l1 * math.cos(knee)  # hip in the tibia frame (x, z), from the ankle
    ankle_pitch = math.atan2(w0, w1) - math.atan2(vx, math.hypot(vy, vz))
    # Hip rotation = foot rotation without the lower joints: R·Rx(−roll)·Ry(−(knee + pitch)) =
    # Rz(yaw)·...; its column 1 is that of R·Rx(−roll) (Ry leaves y alone)
    ca, sa = math.cos(-ankle_roll), math.sin(-ankle_roll)
    h01, h11 = r01 * ca + r02 * sa, r11 * ca + r12 * sa
    yaw = math.atan2(-h01, h11)
    return float(_HYP_SIGN[side] * yaw)


def inverse_leg(side: str, foot_in_torso, q_hyp: float) -> np.ndarray:
    """Six joint angles of one leg with HipYawPitch fixed at `q_hyp`.

    The ankle position is reached exactly (three joints: hip roll, hip pitch, knee); the ankle
    joints then put the sole parallel to the target sole. With `q_hyp` from
    `hip_yaw_pitch_for` the whole pose is reached.
    """
    (a0, a1, a2), rot = _in_hip_frame(side, foot_in_torso)
    q_hyp = float(q_hyp)
    zc, zs = math.cos(_HYP_SIGN[side] * q_hyp), math.sin(_HYP_SIGN[side] * q_hyp)
    tilt = _HYP_TILT_RAD[side]
    # Below the HipYawPitch joint the chain is Rx(hip roll − tilt)·Ry(hip pitch)·...; p = Rz(yaw)ᵀ·ankle
    px, py, pz = zc * a0 + zs * a1, -zs * a0 + zc * a1, a2
    r_rel = math.atan2(py, -pz)
    hip_roll = r_rel + tilt
    knee = _knee_rad(math.sqrt(px * px + py * py + pz * pz))
    # ankle in the hip-roll frame (Rx(−r_rel)·p) lies in its x-z plane
    u0, u2 = px, math.sin(-r_rel) * py + math.cos(-r_rel) * pz
    l1, l2 = THIGH_LENGTH_M, TIBIA_LENGTH_M
    w0, w1 = -l2 * math.sin(knee), -l1 - l2 * math.cos(knee)  # ankle in the thigh frame (x, z)
    hip_pitch = math.atan2(u0, u2) - math.atan2(w0, w1)
    hip_pitch = (hip_pitch + math.pi) % (2 * math.pi) - math.pi
    # remaining rotation for the ankle joints: Ry(ankle pitch)·Rx(ankle roll) ≈ Bᵀ·R with
    # B = Rz(yaw)·Rx(r_rel)·Ry(hip pitch + knee); match the sole normal (column 2 of Bᵀ·R)
    c1, s1 = math.cos(r_rel), math.sin(r_rel)
    c2, s2 = math.cos(hip_pitch + knee), math.sin(hip_pitch + knee)
    # C = Rz(yaw)·Rx(r_rel) = [[zc, -zs c1, zs s1], [zs, zc c1, -zc s1], [0, s1, c1]]
    c00, c01, c02 = zc, -zs * c1, zs * s1
    c10, c11, c12 = zs, zc * c1, -zc * s1
    c21, c22 = s1, c1
    k0, k1, k2 = rot[0][2], rot[1][2], rot[2][2]
    # B = C·Ry: column 0 = C0·c2 − C2·s2, column 1 = C1, column 2 = C0·s2 + C2·c2
    n0 = (c00 * c2 - c02 * s2) * k0 + (c10 * c2 - c12 * s2) * k1 + (-c22 * s2) * k2
    n1 = c01 * k0 + c11 * k1 + c21 * k2
    n2 = (c00 * s2 + c02 * c2) * k0 + (c10 * s2 + c12 * c2) * k1 + (c22 * c2) * k2
    ankle_roll = math.asin(clamp(-n1, -1.0, 1.0))
    ankle_pitch = math.atan2(n0, n2)
    return np.array([q_hyp, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll])


def inverse_legs(left_foot_in_torso, right_foot_in_torso,
                 support: str = "L") -> tuple[np.ndarray, np.ndarray]:
    """Both legs' joints (targets: 4x4 arrays or foot_in_torso_rows); HipYawPitch is solved on the
    `support` leg ('L' or 'R') and shared."""
    target = left_foot_in_torso if support == "L" else right_foot_in_torso
    q_hyp = hip_yaw_pitch_for(support, target)
    return inverse_leg("L", left_foot_in_torso, q_hyp), inverse_leg("R", right_foot_in_torso, q_hyp)


def leg_targets_in_torso(torso_in_world: np.ndarray, left_in_world: np.ndarray,
                         right_in_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    inv = rigid_inverse(torso_in_world)
    return inv @ left_in_world, inv @ right_in_world


def foot_in_torso(torso_x: float, torso_y: float, torso_z: float, torso_pitch: float, torso_yaw: float,
                  foot_x: float, foot_y: float, foot_z: float, foot_yaw: float) -> np.ndarray:
    """A flat foot's pose (x, y, z, yaw) in a torso frame pose6(x, y, z, 0, pitch, yaw): the walk's
    leg targets, i.e. leg_targets_in_torso of two pose6's, on plain floats (it runs at 100 Hz)."""
    return np.array(foot_in_torso_rows(torso_x, torso_y, torso_z, torso_pitch, torso_yaw,
                                       foot_x, foot_y, foot_z, foot_yaw) + ((0.0, 0.0, 0.0, 1.0),))


def foot_in_torso_rows(torso_x: float, torso_y: float, torso_z: float, torso_pitch: float, torso_yaw: float,
                       foot_x: float, foot_y: float, foot_z: float, foot_yaw: float) -> tuple:
    """foot_in_torso's top three rows as tuples (what inverse_legs takes without a numpy round trip)."""
    ca, sa = math.cos(torso_yaw), math.sin(torso_yaw)
    cb, sb = math.cos(torso_pitch), math.sin(torso_pitch)
    cd, sd = math.cos(foot_yaw - torso_yaw), math.sin(foot_yaw - torso_yaw)
    dx, dy, dz = foot_x - torso_x, foot_y - torso_y, foot_z - torso_z
    # Rt = Rz(yaw)·Ry(pitch); the foot's rotation Rtᵀ·Rz(foot yaw) and position Rtᵀ·(p_foot − p_torso)
    return ((cb * cd, -cb * sd, -sb, ca * cb * dx + sa * cb * dy - sb * dz),
            (sd, cd, 0.0, -sa * dx + ca * dy),
            (sb * cd, -sb * sd, cb, ca * sb * dx + sa * sb * dy + cb * dz))


def rigid_inverse(t: np.ndarray) -> np.ndarray:
    """Inverse of a rotation-and-translation transform (cheaper and exacter than a general inverse)."""
    out = np.eye(4)
    rt = t[:3, :3].T
    out[:3, :3] = rt
    out[:3, 3] = -(rt @ t[:3, 3])
    return out
