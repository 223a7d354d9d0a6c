"""Field lines and corners on rendered frames: a robot placed at known poses on the 2013 field,
its camera image through the camera model, labelled with the test colortable, measured with the
HeadTransform, against the field's own line and junction positions (sim.field) moved into the
robot's ground frame."""
import math

import numpy as np
import pytest

from runtime.vision.detect_lines import CORNER_L, CORNER_T, LinePercept, detect_lines, load_lines_params
from runtime.vision.frame import VisionFrame
from runtime.vision.head_transform import HeadTransform
from runtime.vision.label import color_count, label_b
from sim.field import field_landmarks, load_field
from sim.world import World
from tests.sim.vision_table import frame, place

ROBOT = "blue1"
LANDMARKS = field_landmarks(load_field("configs/field/spl2013.toml"))
LINE_CHECKS = {"line points", "too many line points", "length in image", "ends on the ground", "distance", "on the centre circle",
               "line count"}
CORNER_CHECKS = {"corner angle", "corner distance", "corner line length", "centre circle distance",
                 "lines passing through"}


@pytest.fixture(scope="module")
def world():
    with World("single") as w:
        yield w


@pytest.fixture(scope="module")
def params():
    return load_lines_params()


def frame_at(world, x, y, yaw_deg, head_pitch_deg, cam="top", head_yaw_deg=0.0) -> VisionFrame:
    place(world, ROBOT, x, y, yaw_deg, head_pitch_deg, head_yaw_deg)
    return frame(world, ROBOT, cam)


def to_robot(world, xy) -> np.ndarray:
    """Field (x, y) -> the robot's ground frame (below the torso, x along its heading)."""
    px, py, yaw = world.torso_pose(ROBOT)
    d = np.subtract(xy, (px, py))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def line_of(world, a, b):
    """(unit normal angle, offset) of the infinite field line through a and b in the robot frame."""
    pa, pb = to_robot(world, a), to_robot(world, b)
    return pa, pb


def offset_and_angle(p1, p2) -> tuple[float, float]:
    """Distance of the robot from the infinite line through p1, p2 and the line's direction (deg, mod 180)."""
    d = np.subtract(p2, p1)
    d = d / np.linalg.norm(d)
    off = abs(p1[0] * d[1] - p1[1] * d[0])
    return off, math.degrees(math.atan2(d[1], d[0])) % 180.0


def angle_diff(a, b) -> float:
    e = abs(a - b) % 180.0
    return min(e, 180.0 - e)


def assert_checks_named(out: LinePercept):
    for r in out.rejected:
        assert r.detector == "line" and r.check in LINE_CHECKS, r
        assert r.text()
    for r in out.corner.rejected:
        assert r.detector == "corner" and r.check in CORNER_CHECKS, r


@pytest.mark.parametrize("pose", [(2.9, 0.0, 0.0, 20.0), (2.7, 0.3, 25.0, 20.0), (3.0, -0.4, -35.0, 18.0)],
                         ids=["facing", "yaw25", "yaw-35"])
def test_a_line_at_a_known_distance_is_found_within_5cm_and_3deg(world, params, pose):
    # the penalty-area front line x = 3.9, |y| <= 1.1, about 1 m ahead
    f = frame_at(world, *pose)
    out = detect_lines(f, params)
    assert_checks_named(out)
    true_off, true_ang = offset_and_angle(to_robot(world, (3.9, -1.1)), to_robot(world, (3.9, 1.1)))
    found = [offset_and_angle(ln.v1, ln.v2) for ln in out.lines]
    assert out.detect == 1 and found, out.rejected
    errs = [(abs(o - true_off), angle_diff(a, true_ang)) for o, a in found]
    best = min(errs, key=lambda e: e[0] + e[1] / 30)
    print(f"pose {pose}: line at {true_off:.3f} m, {true_ang:.1f} deg; error {100 * best[0]:.1f} cm, {best[1]:.2f} deg")
    assert best[0] <= 0.05 and best[1] <= 3.0, (found, true_off, true_ang)
    vcm = out.to_vcm()
    assert vcm["nLines"] == out.nLines and len(vcm["v1x"]) == 12 and len(vcm["endpoint22"]) == 12


def corner_candidates(world, out):
    return [(c["type"], c["v"]) for c in out.corner.candidates]


@pytest.mark.parametrize("pose, cam, expect", [
    ((3.0, 0.5, 0.0, 20.0), "top", [("t_penalty_area_pos_x_pos_y", CORNER_T), ("l_penalty_area_pos_x_pos_y", CORNER_L)]),
    ((3.4, -2.3, 30.0, 15.0), "top", [("t_penalty_area_pos_x_neg_y", CORNER_T)]),
    ((3.6, -2.1, -40.0, 20.0), "top", [("l_corner_pos_x_neg_y", CORNER_L)]),
    ((-3.0, -0.5, 180.0, 20.0), "top", [("l_penalty_area_neg_x_neg_y", CORNER_L), ("t_penalty_area_neg_x_neg_y", CORNER_T)]),
], ids=["box-T-and-L", "box-T", "field-corner-L", "other-box-L"])
def test_corners_where_the_field_has_them(world, params, pose, cam, expect):
    f = frame_at(world, *pose, cam=cam)
    out = detect_lines(f, params)
    assert_checks_named(out)
    found = corner_candidates(world, out)
    for name, ctype in expect:
        truth = to_robot(world, LANDMARKS[name].xy)
        near = [(t, float(np.hypot(*np.subtract(v, truth)))) for t, v in found]
        hits = [(t, d) for t, d in near if d <= 0.15]
        print(f"{name}: truth {truth.round(3)}, found {[(t, round(d, 3)) for t, d in near]}")
        assert hits, f"no corner within 0.15 m of {name} at {truth}: {found}; rejected {out.corner.rejected}"
        assert hits[0][0] == ctype, f"{name} typed {hits[0][0]}, expected {ctype}"
    # nothing where the field has no junction (the goal's ground frame bars, seen through the
    # white net, are white bars on the green too: their ends count as junctions here)
    junctions = [to_robot(world, lm.xy) for lm in LANDMARKS.values() if lm.kind in ("L", "T", "X")]
    junctions += [to_robot(world, (sx * gx, sy * 0.8)) for sx in (-1, 1) for sy in (-1, 1) for gx in (4.5, 5.055)]
    for t, v in found:
        assert min(np.hypot(*np.subtract(v, j)) for j in junctions) <= 0.3, f"spurious corner {t} at {v}"
    assert out.corner.detect == 1 and out.corner.to_vcm()["detect"] == 1.0


@pytest.mark.parametrize("yaw, head_yaw, cam", [(0, 0, "top"), (0, 0, "bottom"), (90, 0, "top"), (45, 60, "top"),
                                               (200, -50, "top"), (0, 0, "top_low")])
def test_the_centre_circle_from_the_centre_spot_gives_no_corners(world, params, yaw, head_yaw, cam):
    pitch = 28.0 if cam == "top_low" else 15.0
    f = frame_at(world, 0.0, 0.0, yaw, pitch, cam="top" if cam == "top_low" else cam, head_yaw_deg=head_yaw)
    out = detect_lines(f, params)
    assert_checks_named(out)
    print(f"yaw {yaw} head {head_yaw} {cam}: circle {out.circle}, lines {[round(ln.length_m, 2) for ln in out.lines]}, "
          f"corners {corner_candidates(world, out)}")
    # the only junctions in reach are the centre line's X with the circle and its T's far away
    for t, v in corner_candidates(world, out):
        assert np.hypot(*v) > 1.2, f"spurious corner {t} at {v} on the circle"
    assert out.corner.detect == 0 or np.hypot(*out.corner.v) > 1.2
    # the circle is recognised and none of its arcs is left as a line
    assert out.circle is not None and abs(out.circle[2] - 0.75) < 0.05
    for ln in out.lines:
        mid = np.add(ln.v1, ln.v2) / 2
        assert ln.length_m > 1.6 or abs(np.hypot(*mid) - 0.75) > 0.1, f"circle arc left as a line: {ln.v1} {ln.v2}"


def test_the_circle_is_reported_where_it_is(world, params):
    out = detect_lines(frame_at(world, 0.0, 0.0, 0.0, 15.0), params)
    assert out.circle is not None
    cx, cy, r = out.circle
    assert np.hypot(cx, cy) < 0.08 and abs(r - 0.75) < 0.05, out.circle


def degenerate_frames(transform):
    rng = np.random.default_rng(12)
    for name, a in [("zeros", np.zeros((240, 320), np.uint8)), ("white", np.full((240, 320), 16, np.uint8)),
                    ("green", np.full((240, 320), 8, np.uint8)), ("all bits", np.full((240, 320), 255, np.uint8)),
                    ("random labels", rng.choice(np.array([0, 1, 2, 8, 16, 24], np.uint8), (240, 320))),
                    ("random bytes", rng.integers(0, 256, (240, 320), dtype=np.uint8)),
                    ("sparse white on green", np.where(rng.random((240, 320)) < 0.03, 16, 8).astype(np.uint8)),
                    ("stripes", np.where((np.arange(320) // 3) % 2 == 0, 16, 8).astype(np.uint8)[None, :].repeat(240, 0))]:
        yield name, VisionFrame("top", 0.0, np.zeros((480, 1280), np.uint8), a, label_b(a), transform, color_count(a))


def test_degenerate_frames_do_not_raise_and_name_their_checks(world, params):
    looking_down = frame_at(world, 0.0, 0.0, 0.0, 20.0).transform
    looking_up = frame_at(world, 0.0, 0.0, 0.0, -38.0).transform
    for transform in (looking_down, looking_up):
        for name, f in degenerate_frames(transform):
            out = detect_lines(f, params)
            assert_checks_named(out)
            vcm, cvcm = out.to_vcm(), out.corner.to_vcm()
            assert all(np.isfinite(np.asarray(v, float)).all() for v in list(vcm.values()) + list(cvcm.values())), name
            if name in ("zeros", "white", "green"):
                assert out.detect == 0 and out.rejected and out.rejected[0].check == "line points", name
    small = np.zeros((120, 160), np.uint8)
    f = VisionFrame("bottom", 0.0, np.zeros((240, 640), np.uint8), small, label_b(small), looking_down, color_count(small))
    assert detect_lines(f, params).detect == 0
