"""The built-in GameController (sim/gamecontroller.py): the 2013 game flow on simulation time, its packets
read back from a real UDP socket on the loopback and parsed with the protocol module, return packets sent
to it over real UDP, and penalised robots moved in a real MuJoCo world."""
from __future__ import annotations

import math
import pickle
import socket

import pytest

from runtime.gamecontroller import packets as pk
from sim.gamecontroller import (DEFENDS, BuiltinGameController, GameControllerParams, GcInvalid, GcRefused,
                                GcUnknownRobot, load_gamecontroller_params)

TICK = 0.01
ROBOTS = [(f"{team}{n}", team, n) for team in ("blue", "red") for n in range(1, 6)]


class Clock:
    """Simulation time, advanced in 10 ms ticks as World.step does."""

    def __init__(self):
        self.tick = 0

    def __call__(self) -> float:
        return self.tick * TICK


class Wire:
    """A real UDP socket on the loopback the GameController sends to, as the robots' hub is."""

    def __init__(self):
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rx.bind(("127.0.0.1", 0))
        self.rx.settimeout(1.0)
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.address = self.rx.getsockname()
        self.sent = 0

    def send(self, data: bytes) -> None:
        self.tx.sendto(data, self.address)
        self.sent += 1

    def packets(self) -> list[pk.GameControlData]:
        """Every datagram sent so far, parsed (they are on the loopback already: sendto delivered them)."""
        out = []
        self.rx.setblocking(False)
        while True:
            try:
                data, _ = self.rx.recvfrom(2048)
            except BlockingIOError:
                break
            out.append(pk.parse_control(data))
        self.rx.settimeout(1.0)
        return out

    def close(self) -> None:
        self.rx.close()
        self.tx.close()


@pytest.fixture
def wire():
    w = Wire()
    yield w
    w.close()


def make(wire: Wire, protocol: int = 18, **params) -> tuple[BuiltinGameController, Clock]:
    clock = Clock()
    gc = BuiltinGameController(teams={"blue": 25, "red": 26}, protocol=protocol, send=wire.send, clock=clock,
                               params=GameControllerParams(**params), robots=ROBOTS, return_port=0)
    return gc, clock


def run(gc: BuiltinGameController, clock: Clock, seconds: float) -> None:
    for _ in range(round(seconds / TICK)):
        gc.tick()
        clock.tick += 1


def last(wire: Wire) -> pk.GameControlData:
    packets = wire.packets()
    assert packets, "no packet arrived"
    return packets[-1]


@pytest.mark.parametrize("protocol", [7, 18])
def test_packets_go_out_at_2hz_on_sim_time_and_parse_with_the_right_fields(wire, protocol):
    gc, clock = make(wire, protocol)
    try:
        run(gc, clock, 5.0)
        packets = wire.packets()
        assert len(packets) == 10  # t = 0, 0.5, ..., 4.5 s of simulated time: 2 Hz
        assert wire.sent == gc.status()["packets_sent"] == 10
        for k, p in enumerate(packets):
            assert p.version == protocol
            assert p.state == pk.STATE_INITIAL and p.first_half == 1 and p.secs_remaining == 600
            assert p.players_per_team == 5
            assert [t.team_number for t in p.teams] == [25, 26]
            assert [t.colour for t in p.teams] == [0, 1]
            assert [t.score for t in p.teams] == [0, 0]
            assert all(r.penalty == 0 for t in p.teams for r in t.players)
            if protocol == 18:
                assert p.packet_number == k
                assert p.kicking_team == 25  # a team number
            else:
                assert p.kicking_team == 0  # a colour: blue
                assert p.drop_in_time == 0xFFFF  # no drop-in yet
    finally:
        gc.close()


def test_the_2013_flow_initial_ready_set_playing_and_the_clock_runs_only_in_playing(wire):
    gc, clock = make(wire, half_s=60)
    try:
        run(gc, clock, 2.0)
        assert last(wire).secs_remaining == 60  # initial: the clock stands
        gc.set_state("ready")
        run(gc, clock, 10.0)
        p = last(wire)
        assert p.state == pk.STATE_READY and p.secs_remaining == 60
        assert 35 <= p.secondary_time <= 36  # 45 s of ready, ~9.5 s gone at the last packet
        run(gc, clock, 35.5)  # ready ran out after 45 s: set by itself (ready_to_set = auto)
        assert gc.state == "set" and last(wire).state == pk.STATE_SET
        run(gc, clock, 5.0)
        assert last(wire).secs_remaining == 60  # set: still standing
        gc.set_state("playing")
        run(gc, clock, 10.0)
        p = last(wire)
        assert p.state == pk.STATE_PLAYING and p.secs_remaining == 51  # 9.5 s gone, rounded up
        assert gc.status()["clock_s"] == pytest.approx(50.0, abs=1e-6)
    finally:
        gc.close()


def test_ready_waits_for_the_operator_when_asked(wire):
    gc, clock = make(wire, ready_to_set="operator")
    try:
        gc.set_state("ready")
        run(gc, clock, 60.0)
        assert gc.state == "ready" and gc.status()["secondary_s"] == 0
        gc.set_state("set")
        assert gc.state == "set"
    finally:
        gc.close()


def test_set_to_playing_after_a_delay_for_unattended_games(wire):
    gc, clock = make(wire, set_to_playing_s=3.0)
    try:
        gc.set_state("ready")
        run(gc, clock, 45.0 + 2.5)
        assert gc.state == "set"
        run(gc, clock, 1.0)
        assert gc.state == "playing"
    finally:
        gc.close()


def test_a_goal_scores_goes_back_to_ready_and_the_conceding_team_kicks_off(wire):
    gc, clock = make(wire)
    try:
        with pytest.raises(GcRefused, match="only in playing"):
            gc.goal("blue")  # a goal in initial
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        run(gc, clock, 3.0)
        gc.goal("blue")
        run(gc, clock, 1.0)
        p = last(wire)
        assert p.state == pk.STATE_READY and [t.score for t in p.teams] == [1, 0]
        assert p.kicking_team == 26  # red conceded: red kicks off
        assert p.secondary_time in (44, 45)  # a fresh ready time
        gc.set_state("set"); gc.set_state("playing")
        gc.goal("red")
        run(gc, clock, 0.5)
        p = last(wire)
        assert [t.score for t in p.teams] == [1, 1] and p.kicking_team == 25
        gc.undo_goal("red")
        assert gc.score == {"blue": 1, "red": 0}
        with pytest.raises(GcRefused, match="no goal to take back"):
            gc.undo_goal("red")
    finally:
        gc.close()


def test_v7_kick_off_is_a_colour_and_drop_ball_is_2(wire):
    gc, clock = make(wire, protocol=7)
    try:
        gc.kick_off("red")
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        run(gc, clock, 0.5)
        assert last(wire).kicking_team == 1  # red
        gc.drop_in("blue")
        run(gc, clock, 3.0)
        p = last(wire)
        assert p.drop_in_team == 0 and p.drop_in_time == 2  # blue, ~2.5 s ago at the last packet
        gc.drop_ball()
        run(gc, clock, 0.5)
        p = last(wire)
        assert p.state == pk.STATE_READY and p.kicking_team == 2  # DROPBALL
        with pytest.raises(GcRefused, match="drop ball is for a game in playing"):
            gc.drop_ball()
    finally:
        gc.close()


def test_v18_drop_ball_has_no_kicking_team(wire):
    gc, clock = make(wire)
    try:
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        gc.drop_ball()
        run(gc, clock, 0.5)
        assert last(wire).kicking_team == 255
    finally:
        gc.close()


def test_a_penalty_counts_down_in_the_packet_and_the_robot_comes_back_when_the_time_is_up(wire):
    gc, clock = make(wire)
    try:
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        gc.penalise("blue3", 2)  # player pushing
        run(gc, clock, 0.5)
        p = last(wire)
        assert (p.teams[0].players[2].penalty, p.teams[0].players[2].secs_till_unpenalised) == (2, 30)
        assert all(r.penalty == 0 for r in p.teams[1].players)
        run(gc, clock, 10.0)
        assert last(wire).teams[0].players[2].secs_till_unpenalised == 20  # the last packet: t = 10 s
        with pytest.raises(GcRefused, match="already penalised"):
            gc.penalise("blue3", 4)
        run(gc, clock, 19.4)  # to t = 29.89 s
        assert "blue3" in gc.penalties
        run(gc, clock, 0.2)  # 30 s are up
        assert "blue3" not in gc.penalties
        run(gc, clock, 0.5)
        assert last(wire).teams[0].players[2].penalty == 0
    finally:
        gc.close()


def test_penalty_clocks_stand_in_initial_and_untimed_penalties_wait_for_unpenalise(wire):
    gc, clock = make(wire)
    try:
        gc.penalise("red2", 5)
        gc.penalise("red4", 15)  # manual: no timer
        run(gc, clock, 40.0)  # initial: the penalty clock does not run
        assert gc.penalties["red2"]["left"] == pytest.approx(30.0)
        gc.set_state("ready")
        run(gc, clock, 31.0)
        assert "red2" not in gc.penalties and "red4" in gc.penalties
        p = last(wire)
        assert (p.teams[1].players[3].penalty, p.teams[1].players[3].secs_till_unpenalised) == (15, 0)
        gc.unpenalise("red4")
        assert gc.penalties == {}
        with pytest.raises(GcRefused, match="not penalised"):
            gc.unpenalise("red4")
    finally:
        gc.close()


def test_without_auto_unpenalise_the_robot_waits_at_zero(wire):
    gc, clock = make(wire, auto_unpenalise=False)
    try:
        gc.set_state("ready")
        gc.penalise("blue1", 1)
        run(gc, clock, 35.0)
        assert gc.penalties["blue1"]["left"] == 0.0
        assert gc.status()["teams"][0]["robots"][0]["secs_till_unpenalised"] == 0
    finally:
        gc.close()


def test_two_halves_half_time_and_the_second_half_kick_off_goes_to_the_other_team(wire):
    gc, clock = make(wire, half_s=20, half_time_s=30, first_kick_off="red")
    try:
        with pytest.raises(GcRefused):
            gc.set_state("finished")  # not from initial
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        gc.penalise("blue2", 2)
        run(gc, clock, 20.5)
        assert gc.state == "finished" and gc.first_half
        st = gc.status()
        assert st["secs_remaining"] == 0 and st["secondary_label"] == "half-time"
        run(gc, clock, 10.0)
        assert 19 <= last(wire).secondary_time <= 20  # the break counts down
        with pytest.raises(GcRefused):
            gc.set_state("ready")  # finished: only next half (or reset)
        gc.next_half()
        run(gc, clock, 0.5)
        p = last(wire)
        assert p.state == pk.STATE_INITIAL and p.first_half == 0 and p.secs_remaining == 20
        assert p.kicking_team == 25  # red kicked off the first half: blue the second
        assert gc.penalties == {}  # lifted at half time
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        run(gc, clock, 21.0)
        assert gc.state == "finished" and gc.status()["secondary_label"] is None
        with pytest.raises(GcRefused, match="already the second half"):
            gc.next_half()
        gc.reset()
        assert (gc.state, gc.first_half, gc.status()["secs_remaining"]) == ("initial", True, 20)
    finally:
        gc.close()


def test_a_timeout_stops_the_game_gives_the_kick_off_away_and_ends_by_itself(wire):
    gc, clock = make(wire, timeout_s=60)
    try:
        gc.set_state("ready")
        gc.penalise("red3", 2)
        gc.timeout("blue")
        run(gc, clock, 10.0)
        p = last(wire)
        assert p.state == pk.STATE_INITIAL and p.game_phase == 3  # v18: timeout
        assert p.kicking_team == 26 and 50 <= p.secondary_time <= 51
        assert gc.penalties["red3"]["left"] == pytest.approx(30.0)  # penalty clocks stand in a timeout
        with pytest.raises(GcRefused):
            gc.timeout("red")  # one timeout at a time
        run(gc, clock, 51.0)
        assert gc.status()["timeout"] is None and gc.state == "initial"
        with pytest.raises(GcRefused, match="no timeout left"):
            gc.timeout("blue")  # one per team
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        with pytest.raises(GcRefused, match="while the game is stopped"):
            gc.timeout("red")
    finally:
        gc.close()


def test_commands_name_what_is_valid(wire):
    gc, clock = make(wire)
    try:
        with pytest.raises(GcInvalid, match="states: initial, ready, set, playing, finished"):
            gc.set_state("halftime")
        with pytest.raises(GcInvalid, match="teams: blue, red"):
            gc.goal("green")
        with pytest.raises(GcUnknownRobot, match="robots: blue1, blue2"):
            gc.penalise("blue7", 2)
        with pytest.raises(GcInvalid, match="codes: 1 illegal ball contact.*15 manual"):
            gc.penalise("blue2", 12)
        with pytest.raises(GcRefused, match="from initial: ready"):
            gc.set_state("playing")
        assert gc.status()["allowed"]["states"] == ["ready"]
    finally:
        gc.close()


def test_v7_codes_are_the_2013_ones(wire):
    gc, clock = make(wire, protocol=7)
    try:
        names = {p["code"]: p["name"] for p in gc.status()["penalty_codes"]}
        assert names[1] == "ball holding" and names[5] == "illegal defender" and 9 not in names
        with pytest.raises(GcInvalid):
            gc.penalise("blue2", 9)
    finally:
        gc.close()


def test_v4_return_packets_over_udp_are_heard_per_robot(wire):
    gc, clock = make(wire)
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        to = ("127.0.0.1", gc.return_port)
        robot.sendto(pk.build_return(pk.ReturnData(version=4, team=26, player=3, fallen=1,
                                                   pose=(1500.0, -200.0, 3.0), ball_age=0.5, ball=(800.0, 0.0))), to)
        robot.sendto(pk.build_return(pk.ReturnData(version=4, team=99, player=3)), to)  # not a team of ours
        robot.sendto(b"RGrt\x04garbage", to)
        run(gc, clock, 2.0)
        st = gc.status()
        heard = st["teams"][1]["robots"][2]["heard"]
        assert heard["version"] == 4 and heard["fallen"] is True and heard["count"] == 1
        assert heard["pose"] == pytest.approx([1500.0, -200.0, 3.0]) and heard["ball_age_s"] == pytest.approx(0.5)
        assert heard["age_s"] == pytest.approx(1.99, abs=0.011)  # heard in the first tick, 2 s ago
        assert st["returns_heard"] == 1 and st["returns_ignored"] == 2
        assert st["teams"][0]["robots"][0]["heard"] is None
    finally:
        robot.close()
        gc.close()


def test_v1_manual_penalise_and_unpenalise_messages_are_applied(wire):
    gc, clock = make(wire, protocol=7)
    try:
        # v1 comes through the hub (on_return), on the GameController port
        gc.set_state("ready")
        gc.on_return(pk.build_return(pk.ReturnData(version=1, team=25, player=4, message=0)), ("127.0.0.1", 5000))
        assert gc.penalties["blue4"] == {"code": 15, "left": None}
        run(gc, clock, 0.5)
        assert last(wire).teams[0].players[3].penalty == 15
        gc.on_return(pk.build_return(pk.ReturnData(version=1, team=25, player=4, message=1)), ("127.0.0.1", 5000))
        assert "blue4" not in gc.penalties
        gc.on_return(pk.build_return(pk.ReturnData(version=1, team=25, player=4, message=2)), ("127.0.0.1", 5000))
        heard = gc.status()["teams"][0]["robots"][3]["heard"]
        assert heard["message"] == "alive" and heard["count"] == 3 and heard["fallen"] is None
    finally:
        gc.close()


def test_through_the_robots_hub_v4_returns_on_its_return_port_reach_the_gamecontroller():
    """The server's wiring: the hub owns the GameController and return ports, the GameController sends to
    the hub over UDP and hears returns through hub.on_return."""
    from sim.network import UdpHub

    with UdpHub(gc_port=0, return_port=0) as hub, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as robot:
        clock = Clock()

        def send(data: bytes) -> None:
            tx.sendto(data, ("127.0.0.1", hub.gc_port))
            hub.expect(1)

        gc = BuiltinGameController(send=send, clock=clock, robots=ROBOTS, return_port=hub.return_port,
                                   listen_returns=False)
        hub.on_return.append(gc.on_return)
        net = hub.port("blue2")
        gc.set_state("ready")
        gc.tick()
        hub.poll()
        got = net.receive(hub.gc_port)
        assert len(got) == 1 and pk.parse_control(got[0][0]).state == pk.STATE_READY  # in the same tick
        robot.sendto(pk.build_return(pk.ReturnData(version=4, team=25, player=2, fallen=0, pose=(10.0, 20.0, 0.5))),
                     ("127.0.0.1", hub.return_port))
        hub.expect(1)
        hub.poll()
        heard = gc.status()["teams"][0]["robots"][1]["heard"]
        assert heard is not None and heard["pose"] == pytest.approx([10.0, 20.0, 0.5]) and heard["fallen"] is False
        gc.close()


def test_snapshot_restore_continues_the_same_game(wire):
    gc, clock = make(wire)
    try:
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        gc.penalise("red5", 4)
        run(gc, clock, 7.3)
        wire.packets()  # what went out before the snapshot
        snap = pickle.loads(pickle.dumps(gc.snapshot()))
        tick = clock.tick
        run(gc, clock, 12.0)
        gc.goal("red")
        run(gc, clock, 3.0)
        first = [pk.build_control(p) for p in wire.packets()]
        gc.restore(snap)
        clock.tick = tick
        assert gc.state == "playing" and gc.score == {"blue": 0, "red": 0}
        run(gc, clock, 12.0)
        gc.goal("red")
        run(gc, clock, 3.0)
        assert [pk.build_control(p) for p in wire.packets()] == first
    finally:
        gc.close()


def test_a_clock_that_goes_back_resynchronises(wire):
    gc, clock = make(wire)
    try:
        gc.set_state("ready")
        run(gc, clock, 5.0)
        clock.tick -= 300  # a snapshot 3 s back was restored in the world
        run(gc, clock, 1.0)
        assert gc.ready_left == pytest.approx(45 - 4.99 - 0.99, abs=1e-6)
        assert len(wire.packets()) == 10 + 2
    finally:
        gc.close()


def test_the_shipped_rules_are_2013s():
    p = load_gamecontroller_params()
    assert (p.half_s, p.half_time_s, p.ready_s, p.penalty_s, p.timeout_s, p.players_per_team) == \
        (600, 600, 45, 30, 300, 5)
    assert p.packet_period_s == 0.5


# ---------------------------------------------------------------- in a real world


@pytest.fixture(scope="module")
def world():
    from sim.world import World

    with World("default") as w:
        yield w


def test_a_penalised_robot_leaves_the_field_beside_its_half_and_comes_back_on_its_sideline(world, wire):
    world.reset()
    gc = BuiltinGameController(teams={"blue": 25, "red": 26}, send=wire.send, world=world, return_port=0)
    try:
        half_length, half_width = world.field.field.length_m / 2, world.field.field.width_m / 2
        for s in ("ready", "set", "playing"):
            gc.set_state(s)
        world.move_ball(1.0, 1.5)
        gc.penalise("blue3", 2)  # blue3 starts at (-2.0, -0.75): the -y sideline is nearer
        x, y, yaw = world.torso_pose("blue3")
        assert x == pytest.approx(-1.8, abs=0.02) and y < -half_width - 0.3  # off the field, in blue's half
        assert abs(y) < half_width + world.field.field.border_m  # ... on the carpet's border strip
        assert math.degrees(yaw) == pytest.approx(90.0, abs=1.0)  # facing the field
        gc.penalise("red2", 4)  # red2 starts at (1.75, 0): +y side, red's half
        rx, ry, _ = world.torso_pose("red2")
        assert rx == pytest.approx(1.2, abs=0.02) and ry > half_width + 0.3
        gc.unpenalise("blue3")
        x, y, yaw = world.torso_pose("blue3")
        mark_x = half_length - world.field.field.penalty_mark_distance_m
        assert x == pytest.approx(DEFENDS["blue"] * mark_x, abs=0.02)  # at its own penalty mark's x
        assert y == pytest.approx(-half_width, abs=0.02)  # the ball is at +y: the far side
        assert math.degrees(yaw) == pytest.approx(90.0, abs=1.0)
        assert world.torso_upright("blue3") > 0.99
        # a second robot coming back to the same spot is moved along the sideline
        gc.penalise("blue4", 2)
        gc.unpenalise("blue4")
        x4, y4, _ = world.torso_pose("blue4")
        assert y4 == pytest.approx(-half_width, abs=0.02) and abs(x4 - x) == pytest.approx(0.5, abs=0.02)
        world.step(50)  # they stand where they were put
        assert world.torso_upright("blue3") > 0.95 and world.torso_upright("blue4") > 0.95
    finally:
        gc.close()
