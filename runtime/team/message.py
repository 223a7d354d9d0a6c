"""Team messages: Touchline's own compact binary layout (46 bytes, well under the league's 128).

    data = pack(TeamMessage(team=25, player=2, ...))       # bytes, little-endian
    msg = unpack(data)                                      # TeamMessageError(kind, reason) if bad

UPenn 2013 sent a serialized Lua table (typically well over 128 bytes, reference upenn-runtime.md
§7.1); today's league allows at most 128 bytes of free format per message on UDP port 10000 +
team number (reference gamecontroller.md, field-and-rules.md §6). This layout carries the 2013/2015
fields team play uses, in fixed point:

| Offset | Type   | Field          | Unit / values                                               |
|-------:|--------|----------------|-------------------------------------------------------------|
|      0 | char[4]| magic          | b"TLtm"                                                     |
|      4 | uint8  | version        | 1                                                           |
|      5 | uint8  | team           | SPL team number 1..254                                      |
|      6 | uint8  | player         | player number 1..5 (1 goalie)                               |
|      7 | uint8  | flags          | bit 0 colour red, 1 fallen, 2 penalised, 3 confused, 4 ball seen (ball fields valid); bits 5-7 zero |
|      8 | uint8  | role           | 0 goalie, 1 attacker, 2 defender, 3 supporter, 4 defender two, 255 none |
|      9 | uint8  | reserved       | 0                                                           |
|     10 | uint16 | sequence       | per sender, +1 per message, wraps                           |
|     12 | uint32 | time           | sender's clock at sending, ms                               |
|     16 | int16  | pose x         | mm, field frame                                             |
|     18 | int16  | pose y         | mm                                                          |
|     20 | int16  | pose a         | 1e-4 rad (-pi..pi)                                          |
|     22 | int16  | ball x         | mm, relative to the robot (x forward)                       |
|     24 | int16  | ball y         | mm, relative to the robot (y left)                          |
|     26 | int16  | ball field x   | mm, field frame (through the sender's pose)                 |
|     28 | int16  | ball field y   | mm                                                          |
|     30 | int16  | ball vx        | mm/s, field frame                                           |
|     32 | int16  | ball vy        | mm/s                                                        |
|     34 | uint16 | ball age       | ms since the sender last saw the ball; 65535 = never / older|
|     36 | uint16 | ETA            | 10 ms units, the sender's own ETA; 65535 = infinite         |
|     38 | int16  | attack bearing | 1e-4 rad, bearing of the attacked goal from the sender      |
|     40 | uint16 | battery        | 0..1 in 1/65535                                             |
|     42 | uint16 | reserved       | 0                                                           |
|     44 | uint16 | checksum       | CRC-16/CCITT (binascii.crc_hqx, start 0xFFFF) of bytes 0..43|

Values outside a field's range are clamped when packing (a pose 40 m off the field still packs);
a non-finite value is an error (TeamMessageError "malformed"), never sent.

Why a datagram is refused (`TeamMessageError.kind`, counted by the team module in
wcm.team.dropped_<kind>): "size" longer than 128 bytes; "malformed" any other size, another magic
or version, a bad checksum, player not 1..5, role not 0..4/255, reserved bits set. The team and
own-number checks need the receiver's identity and happen in runtime/team/team.py ("team", "own").

Reads/writes no tables.
"""
from __future__ import annotations

import binascii
import math
import struct
from dataclasses import dataclass

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

MAGIC = b"TLtm"
VERSION = 1
MAX_BYTES = 128          # the league's limit since 2023 (gamecontroller.md)
TEAM_PORT_BASE = 10000   # team messages go to 10000 + team number
NUM_PLAYERS = 5
NO_ROLE = 255
MAX_ROLE = 4
INFINITE_ETA = 1e6       # wcm.team's "infinite"
NEVER = -1.0             # a ball never seen (ball_age), as wcm.team writes it

_LAYOUT = struct.Struct("<4sBBBBBBHIhhhhhhhhhHHhHH")
_CRC = struct.Struct("<H")
SIZE = _LAYOUT.size + _CRC.size  # 46

F_RED, F_FALLEN, F_PENALISED, F_CONFUSED, F_BALL = 1, 2, 4, 8, 16
_FLAGS = F_RED | F_FALLEN | F_PENALISED | F_CONFUSED | F_BALL

_U16_MAX = 65535
_MM = 1000.0
_RAD = 1e4


class TeamMessageError(ValueError):
    """A datagram that is no team message of ours: `kind` ("size", "malformed", "team", "own") says
    which counter it goes to, `reason` what is wrong (one line)."""

    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind
        self.reason = reason

    def __str__(self) -> str:
        return self.reason


@dataclass(frozen=True)
class TeamMessage:
    team: int
    player: int
    time_s: float = 0.0
    red: bool = False
    role: int = NO_ROLE
    seq: int = 0
    x: float = 0.0
    y: float = 0.0
    a: float = 0.0
    ball_seen: bool = False
    ball_x: float = 0.0          # robot frame
    ball_y: float = 0.0
    ball_field_x: float = 0.0    # field frame
    ball_field_y: float = 0.0
    ball_vx: float = 0.0         # field frame
    ball_vy: float = 0.0
    ball_age_s: float = NEVER    # at sending; NEVER when not seen
    eta_s: float = INFINITE_ETA
    attack_bearing: float = 0.0
    fallen: bool = False
    penalised: bool = False
    confused: bool = False
    battery: float = 1.0


def _fixed(name: str, value: float, scale: float, lo: int, hi: int) -> int:
    if not math.isfinite(value):
        raise TeamMessageError("malformed", f"team message field {name} is not finite ({value})")
    v = round(value * scale)
    return lo if v < lo else hi if v > hi else v


def _angle(name: str, a: float) -> int:
    if not math.isfinite(a):
        raise TeamMessageError("malformed", f"team message field {name} is not finite ({a})")
    a = (a + math.pi) % (2.0 * math.pi) - math.pi
    return _fixed(name, a, _RAD, -32767, 32767)


def pack(m: TeamMessage) -> bytes:
    if not 1 <= m.team <= 254:
        raise TeamMessageError("malformed", f"team number {m.team} is not 1..254")
    if not 1 <= m.player <= NUM_PLAYERS:
        raise TeamMessageError("malformed", f"player number {m.player} is not 1..{NUM_PLAYERS}")
    if not (0 <= m.role <= MAX_ROLE or m.role == NO_ROLE):
        raise TeamMessageError("malformed", f"role {m.role} is not 0..{MAX_ROLE} or {NO_ROLE}")
    flags = ((F_RED if m.red else 0) | (F_FALLEN if m.fallen else 0) | (F_PENALISED if m.penalised else 0)
             | (F_CONFUSED if m.confused else 0) | (F_BALL if m.ball_seen else 0))
    if m.ball_seen and m.ball_age_s >= 0.0:
        age = _fixed("ball_age_s", m.ball_age_s, 1000.0, 0, _U16_MAX)
    else:
        age = _U16_MAX
    eta = _U16_MAX if m.eta_s >= INFINITE_ETA else _fixed("eta_s", m.eta_s, 100.0, 0, _U16_MAX - 1)
    body = _LAYOUT.pack(
        MAGIC, VERSION, m.team, m.player, flags, m.role, 0, m.seq & 0xFFFF,
        _fixed("time_s", m.time_s, 1000.0, 0, 0xFFFFFFFF),
        _fixed("x", m.x, _MM, -32767, 32767), _fixed("y", m.y, _MM, -32767, 32767), _angle("a", m.a),
        _fixed("ball_x", m.ball_x, _MM, -32767, 32767), _fixed("ball_y", m.ball_y, _MM, -32767, 32767),
        _fixed("ball_field_x", m.ball_field_x, _MM, -32767, 32767),
        _fixed("ball_field_y", m.ball_field_y, _MM, -32767, 32767),
        _fixed("ball_vx", m.ball_vx, _MM, -32767, 32767), _fixed("ball_vy", m.ball_vy, _MM, -32767, 32767),
        age, eta, _angle("attack_bearing", m.attack_bearing),
        _fixed("battery", m.battery, _U16_MAX, 0, _U16_MAX), 0)
    return body + _CRC.pack(binascii.crc_hqx(body, 0xFFFF))


def unpack(data: bytes) -> TeamMessage:
    """The message in `data`, or TeamMessageError saying why it is none of ours."""
    n = len(data)
    if n > MAX_BYTES:
        raise TeamMessageError("size", f"{n} bytes: a team message has at most {MAX_BYTES}")
    if n != SIZE:
        raise TeamMessageError("malformed", f"{n} bytes: a version {VERSION} team message has {SIZE}")
    if data[:4] != MAGIC:
        raise TeamMessageError("malformed", f"magic {bytes(data[:4])!r} is not {MAGIC!r}")
    (_, version, team, player, flags, role, reserved, seq, time_ms, x, y, a, bx, by, bfx, bfy, bvx, bvy,
     age, eta, bearing, battery, reserved2) = _LAYOUT.unpack_from(data)
    if version != VERSION:
        raise TeamMessageError("malformed", f"version {version}, we speak {VERSION}")
    (crc,) = _CRC.unpack_from(data, _LAYOUT.size)
    if crc != binascii.crc_hqx(data[:_LAYOUT.size], 0xFFFF):
        raise TeamMessageError("malformed", f"checksum {crc:#06x} does not match the content")
    if not 1 <= player <= NUM_PLAYERS:
        raise TeamMessageError("malformed", f"player number {player} is not 1..{NUM_PLAYERS}")
    if not (role <= MAX_ROLE or role == NO_ROLE):
        raise TeamMessageError("malformed", f"role {role} is not 0..{MAX_ROLE} or {NO_ROLE}")
    if flags & ~_FLAGS or reserved or reserved2:
        raise TeamMessageError("malformed", f"reserved bits set (flags {flags:#04x})")
    if team == 0 or team == 255:
        raise TeamMessageError("malformed", f"team number {team} is not 1..254")
    seen = bool(flags & F_BALL)
    return TeamMessage(
        team=team, player=player, time_s=time_ms / 1000.0, red=bool(flags & F_RED), role=role, seq=seq,
        x=x / _MM, y=y / _MM, a=a / _RAD, ball_seen=seen, ball_x=bx / _MM, ball_y=by / _MM,
        ball_field_x=bfx / _MM, ball_field_y=bfy / _MM, ball_vx=bvx / _MM, ball_vy=bvy / _MM,
        ball_age_s=age / 1000.0 if seen and age != _U16_MAX else NEVER,
        eta_s=INFINITE_ETA if eta == _U16_MAX else eta / 100.0, attack_bearing=bearing / _RAD,
        fallen=bool(flags & F_FALLEN), penalised=bool(flags & F_PENALISED), confused=bool(flags & F_CONFUSED),
        battery=battery / _U16_MAX)
