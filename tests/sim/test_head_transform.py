"""HeadTransform against MuJoCo: the camera pose computed from what the robot measures (joint
angles, IMU angle, CameraInfo) equals MuJoCo's own camera pose within 1 mm and 0.1°, and the
ball's pixel predicted by `pixel_of` is where the renderer draws it.

Timing: `World._sense` takes the IMU angle from the torso orientation that MuJoCo computed at
the start of the tick's last physics substep, but the joint angles from the state after it, so
while the robot moves fast the two are 2 ms apart (up to 0.7° and 6 mm of camera error
mid-fall, 0.07° walking). `sense_now` re-reads the sensors at one instant so that the geometry
is compared alone. The sim's IMU angle has no noise (configs/robot/nao.toml: gyro and
accelerometer only).
"""
import math

import mujoco
import numpy as np
import pytest

from runtime.motion import kinematics as K
from runtime.motion.walk import Walk
from runtime.nao import JOINT_INDEX, JOINT_NAMES
from runtime.vision.head_transform import HeadTransform
from sim.models import build_nao
from sim.world import World

ROBOT = "blue1"
CAMERAS = ("top", "bottom")


def sense_now(world: World) -> None:
    """MuJoCo's derived quantities and the robot's sensors both from the current state."""
    mujoco.mj_forward(world.model, world.data)
    world._sense()


def mujoco_camera_in_ground(world: World, camera: str) -> np.ndarray:
    """MuJoCo's camera pose (x forward, y left, z up) in the frame on the ground below the
    torso with the torso's yaw: ground truth from data.cam_xpos / cam_xmat."""
    d = world.data
    torso = world.torso_ids[world.robot_ids.index(ROBOT)]
    rot = d.xmat[torso].reshape(3, 3)
    ground = K.transform(K.rot_z(math.atan2(rot[1, 0], rot[0, 0])), (d.xpos[torso][0], d.xpos[torso][1], 0.0))
    cid = world.camera_ids[(ROBOT, camera)]
    m = d.cam_xmat[cid].reshape(3, 3)  # columns: MuJoCo camera x (right), y (up), z (backward)
    cam = K.transform(np.stack([-m[:, 2], -m[:, 0], m[:, 1]], axis=1), d.cam_xpos[cid])
    return np.linalg.inv(ground) @ cam


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(position error in mm, rotation error in degrees)."""
    cos = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2
    return 1000 * float(np.linalg.norm(a[:3, 3] - b[:3, 3])), math.degrees(math.acos(np.clip(cos, -1.0, 1.0)))


def check(world: World, tilt: str = "imu", mm: float = 1.0, deg: float = 0.1) -> None:
    sense_now(world)
    robot = world.robots[ROBOT]
    for cam in CAMERAS:
        ht = HeadTransform.measure(robot, robot, cam, tilt=tilt)
        err_mm, err_deg = pose_error(ht.camera_in_ground, mujoco_camera_in_ground(world, cam))
        assert err_mm < mm and err_deg < deg, f"{cam} camera at t={world.time_s:.2f}: {err_mm:.3f} mm, {err_deg:.4f}°"


def command_head(world: World, yaw_deg: float, pitch_deg: float, ticks: int = 60) -> None:
    robot = world.robots[ROBOT]
    q = robot.joint_commands_rad()
    q[JOINT_INDEX["HeadYaw"]], q[JOINT_INDEX["HeadPitch"]] = math.radians(yaw_deg), math.radians(pitch_deg)
    robot.set_joint_commands_rad(q)
    world.step(ticks)


CROUCH = {"LHipPitch": -50, "RHipPitch": -50, "LKneePitch": 100, "RKneePitch": 100,
          "LAnklePitch": -52, "RAnklePitch": -52}
HEAD_POSES = [(0, 0), (-60, -30), (45, 25), (100, 0), (0, -38)]


def test_model_geometry_is_the_runtime_geometry(single):
    assert K.NECK_OFFSET_Z_M == build_nao.NECK_OFFSET_Z
    assert (K.SOLE_FRONT_M, K.SOLE_BACK_M, K.SOLE_INNER_M, K.SOLE_OUTER_M) == (
        build_nao.SOLE_FRONT, build_nao.SOLE_BACK, build_nao.SOLE_INNER, build_nao.SOLE_OUTER)
    assert K.FOOT_HEIGHT_M == build_nao.FOOT_HEIGHT
    for cam, pos, pitch_deg, size in (("top", (0.05871, 0, 0.06364), 1.2, (640, 480)),
                                      ("bottom", (0.05071, 0, 0.01774), 39.7, (320, 240))):
        info = single.robots[ROBOT].info(cam)
        np.testing.assert_allclose(info.pose_in_head, K.transform(K.rot_y(math.radians(pitch_deg)), pos), atol=1e-9)
        assert (info.width, info.height) == size
        assert math.degrees(info.fov_x_rad) == pytest.approx(60.97, abs=0.01)


@pytest.mark.parametrize("yaw_deg, pitch_deg", HEAD_POSES)
def test_standing_with_the_head_turned(single, yaw_deg, pitch_deg):
    command_head(single, yaw_deg, pitch_deg)
    check(single)
    check(single, tilt="legs")  # both soles flat on the ground: the legs alone know the tilt too


def test_crouched_and_turned_on_the_field(single):
    single.place_robot(ROBOT, 1.0, -2.0, 30.0, joints_deg=CROUCH | {"HeadYaw": -20, "HeadPitch": 20})
    single.step(80)
    check(single)
    check(single, tilt="legs")


def test_while_walking(single):
    robot = single.robots[ROBOT]
    walk = Walk(robot)
    q = walk.stance_pose_rad()
    single.place_robot(ROBOT, 0.0, 0.0, 0.0, joints_deg={n: math.degrees(q[i]) for i, n in enumerate(JOINT_NAMES)
                                                         if not n.startswith("Head")})
    single.controllers[ROBOT] = walk.update
    single.step(30)
    walk.start()
    walk.set_velocity(0.15, 0.0, 0.0)
    supports = set()
    for _ in range(8):  # instants spread over four steps: single and double support
        single.step(13)
        check(single)
        supports.add(HeadTransform.measure(robot, robot, "top").support)
    assert supports == {"L", "R"}


def test_pushed_mid_fall(single):
    single.step(50)
    single.push(ROBOT, (6.0, 0.0, 0.0))
    tilts = []
    for _ in range(40):
        single.step(2)
        tilt = math.degrees(math.acos(single.torso_upright(ROBOT)))
        if tilt > 45:
            break
        if tilt > 3:
            check(single)
            tilts.append(tilt)
    assert len(tilts) >= 5 and max(tilts) > 30  # checked all the way down to 30-45°


@pytest.mark.parametrize("camera, ball_xy, head_deg", [
    ("bottom", (0.55, 0.05), (0, 0)),
    ("bottom", (0.40, -0.20), (0, 0)),
    ("bottom", (0.45, 0.45), (40, 10)),
    ("top", (1.50, 0.30), (0, 0)),
    ("top", (2.50, -0.60), (0, 0)),
    ("top", (0.90, 0.60), (35, 20)),
])
def test_the_ball_is_rendered_where_pixel_of_puts_it(single, camera, ball_xy, head_deg):
    """Orange pixels' centroid vs pixel_of(ball centre), and back: project(centroid, z=r)."""
    single.place_robot(ROBOT, 0.3, -0.2, 15.0, joints_deg={"HeadYaw": head_deg[0], "HeadPitch": head_deg[1]})
    single.step(40)
    x, y, yaw = single.torso_pose(ROBOT)
    ground = K.transform(K.rot_z(yaw), (x, y, 0.0))
    ball = ground @ [*ball_xy, 0.0, 1.0]
    single.move_ball(ball[0], ball[1])
    sense_now(single)
    robot = single.robots[ROBOT]
    img = single.render_camera(ROBOT, camera).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    rows, cols = np.nonzero((r > 60) & (r > 1.5 * g) & (b < 0.4 * r))  # orange, shaded or lit
    assert rows.size > 50, "the ball is not in the image"
    ht = HeadTransform.measure(robot, robot, camera)
    radius = single.field.ball.radius_m
    px, py = ht.pixel_of(*ball_xy, radius)
    assert abs(cols.mean() - px) < 1.5 and abs(rows.mean() - py) < 1.5, (cols.mean(), rows.mean(), px, py)
    bx, by = ht.project(cols.mean(), rows.mean(), radius)
    dist = math.hypot(*ball_xy)
    assert math.hypot(bx - ball_xy[0], by - ball_xy[1]) < 0.01 * dist
