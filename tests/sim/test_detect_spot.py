"""The penalty spot on rendered frames: robots placed where the 2013 penalty marks (x = ±2.7 m)
are in view, against their true position in the robot's ground frame; no spot where none is."""

import numpy as np
import pytest

from runtime.vision.detect_spot import SpotParams, detect_spot, load_spot_params
from runtime.vision.frame import VisionFrame
from runtime.vision.label import color_count, label_b
from tests.sim.test_detect_lines import LANDMARKS, degenerate_frames, frame_at, to_robot
from sim.world import World

SPOT_CHECKS = {"white pixels", "width", "height", "edge distance", "green around", "distance"}


@pytest.fixture(scope="module")
def world():
    with World("single") as w:
        yield w


@pytest.fixture(scope="module")
def params() -> SpotParams:
    return load_spot_params()


def assert_checks_named(out):
    for r in out.rejected:
        assert r.detector == "spot" and r.check in SPOT_CHECKS and r.text(), r


@pytest.mark.parametrize("pose, cam, mark", [
    ((1.2, 0.0, 0.0, 15.0), "top", "penalty_mark_pos_x"),
    ((0.0, 0.0, 0.0, 5.0), "top", "penalty_mark_pos_x"),
    ((1.8, 0.6, -25.0, 20.0), "top", "penalty_mark_pos_x"),
    ((-1.5, -0.4, 170.0, 18.0), "top", "penalty_mark_neg_x"),
    ((2.35, 0.0, 0.0, 10.0), "bottom", "penalty_mark_pos_x"),
], ids=["1.5m", "2.7m", "yawed", "other-half", "bottom"])
def test_the_penalty_spot_in_view_is_found_within_10pct_of_its_distance(world, params, pose, cam, mark):
    out = detect_spot(frame_at(world, *pose, cam=cam), params)
    assert_checks_named(out)
    truth = to_robot(world, LANDMARKS[mark].xy)
    dist = float(np.hypot(*truth))
    assert out.detect == 1, f"no spot at {truth}: {[r.text() for r in out.rejected]}"
    err = float(np.hypot(*np.subtract(out.v, truth)))
    print(f"{pose} {cam}: spot at {truth.round(3)} ({dist:.2f} m), found {np.round(out.v, 3)}, error {100 * err / dist:.1f} %")
    assert err <= 0.1 * dist
    vcm = out.to_vcm()
    assert vcm["detect"] == 1.0 and vcm["v"][:2] == list(out.v) and vcm["v"][3] == 1.0


@pytest.mark.parametrize("pose, cam", [((0.0, 0.0, 90.0, 15.0), "top"), ((0.0, 0.0, 0.0, 20.0), "bottom"),
                                       ((3.4, -2.3, 30.0, 15.0), "top"), ((3.0, 0.5, 0.0, 20.0), "top")],
                         ids=["centre-line", "centre-mark-below", "box-corner", "box-lines"])
def test_no_spot_where_there_is_none(world, params, pose, cam):
    # lines, the centre mark on the centre line, the circle, box corners: white on green, not a spot
    out = detect_spot(frame_at(world, *pose, cam=cam), params)
    assert_checks_named(out)
    assert out.detect == 0, f"spurious spot at {out.v}"
    assert out.to_vcm() == {"detect": 0.0, "v": [0.0, 0.0, 0.0, 0.0], "centroid": [0.0, 0.0]}


def test_degenerate_frames_do_not_raise(world, params):
    for pitch in (20.0, -38.0):
        transform = frame_at(world, 0.0, 0.0, 0.0, pitch).transform
        for name, f in degenerate_frames(transform):
            out = detect_spot(f, params)
            assert_checks_named(out)
            if name in ("zeros", "green"):
                assert out.detect == 0 and out.rejected[0].check == "white pixels", name
    small = np.zeros((120, 160), np.uint8)
    f = VisionFrame("bottom", 0.0, np.zeros((240, 640), np.uint8), small, label_b(small), transform, color_count(small))
    assert detect_spot(f, params).detect == 0
