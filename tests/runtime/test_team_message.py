"""Team messages: pack/unpack round trip, limits, and every kind of bad datagram refused with its reason."""
import math
import random
import struct

import pytest

from runtime.team.message import (INFINITE_ETA, MAX_BYTES, MAGIC, NEVER, SIZE, TeamMessage, TeamMessageError,
                                  pack, unpack)


def _msg(**kw):
    base = dict(team=25, player=3, time_s=123.456, red=True, role=1, seq=65535, x=-3.21, y=2.5, a=-2.9,
                ball_seen=True, ball_x=1.234, ball_y=-0.5, ball_field_x=-2.0, ball_field_y=1.75,
                ball_vx=0.3, ball_vy=-0.4, ball_age_s=0.25, eta_s=17.33, attack_bearing=1.2, fallen=True,
                penalised=False, confused=True, battery=0.8)
    base.update(kw)
    return TeamMessage(**base)


def test_round_trip_keeps_every_field_to_its_resolution():
    m = _msg()
    data = pack(m)
    assert len(data) == SIZE <= MAX_BYTES
    assert data[:4] == MAGIC
    u = unpack(data)
    for name in ("team", "player", "red", "role", "seq", "ball_seen", "fallen", "penalised", "confused"):
        assert getattr(u, name) == getattr(m, name), name
    for name, tol in (("time_s", 5e-4), ("x", 5e-4), ("y", 5e-4), ("a", 1e-4), ("ball_x", 5e-4), ("ball_y", 5e-4),
                      ("ball_field_x", 5e-4), ("ball_field_y", 5e-4), ("ball_vx", 5e-4), ("ball_vy", 5e-4),
                      ("ball_age_s", 5e-4), ("eta_s", 5e-3), ("attack_bearing", 1e-4), ("battery", 1e-4)):
        assert getattr(u, name) == pytest.approx(getattr(m, name), abs=tol), name


def test_limits_clamp_and_special_values():
    u = unpack(pack(_msg(x=40.0, y=-40.0, eta_s=INFINITE_ETA, ball_seen=False, a=3 * math.pi)))
    assert u.x == pytest.approx(32.767) and u.y == pytest.approx(-32.767)
    assert u.eta_s == INFINITE_ETA
    assert u.ball_age_s == NEVER and not u.ball_seen
    assert u.a == pytest.approx(math.pi, abs=1e-3) or u.a == pytest.approx(-math.pi, abs=1e-3)
    assert unpack(pack(_msg(eta_s=900.0))).eta_s == pytest.approx(655.34)  # the largest finite one


@pytest.mark.parametrize("bad", [dict(x=math.nan), dict(ball_field_y=math.inf), dict(player=6), dict(team=0),
                                 dict(role=7)])
def test_pack_refuses_what_cannot_be_sent(bad):
    with pytest.raises(TeamMessageError) as err:
        pack(_msg(**bad))
    assert err.value.kind == "malformed"


def _kind(data: bytes) -> str:
    with pytest.raises(TeamMessageError) as err:
        unpack(data)
    assert str(err.value)  # one line saying what is wrong
    return err.value.kind


def test_each_bad_datagram_has_its_reason():
    good = pack(_msg())
    assert _kind(good + bytes(MAX_BYTES)) == "size"
    assert _kind(good[:-1]) == "malformed"
    assert _kind(b"") == "malformed"
    assert _kind(b"XXXX" + good[4:]) == "malformed"
    assert "checksum" in str(pytest.raises(TeamMessageError, unpack, good[:20] + b"\x01" + good[21:]).value)
    # a well-formed checksum over impossible content: version, player, role, reserved bits
    import binascii
    for offset, value in ((4, 2), (6, 9), (8, 9), (7, 0x80), (9, 1)):
        body = bytearray(good[:-2])
        body[offset] = value
        data = bytes(body) + struct.pack("<H", binascii.crc_hqx(bytes(body), 0xFFFF))
        assert _kind(data) == "malformed", offset


def test_fuzz_random_and_mutated_datagrams_never_pass_unnoticed():
    rng = random.Random(16)
    good = pack(_msg())
    accepted = 0
    for i in range(5000):
        kind = i % 3
        if kind == 0:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 200)))
        elif kind == 1:
            b = bytearray(good)
            for _ in range(rng.randrange(1, 4)):
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            data = bytes(b)
        else:
            data = good[:rng.randrange(len(good))]
        if data == good:
            continue   # two flips of the same bit
        try:
            unpack(data)
            accepted += 1
        except TeamMessageError as err:
            assert err.kind in ("size", "malformed")
    # a CRC-16 lets through about 1 in 65536 random 46-byte datagrams; flipped bits are always caught
    assert accepted <= 1
