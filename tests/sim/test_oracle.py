"""Oracle percepts (sim/oracle.py) in real MuJoCo worlds: what a camera sees (field of view, ray-cast
occlusion by another robot), where it is (ball and posts against ground truth, the ball's pixel
against the renderer's segmentation), left/right post types, the configured noise, miss and
false-positive statistics, and determinism per seed."""
import math

import numpy as np
import pytest

from runtime.config import ConfigError
from sim.ground_truth import PixelClass, PixelClasses
from sim.oracle import (CORNER_L, DEFAULT_PATH, GOAL_BOTH, GOAL_LEFT, GOAL_RIGHT, BallOracleParams,
                        GoalOracleParams, OracleParams, OracleSource, load_oracle_params, oracle_rng)
from sim.scene import load_scene
from sim.world import World

EXACT = dict(range_sd_base_m=0.0, range_sd_frac=0.0, bearing_sd_base_deg=0.0, bearing_sd_per_m_deg=0.0,
             miss_base=0.0, miss_per_m=0.0, false_positive_rate=0.0)


def exact_params() -> OracleParams:
    """No noise, no misses, no false positives: the oracle reports ground truth of what is seen."""
    return OracleParams(ball=BallOracleParams(**EXACT), goal=GoalOracleParams(**EXACT))


def two_robot_world() -> World:
    data = load_scene("single").model_dump()
    data["robots"].append({"team": "red", "number": 1, "pose": (1.0, 3.5, 180.0)})
    return World(type(load_scene("single")).model_validate(data))


@pytest.fixture(scope="module")
def world():
    with two_robot_world() as w:
        yield w


def place(world: World, robot=(0.0, 0.0, 0.0), ball=(1.5, 0.3), other=(1.0, 3.5, 180.0)) -> None:
    world.place_robot("blue1", *robot)
    world.place_robot("red1", *other)
    world.move_ball(*ball)


def relative(world: World, xy) -> tuple[float, float]:
    """(distance, bearing) of a field point from blue1's torso (ground truth)."""
    x, y, yaw = world.torso_pose("blue1")
    dx, dy = xy[0] - x, xy[1] - y
    return math.hypot(dx, dy), math.atan2(dy, dx) - yaw


def test_a_ball_in_front_is_reported_where_it_is_and_where_the_renderer_draws_it(world):
    place(world, ball=(1.5, 0.3))
    out = OracleSource(world, "blue1", exact_params()).percepts("top")
    ball = out["vcm.ball"]
    assert set(out) == {"vcm.ball", "vcm.goal", "vcm.corner"}
    assert ball["detect"] == 1
    r, a = relative(world, (1.5, 0.3))
    assert ball["r"] == pytest.approx(r, abs=0.01)
    assert math.atan2(ball["v"][1], ball["v"][0]) == pytest.approx(a, abs=math.radians(0.3))
    assert ball["v"][2] == pytest.approx(world.field.ball.radius_m, abs=0.005) and ball["v"][3] == 1
    assert ball["dr"] == pytest.approx(0.25 * ball["r"]) and ball["da"] == pytest.approx(math.radians(10))
    # the pixel fields are where the renderer draws the ball (label A = half the camera's pixels)
    seg = PixelClasses(world.model).render(world, "blue1", "top")
    ys, xs = np.nonzero(seg == PixelClass.BALL)
    assert len(xs) > 20
    assert ball["centroid"] == pytest.approx([xs.mean() / 2, ys.mean() / 2], abs=1.0)
    assert ball["axisMajor"] == pytest.approx((xs.max() - xs.min() + 1) / 2, abs=1.5)


def test_with_the_default_noise_the_ball_is_within_four_sigma(world):
    place(world, ball=(1.5, 0.3))
    params = load_oracle_params()
    params.ball.miss_per_m = 0.0
    src = OracleSource(world, "blue1", params, oracle_rng(3, 0))
    r, a = relative(world, (1.5, 0.3))
    for _ in range(20):
        ball = src.percepts("top")["vcm.ball"]
        assert ball["detect"] == 1
        assert abs(ball["r"] - r) < 4 * 0.25 * r
        assert abs(math.atan2(ball["v"][1], ball["v"][0]) - a) < 4 * math.radians(10)


def test_nothing_is_reported_for_a_ball_behind_the_robot(world):
    place(world, ball=(-1.5, 0.0))
    src = OracleSource(world, "blue1", exact_params())
    for cam in ("top", "bottom"):
        assert src.percepts(cam)["vcm.ball"]["detect"] == 0
    place(world, ball=(1.5, 0.0))  # the same setup sees a ball in front
    assert src.percepts("top")["vcm.ball"]["detect"] == 1


def test_a_robot_between_blocks_the_ball(world):
    src = OracleSource(world, "blue1", exact_params())
    place(world, ball=(2.0, 0.0), other=(1.0, 0.0, 180.0))
    out = src.percepts("top")
    assert out["vcm.ball"]["detect"] == 0
    assert out["vcm.ball"]["v"] == [0.0, 0.0, 0.0, 0.0]
    # the ball is in the image: only the ray cast hides it
    ht = src.view("top")
    px, py = ht.pixel_of(2.0, 0.0, world.field.ball.radius_m)
    assert ht.in_image(px, py)
    place(world, ball=(2.0, 0.0), other=(1.0, 1.0, 180.0))  # moved aside: seen
    assert src.percepts("top")["vcm.ball"]["detect"] == 1


def test_both_posts_of_the_goal_ahead_left_first(world):
    place(world, robot=(2.5, 0.0, 0.0), ball=(-2.0, 0.0))
    goal = OracleSource(world, "blue1", exact_params()).percepts("top")["vcm.goal"]
    assert goal["detect"] == 1 and goal["type"] == GOAL_BOTH and goal["color"] == 2  # yellow
    px = world.field.field.length_m / 2 + world.field.goal.post_setback_m
    py = (world.field.goal.inner_width_m + world.field.goal.post_diameter_m) / 2
    x, y, _ = world.torso_pose("blue1")
    assert goal["v1"][:2] == pytest.approx([px - x, py - y], abs=0.02)  # left post (+y)
    assert goal["v2"][:2] == pytest.approx([px - x, -py - y], abs=0.02)
    assert goal["postCentroid1"][0] < goal["postCentroid2"][0]
    assert goal["postOrientation1"] == pytest.approx(math.pi / 2, abs=0.05)
    box = goal["postBoundingBox1"]
    assert box[0] < goal["postCentroid1"][0] < box[1] and box[2] < goal["postCentroid1"][1] < box[3]


@pytest.mark.parametrize("yaw, kind, post_y", [(40.0, GOAL_LEFT, 1), (-40.0, GOAL_RIGHT, -1)])
def test_a_single_post_is_typed_by_the_crossbar_beside_it(world, yaw, kind, post_y):
    place(world, robot=(3.0, 0.0, yaw), ball=(-2.0, 0.0))
    goal = OracleSource(world, "blue1", exact_params()).percepts("top")["vcm.goal"]
    assert goal["detect"] == 1 and goal["type"] == kind
    assert goal["v2"] == [0.0, 0.0, 0.0, 0.0]
    r, a = relative(world, (4.53, post_y * 0.8))
    assert math.hypot(*goal["v1"][:2]) == pytest.approx(r, abs=0.02)
    assert math.atan2(goal["v1"][1], goal["v1"][0]) == pytest.approx(a, abs=0.01)


def test_the_goal_behind_is_not_seen_only_the_far_one_ahead(world):
    place(world, robot=(3.5, 0.0, 180.0), ball=(-2.0, 0.0))
    src = OracleSource(world, "blue1", exact_params())
    goal = src.percepts("top")["vcm.goal"]
    assert goal["detect"] == 1 and goal["type"] == GOAL_BOTH
    far = relative(world, (-4.53, -0.8))[0]  # the goal 8 m ahead, not the one 1 m behind
    assert math.hypot(*goal["v1"][:2]) == pytest.approx(far, abs=0.02)
    src.params.goal.max_range_m = 6.0
    assert src.percepts("top")["vcm.goal"]["detect"] == 0


def test_noise_misses_and_false_positives_follow_the_configured_model(world):
    place(world, ball=(2.0, 0.5))
    ball = BallOracleParams(range_sd_base_m=0.02, range_sd_frac=0.1, bearing_sd_base_deg=3.0,
                            bearing_sd_per_m_deg=0.5, miss_base=0.2, miss_per_m=0.05, false_positive_rate=0.1)
    src = OracleSource(world, "blue1", OracleParams(ball=ball), oracle_rng(7, 0))
    r, a = relative(world, (2.0, 0.5))
    draws = [src.percepts("top")["vcm.ball"] for _ in range(1500)]
    seen = [d for d in draws if d["detect"]]
    assert len(seen) / len(draws) == pytest.approx(1 - (0.2 + 0.05 * r), abs=0.04)
    dr = np.array([d["r"] for d in seen]) - r
    da = np.array([math.atan2(d["v"][1], d["v"][0]) for d in seen]) - a
    sd_r, sd_a = 0.02 + 0.1 * r, math.radians(3.0 + 0.5 * r)
    assert abs(dr.mean()) < 0.1 * sd_r and abs(da.mean()) < 0.1 * sd_a
    assert dr.std() == pytest.approx(sd_r, rel=0.2) and da.std() == pytest.approx(sd_a, rel=0.2)
    # false positives when the ball is not seen, somewhere on the ground in the image
    place(world, ball=(-2.0, 0.0))
    false = [src.percepts("top")["vcm.ball"] for _ in range(1500)]
    hits = [d for d in false if d["detect"]]
    assert len(hits) / len(false) == pytest.approx(0.1, abs=0.025)
    ht = src.view("top")
    for d in hits[:20]:
        assert d["v"][0] > 0 and math.hypot(*d["v"][:2]) <= ball.max_range_m + 1e-9
        assert ht.in_image(*(c * 2 for c in d["centroid"]))


def test_the_same_seed_gives_the_same_percepts(world):
    place(world, robot=(2.5, 0.0, 0.0), ball=(3.5, 0.2))

    def run(seed):
        src = OracleSource(world, "blue1", load_oracle_params(), oracle_rng(seed, 0))
        return [src.percepts(cam) for _ in range(15) for cam in ("top", "bottom")]

    first = run(5)
    assert any(p["vcm.ball"]["detect"] for p in first) and any(p["vcm.goal"]["detect"] for p in first)
    assert run(5) == first
    assert run(6) != first


def test_the_shipped_file_is_the_schema_defaults_and_bad_values_are_named(tmp_path):
    shipped = load_oracle_params(DEFAULT_PATH)  # fitted by `touchline bench vision` from the real detectors
    upper = OracleParams()  # the schema's defaults: UPenn's stated errors as upper bounds
    assert shipped.ball.range_sd_frac < upper.ball.range_sd_frac and shipped.goal.miss_per_m > 0
    bad = tmp_path / "oracle.toml"
    bad.write_text("[ball]\nmiss_per_m = 3.0\n")
    with pytest.raises(ConfigError) as err:
        load_oracle_params(bad)
    assert "ball.miss_per_m" in str(err.value) and str(bad) in str(err.value)


def test_a_field_corner_ahead_is_an_l_corner_with_its_two_lines(world):
    place(world, robot=(3.5, 2.0, 45.0), ball=(-2.0, 0.0))
    params = exact_params()
    params.corner = params.corner.model_copy(update=EXACT)
    corner = OracleSource(world, "blue1", params).percepts("top")["vcm.corner"]
    assert corner["detect"] == 1 and corner["type"] == CORNER_L
    x, y, yaw = world.torso_pose("blue1")

    def ground(fx, fy):
        c, s = math.cos(yaw), math.sin(yaw)
        return [c * (fx - x) + s * (fy - y), -s * (fx - x) + c * (fy - y)]

    arm = params.corner.arm_m
    assert corner["v"][:2] == pytest.approx(ground(4.5, 3.0), abs=0.02)
    assert corner["v1"][:2] == pytest.approx(ground(4.5 - arm, 3.0), abs=0.02)  # along the sideline
    assert corner["v2"][:2] == pytest.approx(ground(4.5, 3.0 - arm), abs=0.02)  # along the goal line
