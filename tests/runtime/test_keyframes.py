"""The keyframe file format: schema errors name file, frame and joint; files round-trip; saves are atomic."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from runtime.motion.keyframes import (KEYFRAMES_DIR, KeyframeError, blend, dumps_motion, list_motions,
                                      load_motion, mirror_motion, motion_from_dict, save_motion,
                                      stiffness_vector)
from runtime.config import ConfigError
from runtime.nao import GROUPS, JOINT_INDEX, NUM_JOINTS

LIBRARY = ("stand", "sit", "getup_front", "getup_back", "kick_front_left", "kick_front_right",
           "kick_side_left", "kick_side_right", "block_left", "block_right")

GOOD = """name = "wave"
description = "a test motion"

[[frames]]
duration_s = 0.5
interpolation = "cosine"
stiffness = { all = 0.8, larm = 0.5, LElbowRoll = 0.2 }
[frames.angles_deg]
LShoulderPitch = 10.0
LElbowRoll = -60.0

[[frames]]
duration_s = 0.25
interpolation = "linear"
[frames.angles_deg]
LShoulderPitch = 90.0
"""


def write(tmp_path: Path, text: str, name: str = "wave") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def test_library_is_complete_and_every_file_round_trips_unchanged():
    names = list_motions()
    for name in LIBRARY:
        assert name in names
    for name in names:
        path = KEYFRAMES_DIR / f"{name}.toml"
        motion = load_motion(name)
        assert dumps_motion(motion) == path.read_text(), f"{path} does not round-trip"
        assert motion.duration_s > 0


def test_round_trip_of_a_hand_written_file(tmp_path):
    p = write(tmp_path, GOOD)
    m = load_motion(p)
    assert dumps_motion(m) == GOOD
    save_motion(m, tmp_path)
    assert p.read_text() == GOOD


@pytest.mark.parametrize("edit, expected", [
    (("LShoulderPitch = 10.0", "LShoulderPith = 10.0"),
     ["frame 1: joint LShoulderPith: unknown joint; allowed joints: HeadYaw"]),
    (("LElbowRoll = -60.0", "LElbowRoll = 10.0"),
     ["frame 1: joint LElbowRoll:", "(got 10.0)", "allowed range [-88.5, -2.0]; unit deg"]),
    (("duration_s = 0.25", "duration_s = 0.0"),
     ["frame 2: duration_s: Input should be greater than 0 (got 0.0)", "allowed range (0.0, 60.0]; unit s"]),
    (("duration_s = 0.25", "duration_s = -1"), ["frame 2: duration_s:", "(got -1)"]),
    (("duration_s = 0.25\n", ""), ["frame 2: duration_s: missing key"]),
    (('name = "wave"\n', ""), ["name: missing key"]),
    (('interpolation = "linear"', 'interpolation = "spline"'),
     ["frame 2: interpolation: Input should be 'linear' or 'cosine' (got 'spline')"]),
    (("larm = 0.5", "larm = 1.5"), ["frame 1: stiffness.larm:", "(got 1.5)", "allowed range [0, 1]"]),
    (("larm = 0.5", "lfoot = 0.5"), ["frame 1: stiffness.lfoot: unknown key; allowed keys: all, head, larm"]),
    (("duration_s = 0.5", "duration_s = 0.5\nspeed = 2"),
     ["frame 1: speed: unknown key; allowed keys: duration_s, interpolation, note, stiffness, angles_deg"]),
    (("LShoulderPitch = 10.0", 'LShoulderPitch = "10"'),
     ["frame 1: joint LShoulderPitch: Input should be a valid number (got '10')"]),
    (("LShoulderPitch = 10.0", "LShoulderPitch = nan"), ["frame 1: joint LShoulderPitch: Input should be a finite number"]),
    (("stiffness = { all = 0.8, larm = 0.5, LElbowRoll = 0.2 }", 'stiffness = "high"'),
     ["frame 1: stiffness: Input should be a number in [0, 1] or a table of them (got 'high')"]),
    (('interpolation = "cosine"', 'interpolation = "cosine"\nnote = 3'),
     ["frame 1: note: Input should be a valid string (got 3)"]),
    (('name = "wave"', 'name = "wave"\nstiffness = 2'), ["stiffness: Input should be less than or equal to 1 (got 2)"]),
])
def test_invalid_files_are_rejected_naming_file_frame_and_joint(tmp_path, edit, expected):
    old, new = edit
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(KeyframeError) as err:
        load_motion(p)
    message = str(err.value)
    assert str(p) in message
    for part in expected:
        assert part in message, message


def test_every_problem_is_reported_once_per_line(tmp_path):
    text = GOOD.replace("LShoulderPitch = 10.0", "Elbow = 1.0").replace("duration_s = 0.25", "duration_s = 0")
    with pytest.raises(KeyframeError) as err:
        load_motion(write(tmp_path, text))
    assert len(err.value.problems) == 2
    assert all(str(tmp_path) in line for line in str(err.value).splitlines())


def test_a_bad_angle_names_file_frame_joint_and_the_allowed_range_in_degrees(tmp_path):
    p = write(tmp_path, GOOD.replace("LShoulderPitch = 90.0", "LShoulderPitch = 150.0"))
    with pytest.raises(KeyframeError) as err:
        load_motion(p)
    assert err.value.problems == [
        f"{p}: frame 2: joint LShoulderPitch: Input should be less than or equal to 119.5 (got 150.0) — "
        "allowed range [-119.5, 119.5]; unit deg; LShoulderPitch angle"]
    assert err.value.details == [{"message": err.value.problems[0], "frame": 2, "joint": "LShoulderPitch",
                                  "key": "angles_deg"}]


def test_unknown_key_and_wrong_type_in_a_frame(tmp_path):
    data = {"name": "x", "frames": [{"duration_s": 1.0, "angles_deg": {}},
                                    {"duration_s": "1 s", "speed": 2, "angles_deg": {"HeadYaw": True}}]}
    with pytest.raises(KeyframeError) as err:
        motion_from_dict(data, "x.toml")
    lines = err.value.problems
    assert len(lines) == 3, lines
    assert any(line.startswith("x.toml: frame 2: duration_s: Input should be a valid number (got '1 s')")
               and "allowed range (0.0, 60.0]; unit s" in line for line in lines)
    assert any(line.startswith("x.toml: frame 2: speed: unknown key; allowed keys: duration_s,") for line in lines)
    assert any(line.startswith("x.toml: frame 2: joint HeadYaw: Input should be a valid number (got True)")
               for line in lines)
    where = {(d["frame"], d["key"], d["joint"]) for d in err.value.details}
    assert where == {(2, "duration_s", None), (2, None, None), (2, "angles_deg", "HeadYaw")}


@pytest.mark.parametrize("path", sorted(KEYFRAMES_DIR.glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_motion_loads(path):
    motion = load_motion(path)
    assert motion.name == path.stem and motion.frames and motion.duration_s > 0


def test_stiffness_numbers_and_tables_load_as_floats_in_canonical_order():
    m = motion_from_dict({"name": "x", "stiffness": 1, "frames": [
        {"duration_s": 1, "stiffness": {"LElbowRoll": 0, "all": 1}, "angles_deg": {"RKneePitch": 10, "HeadYaw": 0}},
        {"duration_s": 1, "stiffness": 0, "angles_deg": {}}]})
    assert m.stiffness == 1.0 and isinstance(m.stiffness, float)
    assert list(m.frames[0].stiffness.items()) == [("all", 1.0), ("LElbowRoll", 0.0)]
    assert list(m.frames[0].angles_deg) == ["HeadYaw", "RKneePitch"]
    assert m.frames[1].stiffness == 0.0 and isinstance(m.frames[1].stiffness, float)
    assert m.frames[0].duration_s == 1.0 and m.frames[0].interpolation == "linear"


def test_file_name_must_match_motion_name(tmp_path):
    with pytest.raises(KeyframeError, match="differs from the file name"):
        load_motion(write(tmp_path, GOOD, name="other"))


def test_saving_an_invalid_motion_is_refused_and_leaves_the_file(tmp_path):
    p = write(tmp_path, GOOD)
    data = load_motion(p).to_dict()
    data["frames"][1]["angles_deg"]["RKneePitch"] = 150.0
    with pytest.raises(KeyframeError, match="frame 2: joint RKneePitch"):
        save_motion(data, tmp_path)
    with pytest.raises(ConfigError):  # a keyframe file is a parameter file like the others
        save_motion(data, tmp_path)
    assert p.read_text() == GOOD


CRASH = """
import os, sys
from runtime.motion.keyframes import load_motion, save_motion
m = load_motion(sys.argv[1])
m.frames[0].angles_deg["LShoulderPitch"] = 45.0
def crash(fd):
    os._exit(17)  # the process dies after writing the temp file, before the rename
os.fsync = crash
save_motion(m, path=sys.argv[1])
"""


def test_a_crash_mid_save_leaves_the_old_file_intact(tmp_path):
    p = write(tmp_path, GOOD)
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([sys.executable, "-c", CRASH, str(p)], cwd=root, env={"PYTHONPATH": str(root)})
    assert proc.returncode == 17
    assert p.read_text() == GOOD
    assert load_motion(p).frames[0].angles_deg["LShoulderPitch"] == 10.0
    # a save that completes replaces the file and keeps the old one as .bak
    m = load_motion(p)
    m.frames[0].angles_deg["LShoulderPitch"] = 45.0
    save_motion(m, path=p)
    assert load_motion(p).frames[0].angles_deg["LShoulderPitch"] == 45.0
    assert (tmp_path / "wave.toml.bak").read_text() == GOOD


def test_stiffness_joint_beats_group_beats_all():
    s = stiffness_vector({"all": 0.8, "larm": 0.5, "LElbowRoll": 0.2}, np.ones(NUM_JOINTS))
    start, n = GROUPS["larm"]
    assert s[JOINT_INDEX["LElbowRoll"]] == 0.2
    assert s[JOINT_INDEX["LShoulderPitch"]] == 0.5
    assert s[JOINT_INDEX["RKneePitch"]] == 0.8
    m = motion_from_dict({"name": "x", "frames": [
        {"duration_s": 1, "stiffness": 0.3, "angles_deg": {}},
        {"duration_s": 1, "angles_deg": {}}]})
    per_frame = m.stiffness_per_frame()
    assert np.all(per_frame == 0.3), "a frame without stiffness keeps the previous one"
    assert np.all(motion_from_dict({"name": "y", "frames": [{"duration_s": 1, "angles_deg": {}}]})
                  .stiffness_per_frame() == 1.0)


def test_interpolation_shapes():
    assert blend(0.5, "linear") == 0.5
    assert blend(0.5, "cosine") == pytest.approx(0.5)
    assert blend(0.1, "cosine") < 0.1  # eases in
    assert blend(0.9, "cosine") > 0.9  # eases out
    assert blend(1.7, "linear") == 1.0 and blend(-1, "cosine") == 0.0


def test_joints_left_out_hold_the_previous_target():
    m = motion_from_dict({"name": "x", "frames": [
        {"duration_s": 1, "angles_deg": {"HeadYaw": 30.0}},
        {"duration_s": 1, "angles_deg": {"HeadPitch": 10.0}}]})
    start = np.full(NUM_JOINTS, 0.1)
    q = m.targets_rad(start)
    assert q[0, JOINT_INDEX["HeadYaw"]] == pytest.approx(np.radians(30))
    assert q[1, JOINT_INDEX["HeadYaw"]] == pytest.approx(np.radians(30))
    assert q[0, JOINT_INDEX["HeadPitch"]] == pytest.approx(0.1)
    assert q[1, JOINT_INDEX["HeadPitch"]] == pytest.approx(np.radians(10))


def test_mirror_swaps_sides_and_flips_rolls():
    left = load_motion("kick_front_left")
    right = mirror_motion(left, "kick_front_right")
    f = right.frames[0].angles_deg
    assert f["RHipRoll"] == -left.frames[0].angles_deg["LHipRoll"]
    assert f["RElbowYaw"] == -left.frames[0].angles_deg["LElbowYaw"]
    assert f["RKneePitch"] == left.frames[0].angles_deg["LKneePitch"]
    assert dumps_motion(mirror_motion(right, "kick_front_left", left.description)) == dumps_motion(left)
    stored = load_motion("kick_front_right")
    assert [f.angles_deg for f in stored.frames] == [f.angles_deg for f in right.frames]
