"""Team play on the real transport: team messages over real UDP on loopback through the hub, into real
shared memory (runtime/team/team.py, sim/network.py team ports and impairments), then in real games
(sim/game.py): roles by ETA, penalised and fallen attackers replaced, the goalie's flip correction,
network impairments, and seeded determinism."""
import math
import socket

import numpy as np
import pytest

from runtime.shm import Blackboard
from runtime.team.message import TeamMessage, pack
from runtime.team.params import TeamParams
from runtime.team.roles import ATTACKER, GOALIE
from runtime.team.team import Team
from sim.network import UdpHub
from sim.scene import NetworkImpairment
from tests.sim.team_helpers import _place, _play, _role, _scene, _table


class Clock:
    def __init__(self):
        self.t = 0.0

    def time_s(self):
        return self.t


@pytest.fixture
def hub():
    h = UdpHub(gc_port=0)
    yield h
    h.close()


@pytest.fixture
def board(request):
    bb = Blackboard("blue2", f"teamtest{abs(hash(request.node.name)) % 10**8}",
                    ("wcm.robot", "wcm.ball", "wcm.goal", "gcm.game", "gcm.team"))
    yield bb
    bb.close()


def _send(hub, port, datagrams):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for d in datagrams:
            s.sendto(d, ("127.0.0.1", port))
    hub.expect(len(datagrams))
    hub.poll()


def test_bad_datagrams_are_dropped_and_counted_on_a_real_port(hub, board):
    port = hub.listen(0, robots=["blue2"])
    clock = Clock()
    team = Team("blue2", clock, board, hub.port("blue2"), team_number=25, player=2, port=port,
                params=TeamParams())
    board["gcm.game"].write(state=3)
    mate = dict(team=25, player=3, time_s=0.0, ball_seen=True, ball_x=1.0, ball_age_s=0.1, x=-1.0)
    good = pack(TeamMessage(**mate))
    _send(hub, port, [
        good + bytes(200),                                           # too long
        b"TLtm garbage",                                             # malformed
        b"XXXX" + good[4:],                                          # another magic
        pack(TeamMessage(**{**mate, "team": 26})),                   # another team
        pack(TeamMessage(**{**mate, "player": 2, "seq": 999})),      # our number, not our message
        good,                                                        # a team-mate: accepted
    ])
    clock.t = 0.03
    team.update()
    r = board["wcm.team"].read()
    assert (r["dropped_size"], r["dropped_malformed"], r["dropped_team"], r["dropped_own"]) == (1, 2, 1, 1)
    assert r["received"] == 1
    assert r["mate_age"][2] == pytest.approx(0.03) and r["mate_x"][2] == pytest.approx(-1.0)
    assert r["mate_age"][3] == -1.0  # never heard
    assert str(r["last_dropped"]).startswith("own: player 2"), r["last_dropped"]   # the last one refused, and why
    # a reordered (older) message of the same mate is stale; our own broadcast is an echo, no drop
    clock.t = 0.06
    team.update()
    _send(hub, port, [pack(TeamMessage(**{**mate, "time_s": 0.05, "seq": 5})),
                      pack(TeamMessage(**{**mate, "time_s": 0.02, "seq": 4}))])   # reordered
    clock.t = 0.15  # the table is written at compute_rate_hz (10 Hz): this frame writes it
    team.update()   # it sent at the first update: that came back at this poll
    r = board["wcm.team"].read()
    assert r["dropped_stale"] == 1 and r["sent"] >= 1 and r["own_echoes"] >= 1 and r["dropped_own"] == 1


def test_a_team_port_reaches_only_its_team(hub):
    blue = hub.listen(0, robots=["blue2", "blue3"])
    nets = {rid: hub.port(rid) for rid in ("blue2", "blue3", "red2")}
    nets["blue2"].send(b"hello", ("127.0.0.1", blue))
    hub.poll()
    assert [d for d, _ in nets["blue3"].receive(blue)] == [b"hello"]
    with pytest.raises(ValueError):
        nets["red2"].receive(blue)   # no inbox there: the other team never sees it


def test_impairments_drop_delay_and_keep_order_on_simulation_time(hub):
    port = hub.listen(0, robots=["a"])
    net = hub.port("a")
    hub.impair(port, NetworkImpairment(delay_s=0.5, jitter_s=0.2), np.random.default_rng(1))
    for k in range(20):
        net.send(bytes([k]), ("127.0.0.1", port))
    hub.poll(now=1.0)
    assert net.receive(port) == []
    hub.poll(now=1.49)
    assert net.receive(port) == []
    hub.poll(now=1.71)
    got = [d[0] for d, _ in net.receive(port)]
    assert got == list(range(20))          # jitter without `reorder` keeps the order
    hub.impair(port, NetworkImpairment(jitter_s=0.5, reorder=True), np.random.default_rng(1))
    for k in range(20):
        net.send(bytes([k]), ("127.0.0.1", port))
    hub.poll(now=2.0)
    hub.poll(now=2.6)
    got = [d[0] for d, _ in net.receive(port)]
    assert sorted(got) == list(range(20)) and got != list(range(20))

    def dropped(seed):
        hub.impair(port, NetworkImpairment(drop=0.5), np.random.default_rng(seed))
        for k in range(40):
            net.send(bytes([k]), ("127.0.0.1", port))
        hub.poll(now=3.0)
        return [d[0] for d, _ in net.receive(port)]

    a, b, c = dropped(7), dropped(7), dropped(8)
    assert a == b and a != c and 5 < len(a) < 35   # the same seed, the same drops


# ---- games (helpers: tests/sim/team_helpers.py) ---------------------------------------------------

FORMATION = {  # blue defends -x; x, y, yaw (deg)
    1: (-4.2, 0.0, 0.0), 2: (-0.7, 0.2, 0.0), 3: (-2.5, -1.0, 0.0), 4: (-1.0, 1.6, 0.0), 5: (-2.8, 1.2, 0.0)}


def _attackers(roles, team, penalised=()):
    return [n for n in range(2, 6) if f"{team}{n}" not in penalised and roles[f"{team}{n}"] == ATTACKER]


def _sample(g, seconds, every=0.25):
    out = []
    for _ in range(round(seconds / every)):
        g.run_for(every)
        out.append({rid: _role(g, rid) for rid in g.software})
    return out


def test_a_5v5_game_assigns_roles_and_replaces_a_penalised_or_fallen_attacker():
    """Roles are computed by every robot on its own data and its mates' last messages (up to 0.2 s
    old), so right after a change two robots may both claim the attacker for a message or two; most
    of the time, and at the end of every phase, each team has exactly one."""
    from sim.game import Game

    robots = [(t, n, (s * x, s * y, 0.0 if t == "blue" else 180.0))
              for t, s in (("blue", 1.0), ("red", -1.0)) for n, (x, y, _) in FORMATION.items()]
    with Game(_scene(robots)) as g:
        _play(g)
        for team, s in (("blue", 1.0), ("red", -1.0)):
            for n, (x, y, yaw) in FORMATION.items():
                _place(g, f"{team}{n}", s * x, s * y, yaw if team == "blue" else 180.0)
        samples = _sample(g, 3.0)[4:]   # after the first second
        for team in ("blue", "red"):
            assert all(roles[f"{team}1"] == GOALIE for roles in samples)
            one = sum(len(_attackers(roles, team)) == 1 for roles in samples)
            assert one >= 0.8 * len(samples), (team, samples)
            assert len(_attackers(samples[-1], team)) == 1
        assert {samples[-1][f"blue{n}"] for n in range(1, 6)} == {0, 1, 2, 3, 4}   # every role once
        assert _attackers(samples[-1], "blue") == [2]   # the one next to the ball ...
        ball = g.world.ball_position()
        dist = {n: math.dist(g.world.torso_pose(f"blue{n}")[:2], ball[:2]) for n in range(2, 6)}
        assert dist[2] == min(dist.values())            # ... and it went for it
        changes = sum(_table(g, f"blue{n}")["role_changes"] for n in range(3, 6))

        g.gc.penalise("blue2", 4)   # inactive player: it leaves the field
        samples = _sample(g, 2.0)
        assert len(_attackers(samples[-1], "blue", penalised=("blue2",))) == 1, samples[-1]
        assert _table(g, "blue3")["mate_penalised"][1] == 1.0
        assert sum(_table(g, f"blue{n}")["role_changes"] for n in range(3, 6)) > changes
        (new,) = _attackers(samples[-1], "blue", penalised=("blue2",))

        # the new attacker falls next to the ball: another robot takes over while it gets up
        bx, by, _ = g.world.ball_position()
        others = [n for n in range(3, 6) if n != new]
        near = min(others, key=lambda n: math.dist(g.world.torso_pose(f"blue{n}")[:2], (bx, by)))
        _place(g, f"blue{new}", bx - 0.3, by, 0.0, posture="front")
        nx, ny, _ = g.world.torso_pose(f"blue{near}")
        samples = _sample(g, 1.5)
        assert _table(g, f"blue{near}")["mate_fallen"][new - 1] == 1.0   # it said so
        assert any(_attackers(roles, "blue", penalised=("blue2",)) == [near] for roles in samples), (near, samples)


def test_without_the_goalies_check_a_kidnapped_striker_stays_mirrored():
    """The control of the next test: the symmetric field alone never reveals the mirror image."""
    from sim.game import Game

    robots = [("blue", 1, (-4.2, 0.0, 0.0)), ("blue", 2, (-2.0, 0.0, 180.0))]
    with Game(_scene(robots, ball=(-3.0, 0.2))) as g:
        team = g.software["blue2"].team
        team.p = team.p.model_copy(update={"hard_check": False})
        _play(g)
        _place(g, "blue1", -4.2, 0.0, 0.0)
        _place(g, "blue2", -2.0, 0.0, 180.0, mirrored=True)
        g.run_for(2.5)
        assert _table(g, "blue2")["flips"] == 0
        assert _table(g, "blue2", "wcm.robot")["pose"][0] > 1.0   # still on the wrong half


def test_a_kidnapped_striker_is_flipped_back_by_the_goalies_ball():
    from sim.game import Game

    robots = [("blue", 1, (-4.2, 0.0, 0.0)), ("blue", 2, (-2.0, 0.0, 180.0))]
    with Game(_scene(robots, ball=(-3.0, 0.2))) as g:
        _play(g)
        _place(g, "blue1", -4.2, 0.0, 0.0)
        _place(g, "blue2", -2.0, 0.0, 180.0, mirrored=True)   # it believes (2, 0) facing +x
        g.step(3)
        est = _table(g, "blue2", "wcm.robot")["pose"]
        assert est[0] > 1.0   # really mirrored at the start
        for _ in range(30):
            g.run_for(0.1)
            if _table(g, "blue2")["flips"] >= 1:
                break
        g.run_for(0.3)
        team, status = _table(g, "blue2"), _table(g, "blue2", "wcm.status")
        assert team["flips"] == 1 and status["flips"] == 1
        x, y, _ = g.world.torso_pose("blue2")
        est = _table(g, "blue2", "wcm.robot")["pose"]
        assert math.hypot(est[0] - x, est[1] - y) < 0.6, (est, x, y)
        assert _table(g, "blue1")["flips"] == 0   # the goalie never flips


def _small_game(network, seconds, seed=2013):
    from sim.game import Game

    robots = [("blue", 1, (-4.2, 0.0, 0.0)), ("blue", 2, (-1.0, 0.0, 0.0)), ("blue", 3, (-2.5, -1.0, 0.0))]
    g = Game(_scene(robots, network=network, seed=seed))
    _play(g)
    for _, n, (x, y, yaw) in robots:
        _place(g, f"blue{n}", x, y, yaw)
    g.run_for(seconds)
    return g


def test_a_network_that_drops_everything_lets_the_mates_ages_grow():
    g = _small_game({"drop": 1.0}, 1.5)
    try:
        r = _table(g, "blue2")
        assert r["received"] == 0 and r["sent"] >= 6
        assert list(r["mate_age"]) == [-1.0, 0.0, -1.0, -1.0, -1.0]
        assert g.hub.stats()["impaired_dropped"] >= 2 * r["sent"]
        assert _role(g, "blue2") == ATTACKER and _role(g, "blue3") == ATTACKER   # alone, each attacks
    finally:
        g.close()


def test_a_delayed_network_shows_in_the_ages():
    g = _small_game({"delay_s": 0.4}, 1.5)
    try:
        r = _table(g, "blue2")
        assert r["received"] > 0
        for k in (0, 2):
            assert r["mate_age"][k] >= 0.4, r["mate_age"]
    finally:
        g.close()


def test_a_seeded_game_with_an_impaired_network_repeats_bit_for_bit():
    net = {"drop": 0.3, "jitter_s": 0.15, "reorder": True}
    runs = []
    for _ in range(2):
        g = _small_game(net, 1.2, seed=99)
        try:
            runs.append(([g.software[rid].blackboard["wcm.team"].read_raw() for rid in g.software],
                         g.hub.stats()["impaired_dropped"], g.world.ball_position().tobytes()))
        finally:
            g.close()
    assert runs[0] == runs[1]
    assert runs[0][1] > 0
