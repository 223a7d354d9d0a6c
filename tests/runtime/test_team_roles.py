"""Roles by ETA: the 2013 and 2015 formulas and the assignment (runtime/team/roles.py)."""
import math

import pytest

from runtime.team.params import Eta2013, Eta2015, TeamParams
from runtime.team.roles import (ATTACKER, DEFENDER, DEFENDER2, GOALIE, INFINITE, SUPPORTER, Candidate,
                                assign_roles, eta_2013, eta_2015)


def test_eta_2013_is_the_reference_formula():
    c = Eta2013()
    # rBall/0.10 + 4 max(tBall - 1, 0) + 30 fallen, + 6 for a non-attacker
    assert eta_2013(c, 1.0, 0.5, False, True) == pytest.approx(10.0)
    assert eta_2013(c, 1.0, 3.0, False, True) == pytest.approx(10.0 + 8.0)
    assert eta_2013(c, 1.0, 0.0, True, True) == pytest.approx(40.0)
    assert eta_2013(c, 1.0, 0.0, False, False) == pytest.approx(16.0)


def test_eta_2015_is_the_reference_formula():
    c = Eta2015()
    # rBall/0.25 + |bearing|/2pi * 2 + 4 max(tBall - 1, 0) + 4 fallen + 3 still, + 0.8/0.25 non-attacker
    assert eta_2015(c, 1.0, 0.0, False, True, 0.0) == pytest.approx(4.0)
    assert eta_2015(c, 1.0, 0.0, False, True, math.pi) == pytest.approx(5.0)
    assert eta_2015(c, 1.0, 2.0, False, True, -math.pi) == pytest.approx(9.0)
    assert eta_2015(c, 1.0, 0.0, True, True, 0.0) == pytest.approx(8.0)
    assert eta_2015(c, 1.0, 0.0, True, True, 0.0, standing_still=True) == pytest.approx(11.0)
    assert eta_2015(c, 1.0, 0.0, False, False, 0.0) == pytest.approx(7.2)


@pytest.mark.parametrize("formula", [eta_2013, eta_2015])
def test_a_ball_never_seen_is_a_large_but_finite_eta(formula):
    c = Eta2013() if formula is eta_2013 else Eta2015()
    args = (c, 0.0, -1.0, False, True) + (() if formula is eta_2013 else (0.0,))
    eta = formula(*args)
    assert 100.0 < eta < INFINITE


def _cands(*rows):
    return [Candidate(p, eta, d, role) for p, eta, d, role in rows]


def test_five_players_get_goalie_attacker_defender_defender2_supporter():
    roles = assign_roles(_cands((1, 2.0, 0.5, GOALIE),       # the goalie's ETA does not matter
                                (2, 9.0, 4.0, SUPPORTER),
                                (3, 5.0, 3.0, DEFENDER),
                                (4, 7.0, 1.0, SUPPORTER),
                                (5, 8.0, 2.0, SUPPORTER)), hysteresis_m=0.3)
    assert roles == {1: GOALIE, 3: ATTACKER, 4: DEFENDER, 5: DEFENDER2, 2: SUPPORTER}


def test_the_defender_keeps_its_role_within_the_hysteresis():
    rows = [(1, INFINITE, 0.5, GOALIE), (2, 1.0, 4.0, ATTACKER), (3, 5.0, 2.2, DEFENDER), (4, 6.0, 2.0, SUPPORTER)]
    assert assign_roles(_cands(*rows), 0.3)[3] == DEFENDER
    assert assign_roles(_cands(*rows), 0.1)[4] == DEFENDER   # beyond it the nearer one takes over


def test_unavailable_players_are_left_out_and_the_roles_shrink_in_order():
    roles = assign_roles(_cands((1, 1.0, 0.5, GOALIE), (2, INFINITE, 4.0, ATTACKER), (3, 5.0, 3.0, DEFENDER),
                                (4, 7.0, 1.0, SUPPORTER), (5, 8.0, 2.0, DEFENDER2)), 0.3)
    assert 2 not in roles                          # penalised / not heard: keeps what it has
    assert roles == {1: GOALIE, 3: ATTACKER, 4: DEFENDER, 5: SUPPORTER}
    alone = assign_roles(_cands((4, 3.0, 1.0, SUPPORTER)), 0.3)
    assert alone == {4: ATTACKER}


def test_player_one_is_goalie_even_with_the_lowest_eta_and_ties_go_to_the_lower_number():
    roles = assign_roles(_cands((1, 0.1, 0.5, GOALIE), (3, 4.0, 2.0, SUPPORTER), (2, 4.0, 2.0, SUPPORTER)), 0.3)
    assert roles[1] == GOALIE and roles[2] == ATTACKER and roles[3] == DEFENDER


def test_team_params_reject_an_unknown_formula():
    from pydantic import ValidationError
    with pytest.raises(ValidationError):
        TeamParams(formula=2014)


def test_two_claimants_of_the_attacker_are_settled_by_player_number_within_the_margin():
    # each robot's own ETA looks better to itself: both views must give the same attacker
    view_of_2 = _cands((2, 5.0, 3.0, ATTACKER), (3, 5.4, 3.0, ATTACKER))
    view_of_3 = _cands((2, 5.3, 3.0, ATTACKER), (3, 5.1, 3.0, ATTACKER))
    assert assign_roles(view_of_2, 0.3, 1.0)[2] == ATTACKER
    assert assign_roles(view_of_3, 0.3, 1.0)[2] == ATTACKER
    assert assign_roles(view_of_3, 0.3, 0.0)[3] == ATTACKER          # without the margin they disagree
    clearly = _cands((2, 9.0, 3.0, ATTACKER), (3, 5.0, 3.0, ATTACKER))
    assert assign_roles(clearly, 0.3, 1.0)[3] == ATTACKER            # beyond it the better one wins
