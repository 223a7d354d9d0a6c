"""The keyframe editor's trial API: motions played in physics from a start state, with a verdict."""
import pytest

from sim.motion_trial import Verdict, list_motions, load_motion, play_trial, validate_motion
from sim.world import World



def test_forward_kick_moves_the_ball_forward_and_reruns_identically():
    first = play_trial("kick_front_left", "standing", ball_in_robot_m=(0.17, 0.06))
    again = play_trial("kick_front_left", "standing", ball_in_robot_m=(0.17, 0.06))
    assert isinstance(first, Verdict)
    assert first == again, "same start, same motion: the same verdict bit for bit"
    assert first.ball_travel_m > 3.0  # issue 3: at least 3 m
    assert abs(first.ball_direction_deg) < 15.0
    assert first.upright_end and not first.fell and first.max_tilt_deg < 30.0
    assert first.duration_s == pytest.approx(load_motion("kick_front_left").duration_s)


def test_block_stays_upright_and_a_bad_motion_falls_on_a_given_world():
    with World("single") as world:
        v = play_trial("block_right", "standing", world)
        assert v.upright_end and not v.fell and v.time_to_upright_s is not None
        # an edited motion, given as data (the editor's JSON), from the current state of the same world
        lean = {"name": "lean", "frames": [
            {"duration_s": 0.5, "angles_deg": {"LAnklePitch": 50.0, "RAnklePitch": 50.0}}]}
        assert validate_motion(lean) == []
        v = play_trial(lean, "current", world, hold_s=1.5)
        assert v.fell and not v.upright_end and v.max_tilt_deg > 60.0
        assert v.start == "current" and v.motion == "lean"


def test_validation_for_the_editor_lists_every_problem():
    problems = validate_motion({"name": "x", "frames": [{"duration_s": 0, "angles_deg": {"Knee": 1.0}}]},
                               "editor")
    assert any("frame 1: duration_s: Input should be greater than 0 (got 0)" in p for p in problems)
    assert any("frame 1: joint Knee: unknown joint" in p for p in problems)
    assert "getup_front" in list_motions()
    with pytest.raises(ValueError, match="start must be one of"):
        play_trial("stand", "upside_down")


@pytest.mark.parametrize("start, upenn_s", [("back", 7.0), ("front", 8.25)])
def test_getup_brings_a_lying_robot_to_standing(start, upenn_s):
    v = play_trial(f"getup_{start}", start, hold_s=1.0)
    assert v.upright_end and not v.fell, v
    assert v.time_to_upright_s < upenn_s  # UPenn 2013: back 7.0 s, front 8.25 s (slow) / 5.2 s (fast)
    assert v.end_torso_height_m > 0.3


def test_side_kick_sends_the_ball_to_the_kicking_side():
    v = play_trial("kick_side_right", "standing", ball_in_robot_m=(0.03, -0.145))
    assert v.upright_end and not v.fell
    assert v.ball_travel_m > 1.5
    assert -120.0 < v.ball_direction_deg < -50.0  # to the right
