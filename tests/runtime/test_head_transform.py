"""HeadTransform geometry without MuJoCo: robot poses built by leg IK, projections, horizon, FOV.

(The comparison with MuJoCo's own camera pose and rendered images is tests/sim/test_head_transform.py.)
"""
import math

import numpy as np
import pytest

from runtime.motion import kinematics as K
from runtime.nao import JOINT_INDEX
from runtime.ports import CameraInfo
from runtime.vision.head_transform import LEG_JOINTS, HeadTransform

TOP_POS_M, TOP_PITCH_DEG = (0.05871, 0.0, 0.06364), 1.2  # nao.md §5
BOTTOM_POS_M, BOTTOM_PITCH_DEG = (0.05071, 0.0, 0.01774), 39.7
FOV_Y = math.radians(47.64)


def camera(name: str, width: int, height: int) -> CameraInfo:
    pos, pitch = (TOP_POS_M, TOP_PITCH_DEG) if name == "top" else (BOTTOM_POS_M, BOTTOM_PITCH_DEG)
    focal = (height / 2) / math.tan(FOV_Y / 2)
    return CameraInfo(name, width, height, 2 * math.atan(width / 2 / focal), FOV_Y, focal,
                      K.transform(K.rot_y(math.radians(pitch)), pos))


TOP, BOTTOM = camera("top", 640, 480), camera("bottom", 320, 240)


def joints_for(torso_in_ground: np.ndarray, left_in_ground: np.ndarray, right_in_ground: np.ndarray,
               head_yaw: float = 0.0, head_pitch: float = 0.0) -> np.ndarray:
    """The 22 joint angles that put the torso and feet at these ground-frame poses (leg IK)."""
    ql, qr = K.inverse_legs(*K.leg_targets_in_torso(torso_in_ground, left_in_ground, right_in_ground))
    q = np.zeros(22)
    q[LEG_JOINTS["L"]], q[LEG_JOINTS["R"]] = ql, qr
    q[JOINT_INDEX["HeadYaw"]], q[JOINT_INDEX["HeadPitch"]] = head_yaw, head_pitch
    return q


def roll_pitch(rot: np.ndarray) -> tuple[float, float]:
    return math.atan2(rot[2, 1], rot[2, 2]), math.atan2(-rot[2, 0], math.hypot(rot[2, 1], rot[2, 2]))


def standing(height=0.30, pitch=0.0, roll=0.0, lift_right=0.0, head=(0.0, 0.0)):
    torso = K.pose6(0.0, 0.0, height, roll=roll, pitch=pitch)
    q = joints_for(torso, K.pose6(0.01, 0.05, 0.0), K.pose6(-0.02, -0.05, lift_right), *head)
    return torso, q


def test_torso_height_and_camera_pose_follow_the_joints():
    torso, q = standing(height=0.30, head=(0.3, -0.2))
    ht = HeadTransform.from_measurements(TOP, q, (0.0, 0.0))
    assert ht.torso_height_m == pytest.approx(0.30, abs=1e-9)
    expected = torso @ K.head_in_torso(0.3, -0.2) @ TOP.pose_in_head
    np.testing.assert_allclose(ht.camera_in_ground, expected, atol=1e-9)
    # head level, no yaw: the camera sits NeckOffsetZ + 63.64 mm above the torso, pitched 1.2° down
    ht0 = HeadTransform.from_measurements(TOP, standing(height=0.30)[1], (0.0, 0.0))
    np.testing.assert_allclose(ht0.position_m, [0.05871, 0.0, 0.30 + 0.1265 + 0.06364], atol=1e-9)
    assert math.degrees(ht0.optical_axis_pitch_rad) == pytest.approx(1.2, abs=1e-9)


def test_tilted_torso_imu_and_legs_agree_and_the_lifted_foot_is_not_support():
    torso, q = standing(height=0.31, pitch=math.radians(8), roll=math.radians(-4), lift_right=0.03)
    imu = roll_pitch(torso[:3, :3])
    by_imu = HeadTransform.from_measurements(BOTTOM, q, imu)
    by_legs = HeadTransform.from_measurements(BOTTOM, q, tilt="legs")
    assert by_imu.support == by_legs.support == "L"
    for ht in (by_imu, by_legs):
        np.testing.assert_allclose(ht.torso_in_ground, torso, atol=1e-9)
    # an IMU that disagrees with the flat left sole moves the camera: the IMU is what counts
    off = HeadTransform.from_measurements(BOTTOM, q, (imu[0], imu[1] + math.radians(5)))
    axes = off.rotation[:, 0] @ by_imu.rotation[:, 0]
    assert math.degrees(math.acos(axes)) == pytest.approx(5.0, abs=0.5)
    assert np.linalg.norm(off.position_m - by_imu.position_m) > 0.01


def test_a_foot_on_its_toe_edge_gives_the_height_of_the_lowest_sole_corner():
    # both feet pitched 10° toe down, touching the ground only at their front edge
    pitch = math.radians(10)
    torso = K.pose6(0.0, 0.0, 0.30)
    feet = [K.pose6(0.0, y, K.SOLE_FRONT_M * math.sin(pitch), pitch=pitch) for y in (0.05, -0.05)]
    q = joints_for(torso, *feet)
    ht = HeadTransform.from_measurements(TOP, q, (0.0, 0.0))
    assert ht.torso_height_m == pytest.approx(0.30, abs=1e-9)


@pytest.mark.parametrize("cam", [TOP, BOTTOM])
@pytest.mark.parametrize("z", [0.0, 0.0325])
def test_pixel_to_plane_and_back_round_trip(cam, z):
    _, q = standing(head=(0.4, 0.35))
    ht = HeadTransform.from_measurements(cam, q, (0.01, -0.02))
    rng = np.random.default_rng(3)
    px = rng.uniform(-0.5, cam.width - 0.5, (50, 4))
    py = rng.uniform(-0.5, cam.height - 0.5, (50, 4))
    x, y = ht.project(px, py, z)
    hit = np.isfinite(x)
    assert x.shape == px.shape and hit.mean() > 0.5
    bx, by = ht.pixel_of(x[hit], y[hit], z)
    np.testing.assert_allclose(bx, px[hit], atol=1e-6)
    np.testing.assert_allclose(by, py[hit], atol=1e-6)
    # rays that miss the plane (below the camera) are exactly those above the horizon
    assert np.array_equal(hit, py > ht.horizon_row(px))


def test_horizon_is_where_far_ground_points_appear():
    _, q = standing(pitch=math.radians(5), roll=math.radians(6), head=(0.5, 0.1))
    ht = HeadTransform.from_measurements(TOP, q, roll_pitch(K.pose6(0, 0, 0, math.radians(6), math.radians(5))[:3, :3]))
    bearings = ht.rotation[:, 0]  # along the optical axis and to either side of it
    yaw = math.atan2(bearings[1], bearings[0])
    for a in (yaw - 0.3, yaw, yaw + 0.3):
        px, py = ht.pixel_of(1e6 * math.cos(a), 1e6 * math.sin(a), 0.0)
        assert float(py) == pytest.approx(float(ht.horizon_row(px)), abs=1e-3)
    (x0, y0), (x1, y1) = ht.horizon_points()
    assert (x0, x1) == (-0.5, 639.5)
    assert y1 != pytest.approx(y0, abs=1.0)  # the rolled torso tilts the horizon in the image
    # one pixel below the horizon meets the ground, one above does not
    col = np.array([100.0, 320.0, 500.0])
    row = ht.horizon_row(col)
    assert np.all(np.isfinite(ht.project(col, row + 1)[0]))
    assert np.all(np.isnan(ht.project(col, row - 1)[0]))


def test_points_behind_the_camera_have_no_pixel():
    _, q = standing()
    ht = HeadTransform.from_measurements(TOP, q, (0.0, 0.0))
    px, py = ht.pixel_of([2.0, -2.0], [0.0, 0.0], [0.0, 0.0])
    assert np.isfinite(px[0]) and np.isnan(px[1]) and np.isnan(py[1])
    assert ht.in_image(px, py).tolist() == [True, False]


def test_scaled_images_use_the_block_centres():
    _, q = standing(head=(0.2, 0.3))
    ht = HeadTransform.from_measurements(TOP, q, (0.0, 0.0))
    i, j = np.meshgrid(np.arange(0, 320, 37.0), np.arange(120, 240, 23.0))
    for s in (2, 8):
        if s == 8:
            i, j = i // 4, j // 4
        xa, ya = ht.project(i, j, scale=s)
        xf, yf = ht.project(s * i + (s - 1) / 2, s * j + (s - 1) / 2)
        np.testing.assert_allclose(xa, xf, atol=1e-9)
        np.testing.assert_allclose(ya, yf, atol=1e-9)
    assert ht.centre_px(2) == (159.5, 119.5)
    assert ht.focal_px(2) == pytest.approx(TOP.focal_px / 2)


def test_fov_corners_on_the_ground():
    _, q = standing(head=(0.0, 0.45))  # looking down: every corner of the bottom camera on the ground
    ht = HeadTransform.from_measurements(BOTTOM, q, (0.0, 0.0))
    fov = ht.fov_on_ground()
    for name, (px, py) in {"TL": (-0.5, -0.5), "TR": (319.5, -0.5), "BL": (-0.5, 239.5),
                           "BR": (319.5, 239.5), "C": (159.5, 119.5)}.items():
        got = ht.pixel_of(*fov[name], 0.0)
        np.testing.assert_allclose(np.array(got, float), [px, py], atol=1e-6)
    assert fov["TL"][1] > fov["TR"][1]  # image left is robot left
    assert fov["BL"][0] < fov["TL"][0]
    # head level: the top camera's upper corners are above the horizon -> cut at the range
    top = HeadTransform.from_measurements(TOP, standing()[1], (0.0, 0.0)).fov_on_ground(max_range_m=8.0)
    cam_xy = HeadTransform.from_measurements(TOP, standing()[1], (0.0, 0.0)).position_m[:2]
    for name in ("TL", "TR"):
        assert np.hypot(*(top[name] - cam_xy)) == pytest.approx(8.0)
    assert np.hypot(*(top["BL"] - cam_xy)) < 8.0


def test_bad_input_names_what_is_wrong():
    _, q = standing()
    with pytest.raises(ValueError, match="22 joint angles"):
        HeadTransform.from_measurements(TOP, q[:20], (0.0, 0.0))
    with pytest.raises(ValueError, match="imu_angle_rad"):
        HeadTransform.from_measurements(TOP, q)
    with pytest.raises(ValueError, match="tilt must be"):
        HeadTransform.from_measurements(TOP, q, (0.0, 0.0), tilt="gyro")
