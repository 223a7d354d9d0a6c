"""RoboCup SPL GameController packets from and to raw bytes: control data version 7 (2013, 116 bytes)
and 18 (GameController 3, 118 bytes), return data version 1 (2013, 16 bytes) and 4 (32 bytes).

Byte tables: shared/reference/gamecontroller.md §2 (v7), §3 (v18). Everything is little-endian
and has no padding, so one `struct` format per packet describes it.

    raw = build_control(GameControlData.default(18, (25, 26)))
    data = parse_control(raw)           # PacketError(reason="size" | "header" | "version")
    ret = parse_return(build_return(ReturnData(version=4, team=25, player=2)))

One data model for both versions (`GameControlData`); fields a version does not have are ignored
when building and left at their defaults when parsing (the contract in BEHAVIOUR.md says which).
Two fields change meaning between the versions:
  kicking_team  v7: kickOffTeam, a team COLOUR (0 blue, 1 red, 2 drop ball);
                v18: kickingTeam, a team NUMBER (255 none)
  game_phase    v7: secondaryState (0 normal, 1 penalty shoot-out, 2 overtime);
                v18: gamePhase (the same, plus 3 timeout)

The 2013 Java GameController's quirk: it wrote a timeout flag, penalty-shot counts and masks and
a "subTime" into the last 9 bytes of its v7 packet (offsets 107-115), on top of the unused player
slots 8-10 of the second team (reference §2.4). A strict v7 parser must not read them as penalties,
so `parse_control` reports teams[1].players[8:11] as RobotInfo() (no penalty, 0 s), whatever the
bytes are. `build_control` writes the slots as given (a C GameController would), which are zeros
for any 2013 game: SPL 2013 teams have 5 players.

Parsing is strict and never guesses: the header must be b"RGme" (b"RGTD" true-data packets are
for monitors, not robots), the version 7 (as a uint32) or 18 (as a uint8), and the length exactly
that version's size. Values are not range-checked when parsing (a state of 9 is passed on; the
receiver decides); building refuses values that do not fit their field, naming the field.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

# ---- transport --------------------------------------------------------------------------------------

GC_PORT = 3838                       # control packets (broadcast by the GameController, 2 Hz)
RETURN_PORT = {7: 3838, 18: 3939}    # where a robot sends its return packets, by control version
RETURN_VERSION = {7: 1, 18: 4}       # the return-packet version that goes with a control version
CONTROL_VERSION = {1: 7, 4: 18}
HEADER = b"RGme"
RETURN_HEADER = b"RGrt"
TRUE_DATA_HEADER = b"RGTD"           # GameController 3 monitors' "true data" packets (not for robots)
VERSIONS = (7, 18)
RETURN_VERSIONS = (1, 4)

# ---- states (both versions; STANDBY only in v17+) ------------------------------------------------------

STATE_INITIAL, STATE_READY, STATE_SET, STATE_PLAYING, STATE_FINISHED, STATE_STANDBY = 0, 1, 2, 3, 4, 5
STATE_NAMES = {0: "initial", 1: "ready", 2: "set", 3: "playing", 4: "finished", 5: "standby"}

# ---- game phases (v7 secondaryState; v18 gamePhase) ----------------------------------------------------

GAME_PHASE_NORMAL, GAME_PHASE_PENALTYSHOOT, GAME_PHASE_OVERTIME, GAME_PHASE_TIMEOUT = 0, 1, 2, 3
STATE2_NORMAL, STATE2_PENALTYSHOOT, STATE2_OVERTIME = 0, 1, 2   # the 2013 names
GAME_PHASE_NAMES = {0: "normal", 1: "penalty shoot-out", 2: "overtime", 3: "timeout"}

# ---- set plays (v18 only) ------------------------------------------------------------------------------

SET_PLAY_NONE, SET_PLAY_GOAL_KICK, SET_PLAY_PUSHING_FREE_KICK = 0, 1, 2
SET_PLAY_CORNER_KICK, SET_PLAY_KICK_IN, SET_PLAY_PENALTY_KICK = 3, 4, 5
SET_PLAY_NAMES = {0: "none", 1: "goal kick", 2: "pushing free kick", 3: "corner kick", 4: "kick-in",
                  5: "penalty kick"}

# ---- competition (v18 only) ----------------------------------------------------------------------------

COMPETITION_PHASE_ROUNDROBIN, COMPETITION_PHASE_PLAYOFF = 0, 1
COMPETITION_TYPE_NORMAL, COMPETITION_TYPE_MOST_PASSES = 0, 1

# ---- colours and kicking team --------------------------------------------------------------------------

TEAM_BLUE, TEAM_RED = 0, 1          # v7 teamColour (blue = cyan, red = magenta); v18 colour codes 0, 1
DROPBALL = 2                        # v7 kickOffTeam: drop ball
GOAL_BLUE, GOAL_YELLOW = 0, 1       # v7 goalColour
KICKING_TEAM_NONE = 255             # v18 kickingTeam: nobody
COLOURS = {0: "blue", 1: "red", 2: "yellow", 3: "black", 4: "white", 5: "green", 6: "orange",
           7: "purple", 8: "brown", 9: "gray"}   # v18 fieldPlayerColour / goalkeeperColour

# ---- penalties -----------------------------------------------------------------------------------------

PENALTY_NONE = 0
PENALTY_SUBSTITUTE = 14
PENALTY_MANUAL = 15
# 2013 (v7)
PENALTY_2013_BALL_HOLDING = 1
PENALTY_2013_PLAYER_PUSHING = 2
PENALTY_2013_OBSTRUCTION = 3
PENALTY_2013_INACTIVE_PLAYER = 4
PENALTY_2013_ILLEGAL_DEFENDER = 5
PENALTY_2013_LEAVING_THE_FIELD = 6
PENALTY_2013_PLAYING_WITH_HANDS = 7
PENALTY_2013_REQUEST_FOR_PICKUP = 8
PENALTIES_2013 = {0: "none", 1: "ball holding", 2: "player pushing", 3: "obstruction", 4: "inactive player",
                  5: "illegal defender", 6: "leaving the field", 7: "playing with hands",
                  8: "request for pick-up", 14: "substitute", 15: "manual"}
# current (v18)
PENALTY_ILLEGAL_BALL_CONTACT = 1
PENALTY_PLAYER_PUSHING = 2
PENALTY_ILLEGAL_MOTION_IN_SET = 3
PENALTY_INACTIVE_PLAYER = 4
PENALTY_ILLEGAL_POSITION = 5
PENALTY_LEAVING_THE_FIELD = 6
PENALTY_REQUEST_FOR_PICKUP = 7
PENALTY_LOCAL_GAME_STUCK = 8
PENALTY_ILLEGAL_POSITION_IN_SET = 9
PENALTY_PLAYER_STANCE = 10
PENALTY_ILLEGAL_MOTION_IN_STANDBY = 11
PENALTIES_CURRENT = {0: "none", 1: "illegal ball contact", 2: "player pushing", 3: "illegal motion in set",
                     4: "inactive player", 5: "illegal position", 6: "leaving the field",
                     7: "request for pick-up", 8: "local game stuck", 9: "illegal position in set",
                     10: "player stance", 11: "illegal motion in standby", 14: "substitute", 15: "manual"}
PENALTIES = {7: PENALTIES_2013, 18: PENALTIES_CURRENT}

# ---- return messages (v1) ------------------------------------------------------------------------------

RETURN_MANUAL_PENALISE, RETURN_MANUAL_UNPENALISE, RETURN_ALIVE = 0, 1, 2
RETURN_MESSAGES = {0: "manual penalise", 1: "manual unpenalise", 2: "alive"}

# ---- layouts -------------------------------------------------------------------------------------------

MAX_NUM_PLAYERS = {7: 11, 18: 20}
CONTROL_SIZE = {7: 116, 18: 118}
RETURN_SIZE = {1: 16, 4: 32}

_V7_HEAD = "4sI6BHI"        # 20 bytes
_V7_TEAM = "4B22H"          # 48 bytes: 4 bytes, then 11 x (penalty, secsTillUnpenalised) uint16
_V18_HEAD = "4s10B2h"       # 18 bytes
_V18_TEAM = "6B2H40B"       # 50 bytes: 6 bytes, 2 uint16, then 20 x (penalty, secs) uint8
_V7 = struct.Struct("<" + _V7_HEAD + _V7_TEAM * 2)
_V18 = struct.Struct("<" + _V18_HEAD + _V18_TEAM * 2)
_R1 = struct.Struct("<4sIHHI")
_R4 = struct.Struct("<4s4B6f")
assert (_V7.size, _V18.size, _R1.size, _R4.size) == (116, 118, 16, 32)

# the v7 player slots the 2013 Java GameController overwrote (teams[1], players 8..10; bytes 107-115)
V7_QUIRK_TEAM, V7_QUIRK_PLAYERS = 1, range(8, 11)


class PacketError(ValueError):
    """A datagram that is not a packet this parser speaks. `reason` is "size", "header" or
    "version"; `detail` says what was found and what was expected."""

    REASONS = ("size", "header", "version")

    def __init__(self, reason: str, detail: str):
        assert reason in self.REASONS, reason
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


@dataclass
class RobotInfo:
    penalty: int = PENALTY_NONE
    secs_till_unpenalised: int = 0


@dataclass
class TeamInfo:
    team_number: int
    colour: int = TEAM_BLUE                   # v7 teamColour (0 blue, 1 red) / v18 fieldPlayerColour
    goal_colour: int = GOAL_YELLOW            # v7 only (0 blue, 1 yellow)
    goalkeeper_colour: int = 0                # v18 only
    goalkeeper: int = 1                       # v18 only: the goalkeeper's player number
    score: int = 0
    penalty_shot: int = 0                     # v18 only
    single_shots: int = 0                     # v18 only
    message_budget: int = 0                   # v18 only
    players: list[RobotInfo] = field(default_factory=list)  # 11 (v7) / 20 (v18); building pads with RobotInfo()


@dataclass
class GameControlData:
    version: int = 18
    packet_number: int = 0                    # v18 only
    players_per_team: int = 5
    competition_phase: int = COMPETITION_PHASE_ROUNDROBIN   # v18 only
    competition_type: int = COMPETITION_TYPE_NORMAL         # v18 only
    game_phase: int = GAME_PHASE_NORMAL       # v7 secondaryState; v18 gamePhase
    state: int = STATE_INITIAL
    set_play: int = SET_PLAY_NONE             # v18 only
    first_half: int = 1
    kicking_team: int = 0                     # v7 kickOffTeam colour (2 drop ball); v18 team number (255 none)
    drop_in_team: int = 0                     # v7 only
    drop_in_time: int = 0xFFFF                # v7 only: s since the last drop-in, 0xFFFF before the first
    secs_remaining: int = 600
    secondary_time: int = 0                   # v18 only
    teams: tuple[TeamInfo, TeamInfo] = field(default_factory=lambda: (TeamInfo(0), TeamInfo(0)))

    @classmethod
    def default(cls, version: int = 18, team_numbers: tuple[int, int] = (25, 26), **values) -> GameControlData:
        """A packet in initial with both teams' full player lists (team 0 blue, team 1 red);
        v7 kicks off with blue, v18 with team 0's number."""
        _check_version(version)
        n = MAX_NUM_PLAYERS[version]
        teams = tuple(TeamInfo(num, colour=c, players=[RobotInfo() for _ in range(n)])
                      for c, num in enumerate(team_numbers))
        if version == 7:
            teams[0].goal_colour = GOAL_BLUE  # 2013: each team has its goal colour; v18 has none
        values.setdefault("kicking_team", TEAM_BLUE if version == 7 else team_numbers[0])
        return cls(version=version, teams=teams, **values)

    def team_index(self, team_number: int) -> int | None:
        """0 or 1: where our team is in `teams`; None when the packet is not for us."""
        for i, t in enumerate(self.teams):
            if t.team_number == team_number:
                return i
        return None


@dataclass
class ReturnData:
    version: int = 4
    team: int = 0
    player: int = 1
    message: int = RETURN_ALIVE               # v1 only: 0 manual penalise, 1 manual unpenalise, 2 alive
    fallen: int = 0                           # v4 only: 1 fallen, 0 able to play
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)   # v4: mm, mm, rad (+x towards the attacked goal)
    ball_age: float = -1.0                    # v4: s since the ball was seen, -1 never
    ball: tuple[float, float] = (0.0, 0.0)    # v4: mm relative to the robot


# ---- building ------------------------------------------------------------------------------------------

_RANGES = {"B": (0, 0xFF, "uint8"), "H": (0, 0xFFFF, "uint16"), "I": (0, 0xFFFFFFFF, "uint32"),
           "h": (-0x8000, 0x7FFF, "int16")}


def _check_version(version: int) -> None:
    if version not in VERSIONS:
        raise ValueError(f"GameControlData.version must be 7 or 18, got {version!r}")


class _Fields:
    """Collects (name, struct code, value) so a value that does not fit names its field."""

    def __init__(self, what: str):
        self.what = what
        self.codes: list[str] = []
        self.values: list = []

    def add(self, name: str, code: str, value) -> None:
        if code in _RANGES:
            lo, hi, tname = _RANGES[code]
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ValueError(f"{self.what} {name} = {value!r} does not fit {tname} ({lo}..{hi})")
        self.codes.append(code)
        self.values.append(value)

    def pack(self) -> bytes:
        return struct.pack("<" + "".join(self.codes), *self.values)


def _players(team: TeamInfo, version: int, where: str) -> list[RobotInfo]:
    n = MAX_NUM_PLAYERS[version]
    if len(team.players) > n:
        raise ValueError(f"v{version} {where}.players has {len(team.players)} entries, at most {n}")
    return list(team.players) + [RobotInfo() for _ in range(n - len(team.players))]


def build_control(data: GameControlData) -> bytes:
    """The packet's bytes, in data.version's layout (7 -> 116 bytes, 18 -> 118 bytes)."""
    v = data.version
    _check_version(v)
    if len(data.teams) != 2:
        raise ValueError(f"GameControlData.teams must hold 2 teams, got {len(data.teams)}")
    f = _Fields(f"v{v}")
    f.add("header", "4s", HEADER)
    if v == 7:
        f.add("version", "I", 7)
        for name in ("players_per_team", "state", "first_half", "kicking_team", "game_phase", "drop_in_team"):
            f.add(name, "B", getattr(data, name))
        f.add("drop_in_time", "H", data.drop_in_time)
        f.add("secs_remaining", "I", data.secs_remaining)
        for i, team in enumerate(data.teams):
            w = f"teams[{i}]"
            for name in ("team_number", "colour", "goal_colour", "score"):
                f.add(f"{w}.{name}", "B", getattr(team, name))
            for k, p in enumerate(_players(team, 7, w)):
                f.add(f"{w}.players[{k}].penalty", "H", p.penalty)
                f.add(f"{w}.players[{k}].secs_till_unpenalised", "H", p.secs_till_unpenalised)
    else:
        f.add("version", "B", 18)
        for name in ("packet_number", "players_per_team", "competition_phase", "competition_type",
                     "game_phase", "state", "set_play", "first_half", "kicking_team"):
            f.add(name, "B", getattr(data, name))
        f.add("secs_remaining", "h", data.secs_remaining)
        f.add("secondary_time", "h", data.secondary_time)
        for i, team in enumerate(data.teams):
            w = f"teams[{i}]"
            for name in ("team_number", "colour", "goalkeeper_colour", "goalkeeper", "score", "penalty_shot"):
                f.add(f"{w}.{name}", "B", getattr(team, name))
            f.add(f"{w}.single_shots", "H", team.single_shots)
            f.add(f"{w}.message_budget", "H", team.message_budget)
            for k, p in enumerate(_players(team, 18, w)):
                f.add(f"{w}.players[{k}].penalty", "B", p.penalty)
                f.add(f"{w}.players[{k}].secs_till_unpenalised", "B", p.secs_till_unpenalised)
    return f.pack()


def build_return(r: ReturnData) -> bytes:
    """Return packet v1 (16 bytes) or v4 (32 bytes), by r.version."""
    f = _Fields(f"return v{r.version}")
    f.add("header", "4s", RETURN_HEADER)
    if r.version == 1:
        f.add("version", "I", 1)
        f.add("team", "H", r.team)
        f.add("player", "H", r.player)
        f.add("message", "I", r.message)
    elif r.version == 4:
        f.add("version", "B", 4)
        f.add("player", "B", r.player)
        f.add("team", "B", r.team)
        f.add("fallen", "B", r.fallen)
        for name, n in (("pose", 3), ("ball", 2)):
            vals = tuple(getattr(r, name))
            if len(vals) != n:
                raise ValueError(f"return v4 {name} needs {n} numbers, got {len(vals)}")
        for x in (*r.pose, r.ball_age, *r.ball):
            f.add("float", "f", float(x))
    else:
        raise ValueError(f"ReturnData.version must be 1 or 4, got {r.version!r}")
    return f.pack()


# ---- parsing -------------------------------------------------------------------------------------------

def _head(raw: bytes, header: bytes, what: str) -> None:
    if len(raw) < 4:
        raise PacketError("size", f"{len(raw)} bytes: too short for a {what} header")
    if raw[:4] != header:
        note = " (a true-data packet for monitors, not for robots)" if raw[:4] == TRUE_DATA_HEADER else ""
        raise PacketError("header", f"header {bytes(raw[:4])!r}{note}, expected {header!r}")


def control_version(raw: bytes) -> int:
    """7 or 18 for a packet with the RGme header whose version field says so; PacketError otherwise
    (the size is not checked here)."""
    _head(raw, HEADER, "GameController")
    if len(raw) < 5:
        raise PacketError("size", f"{len(raw)} bytes: too short for a version field")
    if raw[4] == 18:
        return 18
    if raw[4] == 7:
        if len(raw) < 8:
            raise PacketError("size", f"{len(raw)} bytes: too short for the v7 uint32 version field")
        if raw[5:8] == b"\0\0\0":
            return 7
        found = int.from_bytes(raw[4:8], "little")
        raise PacketError("version", f"version field (uint32) is {found:#x}, expected 7 or 18")
    found = raw[4] if len(raw) < 8 or raw[5:8] != b"\0\0\0" else int.from_bytes(raw[4:8], "little")
    raise PacketError("version", f"protocol version {found}, this receiver speaks 7 (2013) and 18")


# where peek_control finds the two team numbers and the state (reference §2.1/§2.2, §3.1/§3.2)
TEAM_NUMBER_OFFSETS = {7: (20, 68), 18: (18, 68)}
STATE_OFFSET = {7: 9, 18: 10}


def _sized_version(raw: bytes) -> int:
    v = control_version(raw)
    if len(raw) != CONTROL_SIZE[v]:
        raise PacketError("size", f"{len(raw)} bytes, a v{v} packet is {CONTROL_SIZE[v]} bytes")
    return v


def peek_control(raw: bytes) -> tuple[int, tuple[int, int], int]:
    """(version, (teams[0] number, teams[1] number), state) of a control packet, checked exactly as
    parse_control checks it but without decoding the rest (~1 us instead of ~100 us): the receiver
    filters every datagram with it and decodes only the newest one that is for its team."""
    v = _sized_version(raw)
    a, b = TEAM_NUMBER_OFFSETS[v]
    return v, (raw[a], raw[b]), raw[STATE_OFFSET[v]]


def parse_control(raw: bytes) -> GameControlData:
    """A control packet from its bytes; PacketError("size" | "header" | "version", detail) if it is
    not a v7 or v18 packet of the exact size."""
    raw = bytes(raw)
    v = _sized_version(raw)
    if v == 7:
        vals = _V7.unpack(raw)
        (_, _, ppt, state, first_half, kick_off, secondary, drop_team, drop_time, secs) = vals[:10]
        teams = []
        for i in range(2):
            t = vals[10 + 26 * i: 36 + 26 * i]
            players = [RobotInfo(t[4 + 2 * k], t[5 + 2 * k]) for k in range(11)]
            if i == V7_QUIRK_TEAM:
                for k in V7_QUIRK_PLAYERS:  # the 2013 Java GC's extra data, not penalties
                    players[k] = RobotInfo()
            teams.append(TeamInfo(t[0], colour=t[1], goal_colour=t[2], score=t[3], players=players))
        return GameControlData(version=7, players_per_team=ppt, state=state, first_half=first_half,
                               kicking_team=kick_off, game_phase=secondary, drop_in_team=drop_team,
                               drop_in_time=drop_time, secs_remaining=secs, teams=tuple(teams))
    vals = _V18.unpack(raw)
    (_, _, number, ppt, comp_phase, comp_type, phase, state, set_play, first_half, kicking,
     secs, secondary_time) = vals[:13]
    teams = []
    for i in range(2):
        t = vals[13 + 48 * i: 61 + 48 * i]
        players = [RobotInfo(t[8 + 2 * k], t[9 + 2 * k]) for k in range(20)]
        teams.append(TeamInfo(t[0], colour=t[1], goalkeeper_colour=t[2], goalkeeper=t[3], score=t[4],
                              penalty_shot=t[5], single_shots=t[6], message_budget=t[7], players=players))
    return GameControlData(version=18, packet_number=number, players_per_team=ppt,
                           competition_phase=comp_phase, competition_type=comp_type, game_phase=phase,
                           state=state, set_play=set_play, first_half=first_half, kicking_team=kicking,
                           secs_remaining=secs, secondary_time=secondary_time, teams=tuple(teams))


def parse_return(raw: bytes) -> ReturnData:
    """A return packet (v1 or v4) from its bytes; PacketError as parse_control."""
    raw = bytes(raw)
    _head(raw, RETURN_HEADER, "return")
    if len(raw) < 5:
        raise PacketError("size", f"{len(raw)} bytes: too short for a version field")
    if raw[4] == 4:
        if len(raw) != 32:
            raise PacketError("size", f"{len(raw)} bytes, a v4 return packet is 32 bytes")
        _, _, player, team, fallen, px, py, pa, age, bx, by = _R4.unpack(raw)
        return ReturnData(4, team=team, player=player, fallen=fallen, pose=(px, py, pa), ball_age=age,
                          ball=(bx, by))
    if raw[4] == 1 and raw[5:8] == b"\0\0\0":
        if len(raw) != 16:
            raise PacketError("size", f"{len(raw)} bytes, a v1 return packet is 16 bytes")
        _, _, team, player, message = _R1.unpack(raw)
        return ReturnData(1, team=team, player=player, message=message)
    raise PacketError("version", f"return version byte {raw[4]}, this parser speaks 1 (2013) and 4")
