"""Roles by ETA: UPenn's 2013 and 2015 formulas (reference upenn-runtime.md §7) and the assignment,
as plain functions of plain floats (the team module calls them on every cognition frame).

    eta = eta_2013(params.eta2013, ball_r=1.2, ball_age=0.1, fallen=False, attacker=True)
    roles = assign_roles([Candidate(2, eta=12.0, defend_m=3.1, role=ATTACKER), ...], hysteresis_m=0.3)

Assignment (set and playing): player 1 is the goalie, always. Of the other available players
(not penalised, heard within the timeout), the lowest ETA is the attacker; of the rest the lowest
defend score (distance to the defended goal, + hysteresis unless already defender) the defender,
then the same for defender two when two remain; the last one is the supporter. With fewer
players the roles go in the order attacker, defender, supporter, defender two (three field
players: attacker, defender, supporter). Ties go to the lower player number, so every robot
that has the same data computes the same roles; two robots claiming the attacker at once are
settled by player number unless their ETAs differ by more than a margin (`assign_roles`).

UPenn computed every id's defend score from the robot's own pose (reference §12), so the defender
stayed defender; here each player's own pose is used.

Reads/writes no tables.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

GOALIE, ATTACKER, DEFENDER, SUPPORTER, DEFENDER2 = 0, 1, 2, 3, 4
ROLE_NAMES = {GOALIE: "goalie", ATTACKER: "attacker", DEFENDER: "defender", SUPPORTER: "supporter",
              DEFENDER2: "defender2"}
DEFAULT_ROLE = {1: GOALIE, 2: ATTACKER, 3: DEFENDER, 4: SUPPORTER, 5: DEFENDER2}  # by player number
INFINITE = 1e6
NEVER_SEEN_AGE_S = 100.0  # a ball never seen counts as this old (a large, finite ETA: someone must attack)
TWO_PI = 2.0 * math.pi


def eta_2013(c, ball_r: float, ball_age: float, fallen: bool, attacker: bool) -> float:
    """rBall / 0.10 + 4 max(tBall - 1, 0) + 30 fallen, + 6 for non-attackers (`c`: Eta2013)."""
    if ball_age < 0.0:
        ball_age = NEVER_SEEN_AGE_S
    eta = ball_r / c.walk_speed_m_s + c.ball_lost_penalty * max(ball_age - 1.0, 0.0)
    if fallen:
        eta += c.fall_penalty_s
    if not attacker:
        eta += c.non_attacker_penalty_s
    return eta


def eta_2015(c, ball_r: float, ball_age: float, fallen: bool, attacker: bool, attack_bearing: float,
             standing_still: bool = False) -> float:
    """rBall / 0.25 + |attackBearing| / 2pi * 2.0 + 4 max(tBall - 1, 0) + 4 fallen + 3 standing still,
    + 0.8 / 0.25 for non-attackers (`c`: Eta2015)."""
    if ball_age < 0.0:
        ball_age = NEVER_SEEN_AGE_S
    eta = (ball_r / c.walk_speed_m_s + abs(attack_bearing) / TWO_PI * c.turn_speed_s
           + c.ball_lost_penalty * max(ball_age - 1.0, 0.0))
    if fallen:
        eta += c.fall_penalty_s
    if standing_still:
        eta += c.stand_still_penalty_s
    if not attacker:
        eta += c.non_attacker_distance_m / c.walk_speed_m_s
    return eta


@dataclass
class Candidate:
    player: int
    eta: float              # INFINITE: not available (penalised, not heard)
    defend_m: float         # distance to the defended goal
    role: int               # the role it has now (for the hysteresis)

    @property
    def available(self) -> bool:
        return self.eta < INFINITE


def assign_roles(candidates: list[Candidate], hysteresis_m: float, conflict_margin_s: float = 0.0) -> dict[int, int]:
    """Player number -> role for the goalie and every available field player (unavailable field
    players are left out: they keep what they have).

    Two robots that both say they are the attacker (each decided on its own fresh data and the
    other's older message: a robot walking to the ball always looks nearer to itself) are told
    apart by player number: every claimant but the lowest-numbered adds `conflict_margin_s` to its
    ETA, so both robots come to the same answer unless their ETAs are that close (Touchline)."""
    roles: dict[int, int] = {}
    field = []
    for c in candidates:
        if c.player == 1:
            roles[1] = GOALIE
        elif c.available:
            field.append(c)
    if not field:
        return roles
    claimants = sorted(c.player for c in field if c.role == ATTACKER)
    extra = {n: conflict_margin_s for n in claimants[1:]}
    field.sort(key=lambda c: (c.eta + extra.get(c.player, 0.0), c.player))
    roles[field[0].player] = ATTACKER
    rest = field[1:]
    for role in (DEFENDER, DEFENDER2):
        if not rest:
            break
        if role == DEFENDER2 and len(rest) < 2:
            break  # the last one supports
        rest.sort(key=lambda c: (c.defend_m + (0.0 if c.role == role else hysteresis_m), c.player))
        roles[rest[0].player] = role
        rest = rest[1:]
    for c in rest:
        roles[c.player] = SUPPORTER
    return roles
