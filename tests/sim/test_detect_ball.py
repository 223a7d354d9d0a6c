"""The ball detector on rendered frames (sim World("single"), the robot standing, the ball put at
known spots): right distance and bearing in both cameras, nothing where there is no ball, every
rejection named, no exception on degenerate frames."""
import math

import numpy as np
import pytest

from runtime.nao import JOINT_INDEX
from runtime.vision.detect_ball import BallParams, detect_ball, load_ball_params
from runtime.vision.frame import SCALE_B, VisionFrame
from runtime.vision.label import color_count, label_b
from runtime.vision.labels import ORANGE
from sim.world import World
from tests.sim.vision_table import frame
from tests.sim.vision_truth import in_robot_frame

ROBOT = "blue1"
CHECKS = {"orange count", "area", "fill rate", "distance agreement", "height", "ground"}


@pytest.fixture(scope="module")
def world():
    with World("single") as w:
        w.step(20)
        yield w


@pytest.fixture(scope="module")
def params() -> BallParams:
    return load_ball_params()


def head(world, yaw_deg: float, pitch_deg: float) -> None:
    robot = world.robots[ROBOT]
    q = robot.joint_commands_rad()
    q[JOINT_INDEX["HeadYaw"]], q[JOINT_INDEX["HeadPitch"]] = math.radians(yaw_deg), math.radians(pitch_deg)
    robot.set_joint_commands_rad(q)
    world.step(60)


def put_ball(world, dist: float, bearing_deg: float) -> tuple[float, float]:
    """The ball at (dist, bearing) from the robot's torso; returns its (x, y) in the robot frame."""
    rx, ry, yaw = world.torso_pose(ROBOT)
    a = yaw + math.radians(bearing_deg)
    world.move_ball(rx + dist * math.cos(a), ry + dist * math.sin(a))
    world.step(1)
    return in_robot_frame(world, ROBOT, *world.ball_position()[:2])


# (camera, distance m, bearing deg, head yaw deg, head pitch deg)
SPOTS = [("bottom", 0.3, 0, 0, 0), ("bottom", 0.5, 25, 0, 0), ("bottom", 0.8, -20, 0, 0), ("bottom", 1.2, 10, 0, 0),
         ("bottom", 0.6, 60, 50, 0),
         ("top", 1.5, 0, 0, 0), ("top", 2.0, -25, 0, 0), ("top", 3.0, 20, 0, 0), ("top", 4.0, -10, 0, 0),
         ("top", 2.5, 55, 40, 0), ("top", 1.0, -10, 0, 20)]


@pytest.mark.parametrize("cam, dist, bearing, yaw, pitch", SPOTS)
def test_a_ball_at_a_known_spot_is_found_there(world, params, cam, dist, bearing, yaw, pitch):
    head(world, yaw, pitch)
    tx, ty = put_ball(world, dist, bearing)
    ball = detect_ball(frame(world, ROBOT, cam), params)
    assert ball.detect == 1, [r.text() for r in ball.rejected]
    x, y, z, one = ball.v
    r_true = math.hypot(tx, ty)
    assert abs(ball.r - r_true) <= 0.10 * r_true + 0.02, (ball.r, r_true)
    assert math.hypot(x, y) == pytest.approx(ball.r)
    bearing_err = math.degrees(math.atan2(y, x) - math.atan2(ty, tx))
    assert abs((bearing_err + 180) % 360 - 180) <= 3.0
    assert (z, one) == (pytest.approx(params.diameter_m / 2), 1.0)
    assert ball.dr == pytest.approx(0.25 * ball.r) and ball.da == pytest.approx(math.radians(10))
    w, h = frame(world, ROBOT, cam).size_a
    assert 0 <= ball.centroid[0] < w and -ball.axisMajor <= ball.centroid[1] < h + ball.axisMajor
    assert ball.axisMajor >= ball.axisMinor > 0
    assert set(ball.to_vcm()) == {"detect", "centroid", "v", "r", "dr", "da", "axisMajor", "axisMinor"}


def test_no_ball_in_view_is_no_ball(world, params):
    head(world, 0, 0)
    rx, ry, _ = world.torso_pose(ROBOT)
    world.move_ball(rx - 2.0, ry)  # behind the robot
    world.step(1)
    for cam in ("top", "bottom"):
        ball = detect_ball(frame(world, ROBOT, cam), params)
        assert ball.detect == 0 and ball.r == 0.0
        assert all(r.detector == "ball" and r.check in CHECKS for r in ball.rejected)


def test_team_markers_and_robots_are_not_a_ball(params):
    """blue2 of the default scene looks at the red robots (pink markers) with the ball behind it."""
    with World("default") as w:
        rx, ry, _ = w.torso_pose("blue2")
        w.move_ball(rx - 1.5, ry)
        w.step(5)
        for cam in ("top", "bottom"):
            f = frame(w, "blue2", cam)
            ball = detect_ball(f, params)
            assert ball.detect == 0, (cam, ball)


def test_a_blob_that_is_too_small_for_its_place_is_rejected_by_name(world, params):
    """Shrink the ball in the label image (keep its centre pixel block only): the size says far,
    the projection says near, and the rejection names the check."""
    head(world, 0, 0)
    put_ball(world, 2.0, 0)
    f = frame(world, ROBOT, "top")
    ys, xs = np.nonzero(f.label_a & ORANGE)
    a = f.label_a & ~np.uint8(ORANGE)
    cy, cx = int(ys.mean()), int(xs.mean())
    a[cy - 1:cy + 2, cx - 1:cx + 2] |= np.uint8(ORANGE)  # a 3x3 orange blob where the ball was
    small = VisionFrame(f.camera, f.time_s, f.yuyv, a, label_b(a, SCALE_B), f.transform, color_count(a))
    p = params.model_copy(update={"min_area": 1.0, "min_color": 1.0})
    ball = detect_ball(small, p)
    assert ball.detect == 0
    assert [r.check for r in ball.rejected] == ["distance agreement"]
    assert "outside" in ball.rejected[0].text()


def test_a_ball_in_the_air_fails_the_height_check(world, params):
    """The real ball's label pixels moved up the image as far as the ball would be 0.5 m up."""
    head(world, 0, 0)
    put_ball(world, 2.0, 0)
    f = frame(world, ROBOT, "top")
    t = f.transform
    bx, by = in_robot_frame(world, ROBOT, *world.ball_position()[:2])
    _, row_up = t.pixel_of(bx, by, 0.5, 2)
    _, row = t.pixel_of(bx, by, 0.0325, 2)
    shift = int(round(row - row_up))
    a = f.label_a.copy()
    orange = (a & ORANGE) != 0
    a[orange] = 0
    moved = np.roll(orange, -shift, axis=0)
    a[moved] = ORANGE
    up = VisionFrame(f.camera, f.time_s, f.yuyv, a, label_b(a, SCALE_B), f.transform, color_count(a))
    ball = detect_ball(up, params.model_copy(update={"distance_ratio": (0.0, 100.0)}))
    assert ball.detect == 0 and [r.check for r in ball.rejected] == ["height"]


def test_a_ball_with_no_field_below_fails_the_ground_check(world, params):
    head(world, 0, 0)
    put_ball(world, 2.0, 0)
    f = frame(world, ROBOT, "top")
    a = f.label_a.copy()
    a[(a & ORANGE) == 0] = 0  # nothing but the ball: no carpet, no lines
    bare = VisionFrame(f.camera, f.time_s, f.yuyv, a, label_b(a, SCALE_B), f.transform, color_count(a))
    ball = detect_ball(bare, params)
    assert ball.detect == 0 and [r.check for r in ball.rejected] == ["ground"]
    assert detect_ball(bare, params.model_copy(update={"ground_check": False})).detect == 1


def degenerate_frames(world):
    for cam in ("top", "bottom"):
        f = frame(world, ROBOT, cam)
        h, w = f.label_a.shape
        rng = np.random.default_rng(3)
        for a in (np.zeros((h, w), np.uint8), np.full((h, w), ORANGE, np.uint8),
                  np.full((h, w), 255, np.uint8), rng.integers(0, 256, (h, w), dtype=np.uint8),
                  ((rng.random((h, w)) < 0.3) * int(ORANGE)).astype(np.uint8)):
            yield VisionFrame(cam, 0.0, f.yuyv, a, label_b(a, SCALE_B), f.transform, color_count(a))


def test_degenerate_frames_do_not_raise(world, params):
    for f in degenerate_frames(world):
        ball = detect_ball(f, params)
        assert ball.detect in (0, 1)
        assert all(r.check in CHECKS for r in ball.rejected)
