"""Must show (issue 16): a full 5 v 5 game with oracle percepts runs end to end headless without a
crash and with both teams playing (touches by at least 6 robots, at least one shot on goal per
half); our team beats a static opponent.

Real everything: the game scene (both teams from their sidelines in initial), every robot's
software, the built-in GameController on real UDP, the referee running the game from initial to
the end. Two halves of HALF_S with a READY_S ready. Cost (2 cores shared, ~0.3x real time with ten
robots): the 5 v 5 game took 938 s of wall time (15.6 min, a loaded machine), the one against the
static team 561 s (it failed then: 0 : 0 on seed 16 in two 60 s halves), so the two games are marked `long` (not in
`make test`; run them with `pytest -m long tests/sim/test_game_full.py`).
"""
import pytest

from sim.game import Game

HALF_S = 60.0
READY_S = 30.0
SEED = 16


@pytest.mark.long
def test_a_full_5v5_game_runs_end_to_end_with_both_teams_playing():
    with Game("game", seed=SEED, half_s=HALF_S, ready_s=READY_S, half_time_s=1.0) as g:
        g.play(max_s=1200.0)
        assert g.over, f"the game did not end: {g.gc.state}, {g.time_s:.0f} s"
        assert not g.world.faults, g.world.faults
        r = g.result()["stats"]
        assert r["robots_touching"] >= 6, r["robots"]
        shots = [r["teams"]["blue"]["shots_per_half"][h] + r["teams"]["red"]["shots_per_half"][h] for h in (0, 1)]
        assert min(shots) >= 1, f"shots on goal per half {shots}"
        assert r["teams"]["blue"]["touches"] > 0 and r["teams"]["red"]["touches"] > 0   # both teams play


@pytest.mark.long
def test_our_team_beats_a_static_opponent():
    with Game("game", seed=SEED, opponent="static", half_s=HALF_S, ready_s=READY_S, half_time_s=1.0) as g:
        g.play(max_s=1200.0)
        assert g.over and not g.world.faults
        assert g.gc.score["blue"] > g.gc.score["red"], g.gc.score
