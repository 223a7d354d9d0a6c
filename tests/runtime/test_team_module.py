"""The team module on a real blackboard with hand-made team-mates' messages: roles only in set and
playing, confusion after a fall near the centre, the confused and hard flip checks, the team ball."""
import math

import pytest

from runtime.shm import Blackboard
from runtime.team.message import TeamMessage, pack
from runtime.team.params import TeamParams
from runtime.team.roles import ATTACKER, DEFENDER
from runtime.team.team import Team


class Clock:
    t = 0.0

    def time_s(self):
        return self.t


class Inbox:
    """A Network stand-in: what the test puts in is received at the next update; sends are kept."""

    def __init__(self):
        self.queue, self.sent = [], []

    def receive(self, port):
        q, self.queue = self.queue, []
        return q

    def send(self, data, address):
        self.sent.append((data, address))


@pytest.fixture
def rig(request):
    bb = Blackboard("blue3", f"teammod{abs(hash(request.node.name)) % 10**8}",
                    ("wcm.robot", "wcm.ball", "wcm.goal", "gcm.game", "gcm.team"))
    clock, net = Clock(), Inbox()
    bb["gcm.team"].write(player_id=3, number=25)
    bb["wcm.goal"].write(defend=(-4.5, 0.0, 0.0), attack=(4.5, 0.0, 0.0))
    team = Team("blue3", clock, bb, net, team_number=25, player=3, params=TeamParams(), field_length_m=9.0)
    yield bb, clock, net, team
    bb.close()


def mate(player, t, **kw):
    base = dict(team=25, player=player, time_s=t, x=-4.3 if player == 1 else -1.0, role=0 if player == 1 else 3)
    base.update(kw)
    return pack(TeamMessage(**base)), ("127.0.0.1", 1)


def step(clock, team, dt=0.1):
    clock.t += dt
    team.update()


def see_ball(bb, clock, rel, field):
    bb["wcm.ball"].write(t=clock.t + 0.1, x=rel[0], y=rel[1], field=field)   # seen at the coming update


def test_roles_change_only_in_set_and_playing_and_are_counted(rig):
    bb, clock, net, team = rig
    assert bb["gcm.team"].read()["role"] == 2          # player 3's default: defender
    bb["gcm.game"].write(state=1)                      # ready: no reassignment
    see_ball(bb, clock, (0.5, 0.0), (0.0, 0.0))
    step(clock, team)
    assert bb["gcm.team"].read()["role"] == 2
    bb["gcm.game"].write(state=3)
    see_ball(bb, clock, (0.5, 0.0), (0.0, 0.0))
    step(clock, team)                                  # alone with the ball: attacker
    assert bb["gcm.team"].read()["role"] == ATTACKER
    net.queue.append(mate(2, clock.t, role=ATTACKER, ball_seen=True, ball_x=0.2, ball_age_s=0.0))
    see_ball(bb, clock, (0.5, 0.0), (0.0, 0.0))
    step(clock, team)                                  # a mate nearer the ball: two field players,
    r = bb["wcm.team"].read()                          # attacker and defender
    assert bb["gcm.team"].read()["role"] == DEFENDER and r["role_changes"] == 2
    assert r["mate_role"][1] == ATTACKER and r["mate_eta"][1] < r["mate_eta"][2]
    assert len(net.sent) >= 1


def test_a_fall_near_the_centre_confuses_and_the_goalies_ball_settles_it(rig):
    bb, clock, net, team = rig
    bb["gcm.game"].write(state=3)
    bb["wcm.robot"].write(pose=(0.5, 0.3, 0.0))
    net.queue.append(mate(1, clock.t))
    step(clock, team)
    assert bb["wcm.team"].read()["goalie_alive"] == 1.0
    bb["wcm.robot"].write(is_fall_down=1.0)
    net.queue.append(mate(1, clock.t))
    step(clock, team)
    r = bb["wcm.team"].read()
    assert r["confused"] == 1.0 and r["confused_since"] == pytest.approx(clock.t)
    bb["wcm.robot"].write(is_fall_down=0.0)
    # up again; 3 s later both see the ball, |y| > 2.5 on opposite sides (|x| small: no hard check)
    for _ in range(31):
        net.queue.append(mate(1, clock.t, ball_seen=True, ball_field_x=0.5, ball_field_y=-2.8, ball_age_s=0.0))
        see_ball(bb, clock, (0.3, 2.5), (0.5, 2.8))
        step(clock, team)
    r = bb["wcm.team"].read()
    assert r["flips"] == 1 and r["confused"] == 0.0
    assert bb["wcm.robot"].read()["flipped"] == 1.0    # for the world model to apply and clear


def test_a_confused_robot_that_agrees_with_the_goalie_is_no_longer_confused(rig):
    bb, clock, net, team = rig
    bb["gcm.game"].write(state=3)
    bb["wcm.robot"].write(pose=(0.5, 0.3, 0.0), is_fall_down=1.0)
    net.queue.append(mate(1, clock.t))
    step(clock, team)
    step(clock, team)
    assert bb["wcm.team"].read()["confused"] == 1.0
    bb["wcm.robot"].write(is_fall_down=0.0)
    for _ in range(31):
        net.queue.append(mate(1, clock.t, ball_seen=True, ball_field_x=0.5, ball_field_y=2.8, ball_age_s=0.0))
        see_ball(bb, clock, (0.3, 2.5), (0.5, 2.8))
        step(clock, team)
    r = bb["wcm.team"].read()
    assert r["confused"] == 0.0 and r["flips"] == 0


def test_the_hard_check_flips_any_field_player_at_once(rig):
    bb, clock, net, team = rig
    bb["gcm.game"].write(state=3)
    bb["wcm.robot"].write(pose=(2.0, 0.0, 0.0))
    net.queue.append(mate(1, clock.t, ball_seen=True, ball_field_x=-3.0, ball_field_y=0.0, ball_age_s=0.05))
    see_ball(bb, clock, (1.0, 0.0), (3.0, 0.0))
    step(clock, team)
    assert bb["wcm.team"].read()["flips"] == 1
    # the same disagreement right after: no second flip within the cooldown
    bb["wcm.robot"].write(flipped=0.0)
    net.queue.append(mate(1, clock.t, ball_seen=True, ball_field_x=-3.0, ball_field_y=0.0, ball_age_s=0.05))
    see_ball(bb, clock, (1.0, 0.0), (3.0, 0.0))
    step(clock, team)
    assert bb["wcm.team"].read()["flips"] == 1


def test_the_team_ball_averages_agreeing_observations_and_ignores_a_mirrored_one(rig):
    bb, clock, net, team = rig
    bb["gcm.game"].write(state=3)
    net.queue += [mate(2, clock.t, ball_seen=True, ball_x=1.0, ball_field_x=1.2, ball_field_y=1.0, ball_age_s=0.0),
                  mate(4, clock.t, ball_seen=True, ball_x=0.5, ball_field_x=-1.0, ball_field_y=-1.0, ball_age_s=2.5)]
    see_ball(bb, clock, (0.5, 0.0), (1.0, 1.0))
    step(clock, team)
    r = bb["wcm.robot"].read()
    x, y, age = r["team_ball"]
    assert 1.0 < x < 1.2 and y == pytest.approx(1.0, abs=1e-6) and 0.0 <= age < 0.2
    assert 0.5 < r["team_ball_score"] < 1.0
    bb["wcm.ball"].write(t=0.0)                    # nobody sees it any more
    clock.t += 10.0
    team.update()
    assert bb["wcm.robot"].read()["team_ball"][2] == -1.0 and bb["wcm.robot"].read()["team_ball_score"] == 0.0


def test_send_rate_is_kept_on_the_frame_grid(rig):
    bb, clock, net, team = rig
    for _ in range(333):           # 10 s of 30 ms frames
        step(clock, team, 0.03)
    assert 49 <= len(net.sent) <= 51   # 5 Hz
    assert all(addr == ("127.0.0.1", 10025) for _, addr in net.sent)
    assert math.isclose(bb["wcm.team"].read()["sent"], len(net.sent))
