"""The goal-post detector on rendered frames (sim World("single"), the robot standing at known
places before the +x goal): a post left of the crossbar is typed left and one right of it right,
two posts in view are both found, each within 10 % of its true place; lines and robots are not
posts; every rejection is named; degenerate frames do not raise."""
import math

import numpy as np
import pytest

from runtime.vision.detect_goal import BOTH, LEFT, RIGHT, GoalParams, detect_goal, load_goal_params
from runtime.vision.frame import SCALE_B, VisionFrame
from runtime.vision.label import color_count, label_b
from runtime.vision.labels import YELLOW
from sim.world import World
from tests.sim.vision_table import frame
from tests.sim.vision_truth import in_robot_frame, posts

ROBOT = "blue1"
CHECKS = {"yellow count", "area", "orientation", "fill extent", "aspect ratio", "edge margin", "bad colour",
          "width for distance", "width at foot",
          "post separation", "area (unknown post)"}


@pytest.fixture(scope="module")
def world():
    with World("single") as w:
        w.move_ball(-3.0, 0.0)
        yield w


@pytest.fixture(scope="module")
def params() -> GoalParams:
    return load_goal_params()


def look(world, params, x, y, yaw_deg, cam="top"):
    world.place_robot(ROBOT, x, y, yaw_deg)
    world.step(30)
    truth = {k: in_robot_frame(world, ROBOT, *xy) for k, xy in posts(world).items()}
    return detect_goal(frame(world, ROBOT, cam), params), truth


def near(v, truth) -> bool:
    d = math.hypot(*truth)
    return math.hypot(v[0] - truth[0], v[1] - truth[1]) <= 0.10 * d


def assert_named(goal):
    assert all(r.detector == "goal" and r.check in CHECKS for r in goal.rejected), [r.text() for r in goal.rejected]


@pytest.mark.parametrize("x, y, yaw", [(3.6, 0.0, 40.0), (2.5, 0.8, 20.0), (3.2, 1.6, -10.0)])
def test_a_post_left_of_the_crossbar_is_typed_left(world, params, x, y, yaw):
    goal, truth = look(world, params, x, y, yaw)
    assert goal.detect == 1 and goal.type == LEFT, (goal.type, [r.text() for r in goal.rejected])
    assert near(goal.v1, truth["left"]), (goal.v1, truth)
    assert goal.v1[2:] == (0.0, 1.0) and goal.v2 == (0.0, 0.0, 0.0, 1.0)
    assert_named(goal)


@pytest.mark.parametrize("x, y, yaw", [(3.6, 0.0, -40.0), (3.0, -1.5, 10.0), (3.3, 1.0, -35.0)])
def test_a_post_right_of_the_crossbar_is_typed_right(world, params, x, y, yaw):
    goal, truth = look(world, params, x, y, yaw)
    assert goal.detect == 1 and goal.type == RIGHT, (goal.type, [r.text() for r in goal.rejected])
    assert near(goal.v1, truth["right"]), (goal.v1, truth)
    assert_named(goal)


@pytest.mark.parametrize("x, y, yaw", [(0.0, 0.0, 0.0), (1.5, 0.0, 0.0), (2.5, 0.8, -20.0), (2.0, 2.0, -20.0)])
def test_two_posts_in_view_are_both_found(world, params, x, y, yaw):
    goal, truth = look(world, params, x, y, yaw)
    assert goal.detect == 1 and goal.type == BOTH, [r.text() for r in goal.rejected]
    assert near(goal.v1, truth["left"]) and near(goal.v2, truth["right"]), (goal.v1, goal.v2, truth)
    # consistent: v1 is the left one, and they are a goal's width apart
    assert goal.postCentroid1[0] < goal.postCentroid2[0]
    width = math.hypot(goal.v1[0] - goal.v2[0], goal.v1[1] - goal.v2[1])
    assert width == pytest.approx(1.6, rel=0.12)
    x0, x1, y0, y1 = goal.postBoundingBox1
    assert x0 <= goal.postCentroid1[0] <= x1 and y0 <= goal.postCentroid1[1] <= y1
    assert goal.postAxis1[0] > 2.5 * goal.postAxis1[1] > 0 and goal.postOrientation1 > math.radians(60)
    vcm = goal.to_vcm()
    assert set(vcm) == {"detect", "color", "type", "v1", "v2", "postBoundingBox1", "postBoundingBox2",
                        "postCentroid1", "postCentroid2", "postAxis1", "postAxis2", "postOrientation1",
                        "postOrientation2"}
    assert vcm["color"] == int(YELLOW)


def test_lines_robots_and_markers_are_not_posts(params):
    """blue2 in the default scene looks down the field over lines, the centre circle and robots
    with their team markers, away from both goals (+y side): no post."""
    with World("default") as w:
        for rid, (x, y, yaw) in (("blue2", (-0.5, 0.0, 90.0)), ("blue4", (0.0, 0.6, -90.0))):
            w.place_robot(rid, x, y, yaw)
        w.step(20)
        for rid in ("blue2", "blue4"):
            for cam in ("top", "bottom"):
                goal = detect_goal(frame(w, rid, cam), params)
                assert goal.detect == 0, (rid, cam, goal)
                assert_named(goal)


def test_a_crossbar_alone_is_no_post(world, params):
    """Keep only the crossbar's rows of a goal seen whole: a horizontal bar, no post."""
    world.place_robot(ROBOT, 1.5, 0.0, 0.0)
    world.step(30)
    f = frame(world, ROBOT, "top")
    goal = detect_goal(f, params)
    assert goal.type == BOTH
    top = int(min(goal.postBoundingBox1[2], goal.postBoundingBox2[2]))
    a = f.label_a.copy()
    yellow = (a & YELLOW) != 0
    a[yellow] = 0
    bar = np.zeros_like(yellow)
    bar[top:top + 12] = yellow[top:top + 12]
    a[bar] = YELLOW
    only_bar = VisionFrame(f.camera, f.time_s, f.yuyv, a, label_b(a, SCALE_B), f.transform, color_count(a))
    g = detect_goal(only_bar, params)
    assert g.detect == 0, g  # no column of the bar is post-like: not even a candidate
    assert_named(g)


def test_degenerate_frames_do_not_raise(world, params):
    rng = np.random.default_rng(5)
    for cam in ("top", "bottom"):
        f = frame(world, ROBOT, cam)
        h, w = f.label_a.shape
        stripes = np.zeros((h, w), np.uint8)
        stripes[:, ::7] = YELLOW  # thin vertical yellow lines
        for a in (np.zeros((h, w), np.uint8), np.full((h, w), YELLOW, np.uint8), np.full((h, w), 255, np.uint8),
                  rng.integers(0, 256, (h, w), dtype=np.uint8), stripes,
                  ((rng.random((h, w)) < 0.4) * int(YELLOW)).astype(np.uint8)):
            goal = detect_goal(VisionFrame(cam, 0.0, f.yuyv, a, label_b(a, SCALE_B), f.transform, color_count(a)),
                               params)
            assert goal.detect in (0, 1)
            assert_named(goal)
