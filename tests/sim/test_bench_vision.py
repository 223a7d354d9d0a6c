"""The vision benchmark's own logic (tests/bench/bench_vision.py): the visibility criterion, the
matching of detections, the oracle fit and its TOML, the PASS/FAIL lines, the scene generator's
seeds, and its quick options."""
import inspect
import math
import tomllib

import numpy as np
import pytest

from server.cli_bench import load
from sim.oracle import OracleParams, load_oracle_params

bench = load("vision")


def test_quick_options_are_options_of_run_with_their_types():
    params = inspect.signature(bench.run).parameters
    for name, value in bench.QUICK.items():
        assert name in params and type(value) is type(params[name].default), name


def test_sphere_image_area_on_the_axis_is_the_disc_and_grows_off_axis():
    f, r = 500.0, 0.0325
    on_axis = bench.sphere_image_area_px(f, r, np.array([2.0, 0.0, 0.0]))
    # on the axis: a disc of radius f·tan(asin(r/d))
    alpha = math.asin(r / 2.0)
    assert on_axis == pytest.approx(math.pi * (f * math.tan(alpha)) ** 2, rel=1e-9)
    assert on_axis == pytest.approx(math.pi * (f * r / 2.0) ** 2, rel=1e-3)
    # the same distance 30° off the axis images larger (stretched radially), behind the camera nothing
    d = 2.0
    off = bench.sphere_image_area_px(f, r, np.array([d * math.cos(math.radians(30)), d * math.sin(math.radians(30)), 0]))
    assert off > on_axis * 1.2
    assert bench.sphere_image_area_px(f, r, np.array([-2.0, 0.0, 0.0])) == 0.0
    assert bench.sphere_image_area_px(f, r, np.array([0.01, 0.0, 0.0])) == 0.0  # camera inside the ball


def test_visible_needs_half_the_image_and_the_range():
    assert bench.visible(50, 100, 3.0)
    assert not bench.visible(49, 100, 3.0)
    assert not bench.visible(100, 100, 4.01)
    assert not bench.visible(0, 0, 1.0)  # not in front of the camera


def test_a_detection_matches_within_half_a_metre_or_a_quarter_of_the_distance():
    assert bench.matches((1.4, 0.0), (1.0, 0.0))          # 0.4 m off at 1 m: within 0.5 m
    assert not bench.matches((1.6, 0.0), (1.0, 0.0))      # 0.6 m off at 1 m
    assert bench.matches((3.7, 0.0), (3.0, 0.0))          # 0.7 m off at 3 m: within 25 % (0.75 m)
    assert not bench.matches((3.8, 0.0), (3.0, 0.0))
    assert not bench.matches((0.0, 3.0), (3.0, 0.0))      # the right distance in the wrong direction
    assert bench.bearing_error_deg((1.0, 1.0), (1.0, -1.0)) == pytest.approx(90.0)
    assert bench.bearing_error_deg((-1.0, 0.01), (-1.0, -0.01)) == pytest.approx(1.146, abs=1e-3)


def test_fit_sd_recovers_a_linear_noise_model():
    rng = np.random.default_rng(1)
    r = rng.uniform(0.2, 4.0, 20000)
    err = rng.normal(0.0, 0.02 + 0.05 * r)
    base, frac = bench.fit_sd(r, err)
    assert base == pytest.approx(0.02, abs=0.005)
    assert frac == pytest.approx(0.05, abs=0.005)
    # a constant sd gives no slope; never negative coefficients
    base, frac = bench.fit_sd(r, rng.normal(0.0, 0.1, r.size))
    assert base == pytest.approx(0.1, abs=0.01) and 0.0 <= frac < 0.005


def test_fit_miss_recovers_a_linear_miss_probability():
    rng = np.random.default_rng(2)
    r = rng.uniform(0.0, 4.0, 20000)
    missed = rng.random(r.size) < 0.02 + 0.05 * r
    base, per_m, top = bench.fit_miss(r, missed)
    assert base == pytest.approx(0.02, abs=0.01)
    assert per_m == pytest.approx(0.05, abs=0.01)
    assert top == pytest.approx(0.22, abs=0.02)
    assert bench.fit_miss(r, np.zeros(r.size)) == (0.0, 0.0, 0.0)


def test_fitted_model_prints_as_a_loadable_oracle_toml(tmp_path):
    current = load_oracle_params()
    stats = bench.KindStats(r_hit=[0.5, 1.0, 2.0, 3.0], range_err=[0.01, -0.03, 0.05, -0.08],
                            bearing_err=[0.5, -1.0, 1.0, -2.0], r_seen=[0.5, 1.0, 2.0, 3.0, 3.5],
                            missed=[0, 0, 0, 0, 1], empty_frames=50, false_frames=1)
    fits = {"ball": bench.fitted_noise(stats, current.ball)}
    assert fits["ball"]["false_positive_rate"] == pytest.approx(0.02)
    assert fits["ball"]["range_sd_frac"] > 0
    text = bench.oracle_toml(fits, current)
    data = tomllib.loads(text)
    data["visibility"] = current.visibility.model_dump()
    params = OracleParams.model_validate(data)  # pastes into configs/vision/oracle.toml as is
    assert params.ball.false_positive_rate == pytest.approx(0.02)
    assert params.goal == current.goal  # no goal data: the current values
    assert params.ball.min_diameter_px == current.ball.min_diameter_px


def test_figure_lines_say_pass_or_fail_against_the_bar():
    assert bench.figure_line("ball_recall", 0.95).endswith("PASS")
    assert bench.figure_line("ball_recall", 0.89).endswith("FAIL")
    assert bench.figure_line("top_ms", 8.5).endswith("FAIL")
    assert bench.figure_line("ball_precision", float("nan")).endswith("FAIL")
    assert "PASS" not in bench.figure_line("ball_bearing_err_deg", 1.0)


def test_scene_seeds_never_reach_the_colortable_training_seeds():
    with pytest.raises(ValueError, match="10000"):
        bench.run(scenes=10, seed=9_995)


def test_scene_placement_is_seeded_on_the_field_and_keeps_robots_apart():
    ids = ["blue1", "blue2", "blue3", "red1", "red2"]
    a = bench.scene_placement(7, ids, 4.5, 3.0, 4.53)
    assert a == bench.scene_placement(7, ids, 4.5, 3.0, 4.53)
    assert a != bench.scene_placement(8, ids, 4.5, 3.0, 4.53)
    for s in range(50):
        p = bench.scene_placement(s, ids, 4.5, 3.0, 4.53)
        assert abs(p.observer[0]) <= 4.5 and abs(p.observer[1]) <= 3.0
        assert abs(p.ball[0]) <= 4.8 and abs(p.ball[1]) <= 3.3
        assert -119.5 <= p.head_deg[0] <= 119.5 and -38.5 <= p.head_deg[1] <= 29.5
        assert "blue1" not in p.others and len(p.others) <= 3
        spots = [p.observer[:2]] + [o[:2] for o in p.others.values()]
        for i in range(len(spots)):
            for j in range(i + 1, len(spots)):
                assert math.dist(spots[i], spots[j]) > 0.4
