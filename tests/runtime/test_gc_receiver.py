"""The robot's GameController receiver: real UDP on loopback (sim/network.py's hub), real shared memory
(read back through read-only attached readers, as the dashboard does)."""
import math
import random
import socket
import uuid

import numpy as np
import pytest

from runtime.gamecontroller import packets as P
from runtime.gamecontroller.receiver import (GameControl, GameControlParams, MODE_BUTTONS, MODE_FALLBACK,
                                             MODE_GC, NEVER)
from runtime.ports import Body
from runtime.shm import Blackboard, attach
from sim.network import UdpHub
from sim.world import World

US, THEM = 25, 26


class ClockBody(Body):
    """A Body where only the clock and the buttons matter (the receiver reads nothing else)."""

    def __init__(self):
        self.t = 0.0
        self.chest = False
        self.left = np.zeros(2, bool)
        self.right = np.zeros(2, bool)

    def time_s(self): return self.t
    def joint_positions_rad(self): return np.zeros(22)
    def joint_commands_rad(self): return np.zeros(22)
    def set_joint_commands_rad(self, q, mask=None): pass
    def stiffness(self): return np.zeros(22)
    def set_stiffness(self, s, mask=None): pass
    def imu(self): raise NotImplementedError
    def fsr_kg(self): return np.zeros(4), np.zeros(4)
    def sonar_m(self): return 2.5, 2.5
    def chest_button(self): return self.chest
    def bumpers(self): return self.left.copy(), self.right.copy()
    def battery(self): return 1.0, 0.0
    def set_leds(self, name, rgb): pass


class Rig:
    """A receiver for blue2 of team 25 on a hub, a GameController socket, readers of the gcm tables."""

    def __init__(self, player=2, colour=P.TEAM_BLUE, network=True, body=None, **kw):
        self.ns = f"gc{uuid.uuid4().hex[:8]}"
        self.board = Blackboard("blue2", self.ns)
        self.hub = UdpHub(gc_port=0, inbox_size=10000)
        self.gc = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gc.bind(("127.0.0.1", 0))
        self.gc.setblocking(False)
        self.body = body or ClockBody()
        self.player = player
        net = self.hub.port("blue2") if network else None
        kw.setdefault("return_ports", {18: self.gc.getsockname()[1]})
        self.rx = GameControl("blue2", self.body, self.board, net, US, colour, player, port=self.hub.gc_port, **kw)
        self.game = attach("blue2", "gcm.game", self.ns)
        self.team = attach("blue2", "gcm.team", self.ns)
        self.control = attach("blue2", "gcm.control", self.ns)

    def send(self, *datagrams):
        for d in datagrams:
            self.gc.sendto(d, ("127.0.0.1", self.hub.gc_port))
        self.hub.expect(len(datagrams))
        self.hub.poll()

    def tick(self, dt=0.0, *datagrams):
        self.body.t += dt
        if datagrams:
            self.send(*datagrams)
        self.rx.update()

    def returns(self):
        out = []
        while True:
            try:
                data, _ = self.gc.recvfrom(2048)
            except BlockingIOError:
                return out
            out.append(P.parse_return(data))

    def close(self):
        for r in (self.game, self.team, self.control):
            r.close()
        self.gc.close()
        self.hub.close()
        self.board.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def packet(version=18, state=P.STATE_INITIAL, our_index=0, us=US, them=THEM, **kw):
    numbers = (us, them) if our_index == 0 else (them, us)
    d = P.GameControlData.default(version, numbers, state=state)
    for key, value in kw.items():
        setattr(d, key, value)
    return d


def raw(d):
    return P.build_control(d)


# ---- accepted packets -------------------------------------------------------------------------------

@pytest.mark.parametrize("version", [7, 18])
def test_udp_packets_drive_the_game_initial_to_finished(rig, version):
    """initial -> ready -> set -> playing -> (own penalty) -> playing -> finished, only from UDP packets."""
    me = rig.player - 1
    seen = []
    for state, penalty in ((P.STATE_INITIAL, 0), (P.STATE_READY, 0), (P.STATE_SET, 0), (P.STATE_PLAYING, 0),
                           (P.STATE_PLAYING, P.PENALTY_2013_PLAYER_PUSHING), (P.STATE_PLAYING, 0),
                           (P.STATE_FINISHED, 0)):
        d = packet(version, state)
        d.teams[0].players[me].penalty = penalty
        d.teams[0].players[me].secs_till_unpenalised = 30 if penalty else 0
        rig.tick(0.5, raw(d))
        g, c = rig.game.read(), rig.control.read()
        seen.append((int(g["state"]), int(g["penalty"][me]), int(c["penalty_secs"])))
        assert c["mode"] == MODE_GC and c["heard"] == 1 and c["version"] == version
    assert seen == [(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0), (3, 2, 30), (3, 0, 0), (4, 0, 0)]
    c = rig.control.read()
    assert c["accepted"] == c["received"] == 7
    assert c["last_source"] == "%s:%d" % rig.gc.getsockname()


@pytest.mark.parametrize("version", [7, 18])
def test_every_gcm_field_follows_the_packet(rig, version):
    d = packet(version, P.STATE_PLAYING, our_index=1, first_half=0, secs_remaining=321, players_per_team=5)
    ours, theirs = d.teams[1], d.teams[0]
    ours.score, theirs.score = 2, 1
    ours.colour, theirs.colour = P.TEAM_RED, P.TEAM_BLUE
    for k in range(5):
        ours.players[k].penalty, theirs.players[k].penalty = k, 10 + k
    d.kicking_team = P.TEAM_RED if version == 7 else US   # v7: a colour; v18: a team number
    rig.tick(0.5, raw(d))
    g, t, c = rig.game.read(), rig.team.read(), rig.control.read()
    assert (g["state"], g["half"], g["time_remaining"], g["nplayers"], g["kickoff"]) == (3, 2, 321, 5, 1)
    assert (g["our_score"], g["opponent_score"]) == (2, 1)
    assert list(g["penalty"]) == [0, 1, 2, 3, 4] and list(g["opponent_penalty"]) == [10, 11, 12, 13, 14]
    assert (t["number"], t["color"], t["player_id"]) == (US, P.TEAM_RED, 2)
    assert c["team_index"] == 1 and g["last_update"] == 0.5 and g["gc_latency"] == 0.0
    d.kicking_team = P.TEAM_BLUE if version == 7 else THEM
    rig.tick(0.25, raw(d))
    assert rig.game.read()["kickoff"] == 0
    rig.tick(0.25)
    assert rig.game.read()["gc_latency"] == pytest.approx(0.25)


def test_v18_extras_standby_set_play_timeout(rig):
    d = packet(18, P.STATE_STANDBY, set_play=P.SET_PLAY_CORNER_KICK, game_phase=P.GAME_PHASE_TIMEOUT,
               secondary_time=17, packet_number=77, kicking_team=P.KICKING_TEAM_NONE)
    rig.tick(0.1, raw(d))
    g, c = rig.game.read(), rig.control.read()
    assert g["state"] == P.STATE_INITIAL and c["gc_state"] == P.STATE_STANDBY   # standby shows as initial
    assert (c["set_play"], c["game_phase"], c["secondary_time"], c["packet_number"], c["kicking_team"]) == \
        (P.SET_PLAY_CORNER_KICK, P.GAME_PHASE_TIMEOUT, 17, 77, 255)
    assert g["paused"] == 1 and g["kickoff"] == 0


def test_the_newest_of_several_packets_wins(rig):
    rig.tick(0.1, raw(packet(18, P.STATE_READY)), raw(packet(18, P.STATE_SET)), b"junk")
    assert rig.game.read()["state"] == P.STATE_SET
    assert rig.control.read()["accepted"] == 2 and rig.control.read()["ignored_header"] == 1


# ---- the fuzz test ----------------------------------------------------------------------------------

def test_thousands_of_bad_datagrams_change_nothing_and_are_counted(rig):
    rng = random.Random(1515)
    good18, good7 = raw(packet(18, P.STATE_READY)), raw(packet(7, P.STATE_READY))
    rig.tick(0.1, good18)
    before = (rig.game.read_raw(), rig.team.read_raw())
    expected = {"size": 0, "header": 0, "version": 0, "team": 0}
    sent = []

    def add(reason, datagram):
        if reason:
            expected[reason] += 1
        sent.append(datagram)

    for _ in range(4000):
        kind = rng.randrange(7)
        good = good18 if rng.random() < 0.5 else good7
        if kind == 0:    # wrong size: a valid packet cut short or padded
            n = rng.choice([rng.randrange(len(good)), len(good) + rng.randrange(1, 60)])
            add("size", good[:n] if n < len(good) else good + bytes(rng.randrange(256) for _ in range(n - len(good))))
        elif kind == 1:  # wrong header
            hdr = bytes(rng.randrange(256) for _ in range(4))
            add("header" if hdr != b"RGme" else None, hdr + good[4:])
        elif kind == 2:  # wrong version: any other version byte (v7's uint32 kept 7 only with zeros after)
            b = bytearray(good18)
            b[4] = rng.choice([v for v in range(256) if v not in (7, 18)])
            add("version", bytes(b))
        elif kind == 3:  # a well-formed packet for other teams
            other = packet(rng.choice([7, 18]), P.STATE_PLAYING, us=rng.randrange(27, 256), them=rng.randrange(1, 25))
            add("team", raw(other))
        elif kind == 4:  # truncated to almost nothing
            add("size", good[:rng.randrange(5)])
        elif kind == 5:  # random bytes that cannot start with RGme
            body = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300)))
            add("size" if len(body) < 4 else "header", body if body[:1] != b"R" else b"X" + body[1:])
        else:            # a valid header and version, random rest of a wrong length
            add("size", b"RGme\x12" + bytes(rng.randrange(256) for _ in range(rng.choice([0, 50, 112, 114, 200]))))
    for k in range(0, len(sent), 500):      # in bursts, a few updates apart; the clock stands still
        rig.tick(0.0, *sent[k:k + 500])
        rig.tick(0.0)
    c = rig.control.read()
    assert {r: int(c[f"ignored_{r}"]) for r in expected} == expected
    assert (c["received"], c["accepted"], c["errors"]) == (len(sent) + 1, 1, 0)
    assert rig.hub.stats()["dropped"] == {"blue2": 0}
    assert (rig.game.read_raw(), rig.team.read_raw()) == before      # gcm byte for byte as it was
    assert rig.game.read()["state"] == P.STATE_READY
    assert c["mode"] == MODE_GC and "from 127.0.0.1" in c["last_ignored"]


def test_random_datagrams_never_raise():
    """Anything at all, including bit flips of valid packets: counted, never raised."""
    r = Rig()
    try:
        rng = random.Random(7)
        good = [raw(packet(v, P.STATE_PLAYING)) for v in (7, 18)]
        sent = 0
        for _ in range(6):
            burst = []
            for _ in range(400):
                if rng.random() < 0.5:
                    burst.append(bytes(rng.randrange(256) for _ in range(rng.randrange(200))))
                else:
                    b = bytearray(rng.choice(good))
                    for _ in range(rng.randrange(1, 4)):
                        b[rng.randrange(8, len(b))] = rng.randrange(256)   # header and version intact
                    burst.append(bytes(b))
            sent += len(burst)
            r.tick(0.05, *burst)
        c = r.control.read()
        ignored = sum(c[f"ignored_{k}"] for k in ("size", "header", "version", "team"))
        assert c["received"] == sent and c["accepted"] + ignored + c["errors"] == sent
        assert c["accepted"] > 0    # bit flips past the header often leave a valid packet for us
    finally:
        r.close()


def test_impossible_values_are_ignored(rig):
    rig.tick(0.1, raw(packet(18, P.STATE_READY)))
    rig.tick(0.1, raw(packet(18, 9)), raw(packet(7, P.STATE_STANDBY)))
    c = rig.control.read()
    assert rig.game.read()["state"] == P.STATE_READY and c["errors"] == 2
    assert "not a v7 game state" in c["last_ignored"]


def test_a_network_error_is_counted_with_its_message():
    r = Rig()
    try:
        r.rx.port = 1   # a port the hub does not have
        r.tick(0.01)
        c = r.control.read()
        assert c["errors"] == 1 and "no UDP port 1" in c["last_ignored"]
    finally:
        r.close()


# ---- stale packets and the button fallback ------------------------------------------------------------

def _press(rig, dt=0.05):
    rig.body.chest = True
    rig.tick(dt)
    rig.body.chest = False
    rig.tick(dt)


def test_stale_gc_falls_back_to_the_chest_button(rig):
    me = rig.player - 1
    rig.tick(0.0, raw(packet(7, P.STATE_PLAYING)))
    rig.tick(9.9)
    assert rig.control.read()["mode"] == MODE_GC
    _press(rig, 0.0)
    assert rig.game.read()["penalty"][me] == 0                 # a GameController is heard: the button waits
    rig.tick(0.11)                                             # 10.01 s since the last packet
    c = rig.control.read()
    assert c["mode"] == MODE_FALLBACK and c["heard"] == 0 and c["lost"] == 1
    assert rig.game.read()["gc_latency"] == pytest.approx(10.01)
    _press(rig)
    assert rig.game.read()["penalty"][me] == P.PENALTY_MANUAL
    _press(rig)
    assert rig.game.read()["penalty"][me] == 0
    rig.tick(0.1, raw(packet(7, P.STATE_SET)))                 # the GameController is back
    assert rig.control.read()["mode"] == MODE_GC and rig.game.read()["state"] == P.STATE_SET
    assert rig.control.read()["button_presses"] == 3


def test_chest_button_walks_initial_ready_set_playing_and_toggles_the_penalty(rig):
    me = rig.player - 1
    rig.tick(0.01)
    assert rig.control.read()["mode"] == MODE_FALLBACK       # never heard a GameController
    states = []
    for _ in range(6):
        _press(rig)
        g = rig.game.read()
        states.append((int(g["state"]), int(g["penalty"][me])))
    assert states == [(1, 0), (2, 0), (3, 0), (3, 15), (3, 0), (3, 15)]
    rig.body.chest = True                                    # holding it is one press
    for _ in range(20):
        rig.tick(0.05)
    assert rig.game.read()["penalty"][me] == 0 and rig.control.read()["button_presses"] == 7


def test_bumpers_toggle_colour_and_kickoff_in_initial_only(rig):
    assert rig.team.read()["color"] == P.TEAM_BLUE and rig.game.read()["kickoff"] == 1
    rig.body.left[:] = (True, False)                         # one bumper is not enough
    rig.tick(0.05)
    assert rig.team.read()["color"] == P.TEAM_BLUE
    rig.body.left[:] = (True, True)
    rig.tick(0.05)
    assert rig.team.read()["color"] == P.TEAM_RED
    rig.tick(0.05)                                           # still held: no second toggle
    rig.body.left[:] = False
    rig.body.right[:] = True
    rig.tick(0.05)
    assert rig.team.read()["color"] == P.TEAM_RED and rig.game.read()["kickoff"] == 0
    rig.body.right[:] = False
    rig.tick(0.05)
    _press(rig)                                              # ready: bumpers do nothing now
    rig.body.left[:] = True
    rig.tick(0.05)
    assert rig.team.read()["color"] == P.TEAM_RED and rig.game.read()["state"] == P.STATE_READY
    c = rig.control.read()
    assert (c["bumper_left"], c["bumper_right"]) == (2, 1)


def test_buttons_do_nothing_while_a_gc_is_heard(rig):
    rig.tick(0.0, raw(packet(18, P.STATE_INITIAL)))
    _press(rig)
    rig.body.left[:] = True
    rig.body.right[:] = True
    rig.tick(0.05)
    assert rig.game.read()["state"] == P.STATE_INITIAL and rig.team.read()["color"] == P.TEAM_BLUE
    assert rig.game.read()["kickoff"] == 1   # v18 default packet: team 0 (us) kicks off


def test_without_a_network_the_robot_plays_and_only_buttons_change_it():
    r = Rig(network=False)
    try:
        r.tick(0.01)
        c, g = r.control.read(), r.game.read()
        assert c["mode"] == MODE_BUTTONS and g["state"] == P.STATE_PLAYING and g["gc_latency"] == NEVER
        _press(r)
        assert r.game.read()["penalty"][r.player - 1] == P.PENALTY_MANUAL
    finally:
        r.close()


@pytest.fixture
def single():
    with World("single") as w:
        yield w


def test_the_chest_button_of_a_simulated_nao(single):
    """The same fallback on a SimRobot, pressed as the dashboard does (physics is not involved)."""
    robot = single.robots[single.robot_ids[0]]
    ns = f"gc{uuid.uuid4().hex[:8]}"
    with Blackboard(robot.robot_id, ns) as board:
        rx = GameControl(robot.robot_id, robot, board, None, US, P.TEAM_BLUE, 1)
        board["gcm.game"].write(state=P.STATE_INITIAL)
        rx.game["state"] = float(P.STATE_INITIAL)
        reader = attach(robot.robot_id, "gcm.game", ns)
        states = []
        for k in range(8):
            robot.press_chest_button(k % 2 == 0)
            single.step(1)
            rx.update()
            states.append(int(reader.read()["state"]))
        assert states == [1, 1, 2, 2, 3, 3, 3, 3]
        assert reader.read()["penalty"][0] == P.PENALTY_MANUAL and single.time_s > 0
        robot.set_bumpers(left=(True, True))   # not in initial: nothing
        single.step(1)
        rx.update()
        assert attach(robot.robot_id, "gcm.team", ns).read()["color"] == P.TEAM_BLUE
        reader.close()


# ---- return packets ---------------------------------------------------------------------------------

def test_v18_return_packets_at_1_hz_with_pose_ball_and_fall(rig):
    board = rig.board
    board.create("wcm.robot").write(pose=[1.25, -0.5, 0.25])
    board.create("wcm.goal").write(attack=[4.5, 0.0, 0.0])
    board.create("wcm.ball").write(x=0.75, y=0.125, age=0.5)
    board.create("mcm.motion").write(is_fallen=1.0)
    d = packet(18, P.STATE_PLAYING)
    rig.tick(0.0, raw(d))
    for _ in range(30):
        rig.tick(0.1, raw(d))      # 3.0 s of packets at 10 Hz
    got = rig.returns()
    assert len(got) == 4           # t = 0, 1, 2, 3 s
    r = got[0]
    assert (r.version, r.team, r.player, r.fallen) == (4, US, 2, 1)
    assert r.pose == pytest.approx((1250.0, -500.0, 0.25)) and r.ball == pytest.approx((750.0, 125.0))
    assert r.ball_age == 0.5
    c = rig.control.read()
    assert c["returns_sent"] == 4 and c["return_version"] == 4
    # attacking -x: the pose is turned so +x points at the goal we attack
    board["wcm.goal"].write(attack=[-4.5, 0.0, 0.0])
    board["wcm.ball"].write(age=NEVER)
    rig.tick(1.0, raw(d))
    r = rig.returns()[-1]
    assert r.pose == pytest.approx((-1250.0, 500.0, 0.25 - math.pi)) and r.ball_age == -1.0


def test_v7_return_packets_are_alive_messages_to_the_gc_port_and_manual_penalties(rig):
    heard = []
    rig.hub.on_return.append(lambda data, addr: heard.append(P.parse_return(data)))
    d = packet(7, P.STATE_PLAYING)
    rig.tick(0.0, raw(d))
    rig.tick(0.5, raw(d))
    rig.tick(0.5, raw(d))          # 1 s: the second alive
    rig.hub.poll()                 # the GameController side reads it in the next tick's poll
    assert [(r.version, r.team, r.player, r.message) for r in heard] == [(1, US, 2, P.RETURN_ALIVE)] * 2
    _press(rig, 0.1)               # playing, heard: asks the GameController to penalise us
    rig.hub.poll()
    assert heard[-1].message == P.RETURN_MANUAL_PENALISE
    assert rig.game.read()["penalty"][1] == 0   # the GameController decides, not the button
    d.teams[0].players[1].penalty = P.PENALTY_MANUAL
    rig.tick(0.1, raw(d))
    _press(rig, 0.1)
    rig.hub.poll()
    assert heard[-1].message == P.RETURN_MANUAL_UNPENALISE
    assert rig.returns() == []     # nothing went to the v18 return port


def test_no_return_packets_without_a_gc_or_when_switched_off():
    r = Rig(params=GameControlParams(send_returns=False))
    try:
        r.tick(0.0, raw(packet(18, P.STATE_PLAYING)))
        r.tick(1.5, raw(packet(18, P.STATE_PLAYING)))
        assert r.returns() == [] and r.control.read()["returns_sent"] == 0
    finally:
        r.close()


def test_bad_construction_is_refused_with_a_clear_message():
    body = ClockBody()
    with Blackboard("blue9", f"gc{uuid.uuid4().hex[:8]}") as board:
        with pytest.raises(ValueError, match="player must be 1..5, got 6"):
            GameControl("blue9", body, board, None, US, 0, 6)
        with pytest.raises(ValueError, match="team_colour must be 0 .blue. or 1 .red., got 2"):
            GameControl("blue9", body, board, None, US, 2, 1)
        with pytest.raises(ValueError, match="team_number must be an SPL team number 0..255, got 300"):
            GameControl("blue9", body, board, None, 300, 0, 1)
    with pytest.raises(ValueError, match="needs a blackboard"):
        GameControl("blue9", body, None, None, US, 0, 1)
