"""The walk benchmark's measuring helpers (tests/bench/bench_walk.py): tracking, the walk-kick
reach and the quick options the fault-injection test runs it with."""
import inspect
import math

import pytest

from runtime.motion.walk_params import load_walk_params
from server.cli_bench import load

bench = load("walk")


def test_quick_options_are_options_of_run_with_their_types():
    params = inspect.signature(bench.run).parameters
    for name, value in bench.QUICK.items():
        assert name in params and type(value) is type(params[name].default), name


def test_tracking_is_the_achieved_velocity_projected_on_the_command():
    assert bench.tracking((0.25, 0.0, 0.0), {"vx": 0.2, "vy": 0.05, "va_deg": 3.0}) == pytest.approx(0.8)
    assert bench.tracking((0.0, -0.2, 0.0), {"vx": 0.0, "vy": -0.1, "va_deg": 0.0}) == pytest.approx(0.5)
    assert bench.tracking((0.0, 0.0, -2.0), {"vx": 0.1, "vy": 0.0, "va_deg": -math.degrees(1.5)}) == pytest.approx(0.75)
    # a diagonal: the component along the command over the command's length
    assert bench.tracking((0.1, 0.1, 0.0), {"vx": 0.1, "vy": 0.0, "va_deg": 0.0}) == pytest.approx(0.5)
    assert bench.tracking((0.2, 0.0, 0.0), {"failed": "FELL"}) == 0.0


def test_walk_kick_reach_lies_ahead_of_the_standing_toe_on_the_kicks_side(single):
    sole, p, r = bench.sole_geometry(single), load_walk_params(), single.field.ball.radius_m
    for kind in ("front_left", "front_right", "side_left", "side_right"):
        (x0, x1), (y0, y1) = bench.kick_reach(kind, p, sole, r)
        assert sole["toe"] + r < x0 < x1 < sole["toe"] + r + 0.12, kind
        assert y0 < y1, kind
        outward = 1.0 if kind.endswith("left") else -1.0
        if kind.startswith("front"):  # in front of the sole
            assert -sole["inner"] < outward * y0 < sole["outer"] and -sole["inner"] < outward * y1 < sole["outer"], kind
        else:  # inward of the kicking foot's centre line, where the inward sweep meets it
            assert outward * y0 < 0 and outward * y1 < 0, kind
