"""GameController packets against fixtures built field by field from the published C structures.

The fixtures are ctypes mirrors of `RoboCupGameControlData.h` (v7: RoboCup-SPL/GameController
2013; v18: GameController3 game_controller_msgs/headers) and the return structs, with the C types
and field order of the headers, natural alignment (no pragma pack, as the headers). Their offsets
are checked against the byte tables of shared/reference/gamecontroller.md, then every field is set
by name, so the fixture bytes owe nothing to the struct formats of runtime/gamecontroller/packets.py.
"""
import ctypes as C
import random
import struct

import pytest
from hypothesis import given, settings, strategies as st

from runtime.gamecontroller import packets as P

u8, u16, u32, i16, f32 = C.c_uint8, C.c_uint16, C.c_uint32, C.c_int16, C.c_float


# ---- the C structures -------------------------------------------------------------------------------

class RobotInfo7(C.LittleEndianStructure):
    _fields_ = [("penalty", u16), ("secsTillUnpenalised", u16)]


class TeamInfo7(C.LittleEndianStructure):
    _fields_ = [("teamNumber", u8), ("teamColour", u8), ("goalColour", u8), ("score", u8),
                ("players", RobotInfo7 * 11)]


class Control7(C.LittleEndianStructure):
    _fields_ = [("header", C.c_char * 4), ("version", u32), ("playersPerTeam", u8), ("state", u8),
                ("firstHalf", u8), ("kickOffTeam", u8), ("secondaryState", u8), ("dropInTeam", u8),
                ("dropInTime", u16), ("secsRemaining", u32), ("teams", TeamInfo7 * 2)]


class RobotInfo18(C.LittleEndianStructure):
    _fields_ = [("penalty", u8), ("secsTillUnpenalised", u8)]


class TeamInfo18(C.LittleEndianStructure):
    _fields_ = [("teamNumber", u8), ("fieldPlayerColour", u8), ("goalkeeperColour", u8), ("goalkeeper", u8),
                ("score", u8), ("penaltyShot", u8), ("singleShots", u16), ("messageBudget", u16),
                ("players", RobotInfo18 * 20)]


class Control18(C.LittleEndianStructure):
    _fields_ = [("header", C.c_char * 4), ("version", u8), ("packetNumber", u8), ("playersPerTeam", u8),
                ("competitionPhase", u8), ("competitionType", u8), ("gamePhase", u8), ("state", u8),
                ("setPlay", u8), ("firstHalf", u8), ("kickingTeam", u8), ("secsRemaining", i16),
                ("secondaryTime", i16), ("teams", TeamInfo18 * 2)]


class Return1(C.LittleEndianStructure):
    _fields_ = [("header", C.c_char * 4), ("version", u32), ("team", u16), ("player", u16), ("message", u32)]


class Return4(C.LittleEndianStructure):
    _fields_ = [("header", C.c_char * 4), ("version", u8), ("playerNum", u8), ("teamNum", u8), ("fallen", u8),
                ("pose", f32 * 3), ("ballAge", f32), ("ball", f32 * 2)]


# offsets and sizes of gamecontroller.md §2.1, §2.2, §2.4, §3.1, §3.2, §3.3
REFERENCE = {
    Control7: (116, {"header": 0, "version": 4, "playersPerTeam": 8, "state": 9, "firstHalf": 10,
                     "kickOffTeam": 11, "secondaryState": 12, "dropInTeam": 13, "dropInTime": 14,
                     "secsRemaining": 16, "teams": 20}),
    TeamInfo7: (48, {"teamNumber": 0, "teamColour": 1, "goalColour": 2, "score": 3, "players": 4}),
    RobotInfo7: (4, {"penalty": 0, "secsTillUnpenalised": 2}),
    Control18: (118, {"header": 0, "version": 4, "packetNumber": 5, "playersPerTeam": 6, "competitionPhase": 7,
                      "competitionType": 8, "gamePhase": 9, "state": 10, "setPlay": 11, "firstHalf": 12,
                      "kickingTeam": 13, "secsRemaining": 14, "secondaryTime": 16, "teams": 18}),
    TeamInfo18: (50, {"teamNumber": 0, "fieldPlayerColour": 1, "goalkeeperColour": 2, "goalkeeper": 3,
                      "score": 4, "penaltyShot": 5, "singleShots": 6, "messageBudget": 8, "players": 10}),
    RobotInfo18: (2, {"penalty": 0, "secsTillUnpenalised": 1}),
    Return1: (16, {"header": 0, "version": 4, "team": 8, "player": 10, "message": 12}),
    Return4: (32, {"header": 0, "version": 4, "playerNum": 5, "teamNum": 6, "fallen": 7, "pose": 8,
                   "ballAge": 20, "ball": 24}),
}


@pytest.mark.parametrize("struct_type", REFERENCE, ids=lambda t: t.__name__)
def test_the_c_mirrors_have_the_reference_layout(struct_type):
    size, offsets = REFERENCE[struct_type]
    assert C.sizeof(struct_type) == size
    assert {name: getattr(struct_type, name).offset for name in offsets} == offsets


def test_module_sizes():
    assert P.CONTROL_SIZE == {7: 116, 18: 118} and P.RETURN_SIZE == {1: 16, 4: 32}
    assert P.GC_PORT == 3838 and P.RETURN_PORT == {7: 3838, 18: 3939}


# ---- fixtures: a packet with a distinct value in every field ----------------------------------------

def fixture_v7():
    c = Control7()
    c.header, c.version, c.playersPerTeam, c.state, c.firstHalf = b"RGme", 7, 5, 3, 0
    c.kickOffTeam, c.secondaryState, c.dropInTeam, c.dropInTime, c.secsRemaining = 1, 2, 1, 0x1234, 0x00012345
    teams = []
    for i in range(2):
        t = c.teams[i]
        t.teamNumber, t.teamColour, t.goalColour, t.score = 25 + i, i, 1 - i, 3 + 4 * i
        players = []
        for k in range(11):
            pen, secs = (k + 1 + 20 * i, 300 + 7 * k + 100 * i) if not (i == 1 and k >= 8) else (0, 0)
            t.players[k].penalty, t.players[k].secsTillUnpenalised = pen, secs
            players.append(P.RobotInfo(pen, secs))
        teams.append(P.TeamInfo(25 + i, colour=i, goal_colour=1 - i, score=3 + 4 * i, players=players))
    data = P.GameControlData(version=7, players_per_team=5, state=3, first_half=0, kicking_team=1, game_phase=2,
                             drop_in_team=1, drop_in_time=0x1234, secs_remaining=0x00012345, teams=tuple(teams))
    return bytes(c), data


def fixture_v18():
    c = Control18()
    c.header, c.version, c.packetNumber, c.playersPerTeam = b"RGme", 18, 201, 7
    c.competitionPhase, c.competitionType, c.gamePhase, c.state, c.setPlay = 1, 1, 3, 5, 4
    c.firstHalf, c.kickingTeam, c.secsRemaining, c.secondaryTime = 1, 26, -42, 0x1234
    teams = []
    for i in range(2):
        t = c.teams[i]
        t.teamNumber, t.fieldPlayerColour, t.goalkeeperColour, t.goalkeeper = 25 + i, 2 + i, 5 + i, 1 + i
        t.score, t.penaltyShot, t.singleShots, t.messageBudget = 9 + i, 1 + i, 0xA5C3 + i, 1200 + i
        players = []
        for k in range(20):
            pen, secs = (k % 16 + i, 10 * k + 3 * i)
            t.players[k].penalty, t.players[k].secsTillUnpenalised = pen, secs
            players.append(P.RobotInfo(pen, secs))
        teams.append(P.TeamInfo(25 + i, colour=2 + i, goalkeeper_colour=5 + i, goalkeeper=1 + i, score=9 + i,
                                penalty_shot=1 + i, single_shots=0xA5C3 + i, message_budget=1200 + i,
                                players=players))
    data = P.GameControlData(version=18, packet_number=201, players_per_team=7, competition_phase=1,
                             competition_type=1, game_phase=3, state=5, set_play=4, first_half=1, kicking_team=26,
                             secs_remaining=-42, secondary_time=0x1234, teams=tuple(teams))
    return bytes(c), data


def _without_other_version_fields(d: P.GameControlData) -> P.GameControlData:
    """Parsing fills the fields the version does not have with their defaults: compare on those."""
    if d.version == 18:
        d.drop_in_team, d.drop_in_time = 0, 0xFFFF
        for t in d.teams:
            t.goal_colour = P.TeamInfo(0).goal_colour
    else:
        d.packet_number = d.competition_phase = d.competition_type = d.set_play = d.secondary_time = 0
        for t in d.teams:
            t.goalkeeper_colour, t.goalkeeper, t.penalty_shot, t.single_shots, t.message_budget = 0, 1, 0, 0, 0
    return d


@pytest.mark.parametrize("make", [fixture_v7, fixture_v18], ids=["v7", "v18"])
def test_control_bytes_equal_the_c_structure(make):
    raw, data = make()
    assert len(raw) == P.CONTROL_SIZE[data.version]
    assert P.build_control(data) == raw
    assert P.parse_control(raw) == _without_other_version_fields(data)


def test_v18_fixture_spot_bytes():
    """A few bytes read straight from the table, so a wrong mirror cannot hide behind itself."""
    raw, _ = fixture_v18()
    assert raw[:4] == b"RGme" and raw[4] == 18 and raw[5] == 201 and raw[10] == 5 and raw[13] == 26
    assert int.from_bytes(raw[14:16], "little", signed=True) == -42
    assert raw[18] == 25 and raw[68] == 26                                  # teamNumber of each team
    assert int.from_bytes(raw[68 + 8:68 + 10], "little") == 1201            # teams[1].messageBudget
    assert raw[68 + 10 + 2 * 19 + 1] == 190 + 3                             # teams[1].players[19].secs


def test_v7_fixture_spot_bytes():
    raw, _ = fixture_v7()
    assert raw[:8] == b"RGme\x07\x00\x00\x00" and raw[9] == 3 and raw[11] == 1
    assert int.from_bytes(raw[16:20], "little") == 0x00012345
    assert raw[20] == 25 and raw[68] == 26
    assert int.from_bytes(raw[20 + 4 + 4 * 2 + 2:20 + 4 + 4 * 2 + 4], "little") == 300 + 14  # teams[0].players[2].secs


def test_return_v1_bytes_equal_the_c_structure():
    c = Return1()
    c.header, c.version, c.team, c.player, c.message = b"RGrt", 1, 25, 3, P.RETURN_MANUAL_UNPENALISE
    data = P.ReturnData(version=1, team=25, player=3, message=1)
    assert bytes(c) == P.build_return(data)
    assert P.parse_return(bytes(c)) == data


def test_return_v4_bytes_equal_the_c_structure():
    c = Return4()
    c.header, c.version, c.playerNum, c.teamNum, c.fallen = b"RGrt", 4, 4, 26, 1
    c.pose[0], c.pose[1], c.pose[2] = -1500.5, 250.25, -1.5
    c.ballAge, c.ball[0], c.ball[1] = 2.75, 812.0, -33.5   # exactly representable as float32
    data = P.ReturnData(version=4, team=26, player=4, fallen=1, pose=(-1500.5, 250.25, -1.5), ball_age=2.75,
                        ball=(812.0, -33.5))
    assert bytes(c) == P.build_return(data)
    back = P.parse_return(bytes(c))
    assert back == data


# ---- round trips -----------------------------------------------------------------------------------

robot7 = st.builds(P.RobotInfo, st.integers(0, 0xFFFF), st.integers(0, 0xFFFF))
robot18 = st.builds(P.RobotInfo, st.integers(0, 255), st.integers(0, 255))
b = st.integers(0, 255)


def team7(quirk):
    players = st.lists(robot7, min_size=11, max_size=11)
    if quirk:  # teams[1] slots 8..10 read back as none (the 2013 Java GC's extra bytes)
        players = players.map(lambda ps: ps[:8] + [P.RobotInfo() for _ in range(3)])
    return st.builds(P.TeamInfo, b, colour=b, goal_colour=b, score=b, players=players)


team18 = st.builds(P.TeamInfo, b, colour=b, goalkeeper_colour=b, goalkeeper=b, score=b, penalty_shot=b,
                   single_shots=st.integers(0, 0xFFFF), message_budget=st.integers(0, 0xFFFF),
                   players=st.lists(robot18, min_size=20, max_size=20))
control7 = st.builds(P.GameControlData, version=st.just(7), players_per_team=b, game_phase=b, state=b,
                     first_half=b, kicking_team=b, drop_in_team=b, drop_in_time=st.integers(0, 0xFFFF),
                     secs_remaining=st.integers(0, 0xFFFFFFFF), teams=st.tuples(team7(False), team7(True)))
control18 = st.builds(P.GameControlData, version=st.just(18), packet_number=b, players_per_team=b,
                      competition_phase=b, competition_type=b, game_phase=b, state=b, set_play=b, first_half=b,
                      kicking_team=b, secs_remaining=st.integers(-0x8000, 0x7FFF),
                      secondary_time=st.integers(-0x8000, 0x7FFF), teams=st.tuples(team18, team18))


@settings(max_examples=150, deadline=None)
@given(st.one_of(control7, control18))
def test_control_round_trip(data):
    raw = P.build_control(data)
    assert len(raw) == P.CONTROL_SIZE[data.version]
    assert P.parse_control(raw) == data
    assert P.build_control(P.parse_control(raw)) == raw


f32s = st.floats(width=32, allow_nan=False, allow_infinity=False)


@settings(max_examples=100, deadline=None)
@given(st.one_of(
    st.builds(P.ReturnData, version=st.just(1), team=st.integers(0, 0xFFFF), player=st.integers(0, 0xFFFF),
              message=st.integers(0, 0xFFFFFFFF)),
    st.builds(P.ReturnData, version=st.just(4), team=b, player=b, fallen=b, pose=st.tuples(f32s, f32s, f32s),
              ball_age=f32s, ball=st.tuples(f32s, f32s))))
def test_return_round_trip(r):
    raw = P.build_return(r)
    assert len(raw) == P.RETURN_SIZE[r.version]
    assert P.parse_return(raw) == r


# ---- the 2013 Java GameController's tail bytes --------------------------------------------------------

def test_a_strict_v7_parser_ignores_the_java_gc_tail_bytes():
    raw, data = fixture_v7()
    java = bytearray(raw)
    java[107:116] = bytes([1, 2, 3, 0xFF, 0x0F, 0xF0, 0x0F, 0x2C, 0x01])  # timeout, shots, masks, subTime
    parsed = P.parse_control(bytes(java))
    assert parsed == data   # nothing the tail bytes touch shows up; teams[1].players[8..10] are none
    assert all(p == P.RobotInfo() for p in parsed.teams[1].players[8:])
    assert parsed.teams[1].players[7] == data.teams[1].players[7]


# ---- rejection ---------------------------------------------------------------------------------------

def _reason(raw, parse=P.parse_control):
    with pytest.raises(P.PacketError) as info:
        parse(raw)
    assert str(info.value).startswith(info.value.reason + ": ") and info.value.detail
    return info.value.reason, info.value.detail


@pytest.mark.parametrize("make", [fixture_v7, fixture_v18], ids=["v7", "v18"])
def test_wrong_size_is_refused(make):
    raw, data = make()
    for n in (0, 1, 3, 4, 5, 7, 8, 20, len(raw) - 1):
        assert _reason(raw[:n])[0] == "size", n
    reason, detail = _reason(raw + b"\0")
    assert reason == "size" and f"{len(raw) + 1} bytes" in detail and f"v{data.version}" in detail
    # a v18 length with a v7 version field and the other way round
    assert _reason(fixture_v7()[0] + b"\0\0")[0] == "size"
    assert _reason(fixture_v18()[0][:116])[0] == "size"


def test_wrong_header_is_refused():
    raw, _ = fixture_v18()
    for header in (b"RGmf", b"rgme", b"RGrt", b"\0\0\0\0"):
        reason, detail = _reason(header + raw[4:])
        assert reason == "header" and repr(header) in detail
    reason, detail = _reason(b"RGTD" + raw[4:])
    assert reason == "header" and "monitor" in detail


def test_wrong_version_is_refused():
    raw18, _ = fixture_v18()
    for version in (0, 1, 8, 9, 12, 15, 17, 19, 255):
        raw = bytearray(raw18)
        raw[4] = version
        reason, detail = _reason(bytes(raw))
        assert reason == "version" and str(version) in detail, (version, detail)
    raw7 = bytearray(fixture_v7()[0])
    raw7[5] = 1  # uint32 0x107: not 7
    reason, detail = _reason(bytes(raw7))
    assert reason == "version" and "0x107" in detail


def test_return_packets_are_checked():
    good = P.build_return(P.ReturnData(4, team=25, player=2))
    assert _reason(good[:31], P.parse_return)[0] == "size"
    assert _reason(b"RGme" + good[4:], P.parse_return)[0] == "header"
    bad = bytearray(good)
    bad[4] = 3
    assert _reason(bytes(bad), P.parse_return)[0] == "version"
    assert _reason(P.build_return(P.ReturnData(1)) + b"\0", P.parse_return)[0] == "size"


def test_parse_never_raises_anything_but_packet_error():
    rng = random.Random(15)
    raw18, raw7 = fixture_v18()[0], fixture_v7()[0]
    parsed = 0
    for _ in range(3000):
        kind = rng.randrange(3)
        if kind == 0:
            raw = bytes(rng.randrange(256) for _ in range(rng.randrange(200)))
        else:
            base = bytearray(raw18 if kind == 1 else raw7)
            for _ in range(rng.randrange(4)):
                base[rng.randrange(len(base))] = rng.randrange(256)
            raw = bytes(base if rng.random() < 0.5 else base[:rng.randrange(len(base) + 3)])
        for parse in (P.parse_control, P.parse_return):
            try:
                parse(raw)
            except P.PacketError as err:
                assert err.reason in ("size", "header", "version")
        # the receiver's cheap filter agrees with the full parser on every input
        try:
            d = P.parse_control(raw)
        except P.PacketError as err:
            with pytest.raises(P.PacketError) as info:
                P.peek_control(raw)
            assert (info.value.reason, info.value.detail) == (err.reason, err.detail)
        else:
            parsed += 1
            assert P.peek_control(raw) == (d.version, (d.teams[0].team_number, d.teams[1].team_number), d.state)
    assert parsed > 50   # the comparison saw valid packets too


# ---- building refuses what does not fit ----------------------------------------------------------------

def test_build_names_the_field_that_does_not_fit():
    d = P.GameControlData.default(18)
    d.teams[1].players[3].secs_till_unpenalised = 300
    with pytest.raises(ValueError, match=r"teams\[1\]\.players\[3\]\.secs_till_unpenalised = 300 .*uint8"):
        P.build_control(d)
    d = P.GameControlData.default(18, secs_remaining=40000)
    with pytest.raises(ValueError, match="secs_remaining = 40000 does not fit int16"):
        P.build_control(d)
    with pytest.raises(ValueError, match="7 or 18"):
        P.build_control(P.GameControlData(version=12))
    d = P.GameControlData.default(7)
    d.teams[0].players.append(P.RobotInfo())
    with pytest.raises(ValueError, match="12 entries, at most 11"):
        P.build_control(d)
    with pytest.raises(ValueError, match="1 or 4"):
        P.build_return(P.ReturnData(version=2))


def test_default_packets_pad_players_and_know_kicking_team():
    d7, d18 = P.GameControlData.default(7), P.GameControlData.default(18, (3, 4))
    assert len(d7.teams[0].players) == 11 and len(d18.teams[1].players) == 20
    assert d7.kicking_team == P.TEAM_BLUE and d18.kicking_team == 3
    assert d18.team_index(4) == 1 and d18.team_index(5) is None
    short = P.GameControlData(version=18, teams=(P.TeamInfo(1), P.TeamInfo(2)))   # no players: padded
    assert P.parse_control(P.build_control(short)).teams[0].players == [P.RobotInfo()] * 20


def test_struct_float_field_order_matches_the_reference():
    """The v4 pose floats in the order x, y, theta at offsets 8, 12, 16 (spot check without ctypes)."""
    raw = P.build_return(P.ReturnData(4, team=1, player=1, pose=(1.0, 2.0, 3.0), ball_age=4.0, ball=(5.0, 6.0)))
    assert [struct.unpack_from("<f", raw, off)[0] for off in range(8, 32, 4)] == [1, 2, 3, 4, 5, 6]
