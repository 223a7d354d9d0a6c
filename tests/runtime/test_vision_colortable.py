"""Colortable files: UPenn's .raw byte for byte, the TOML side file, and their error messages."""
from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from runtime.config import ConfigError
from runtime.vision.colortable import LUT_SIZE, Colortable, ColortableError, lut_index, read_meta, side_file
from runtime.vision.labels import FIELD, ORANGE, WHITE, Label


def random_lut(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 128, LUT_SIZE, dtype=np.uint8)


def test_raw_round_trip_is_byte_for_byte(tmp_path):
    lut = random_lut()
    path = Colortable(lut).write(tmp_path / "lut_test.raw", source="random")
    assert path.read_bytes() == lut.tobytes()               # exactly the entries, no header
    assert path.stat().st_size == LUT_SIZE
    back = Colortable.read(path)
    assert back.lut.tobytes() == lut.tobytes()
    back.write(tmp_path / "again.raw")
    assert (tmp_path / "again.raw").read_bytes() == path.read_bytes()


def test_a_hand_written_raw_file_labels_the_right_colour(tmp_path):
    # Written byte by byte without our code: entry (Y>>2)<<12 | (U>>2)<<6 | (V>>2) for Y=201, U=66, V=130.
    y, u, v = 201, 66, 130
    index = (50 << 12) | (16 << 6) | 32
    raw = bytearray(LUT_SIZE)
    raw[index] = 1                                          # orange
    raw[index + 1] = 8                                      # the next V bin: field
    path = tmp_path / "hand.raw"
    path.write_bytes(bytes(raw))
    table = Colortable.read(path)                           # no side file: fine, meta None
    assert table.meta is None
    assert int(lut_index(y, u, v)) == index
    assert table.lookup(y, u, v) == int(ORANGE)
    assert table.lookup(y + 2, u + 1, v - 2) == int(ORANGE)  # same 6-bit bins (200..203, 64..67, 128..131)
    assert table.lookup(y, u, v + 2) == int(FIELD)           # V 132 is the next bin
    np.testing.assert_array_equal(table.lookup(np.array([y, 0]), np.array([u, 0]), np.array([v, 0])), [1, 0])
    yuyv = np.array([[y, u, 7, v], [0, 0, 0, 0]], np.uint8)  # one pixel pair, two rows
    from runtime.vision.label import label_a
    assert label_a(yuyv, table)[0, 0] == int(ORANGE)


@pytest.mark.parametrize("size, what", [(LUT_SIZE - 1, "truncated"), (1000, "truncated"), (0, "truncated"),
                                        (LUT_SIZE + 16, "too long")])
def test_a_file_of_the_wrong_size_names_file_and_sizes(tmp_path, size, what):
    path = tmp_path / "bad.raw"
    path.write_bytes(bytes(size))
    with pytest.raises(ColortableError) as err:
        Colortable.read(path)
    msg = str(err.value)
    assert str(path) in msg and f"{size} bytes" in msg and f"expected {LUT_SIZE}" in msg and what in msg
    assert "\n" not in msg
    assert isinstance(err.value, ConfigError)


def test_missing_file(tmp_path):
    with pytest.raises(ColortableError, match=r"nope\.raw: colortable file not found"):
        Colortable.read(tmp_path / "nope.raw")


def test_side_file_round_trip(tmp_path):
    lut = np.zeros(LUT_SIZE, np.uint8)
    lut[:100] = int(ORANGE)
    lut[100:350] = int(FIELD)
    lut[340:350] |= int(WHITE)                              # a bin with two labels counts for both
    when = dt.datetime(2024, 5, 1, 12, 30, tzinfo=dt.timezone.utc)
    Colortable(lut).write(tmp_path / "sim.raw", source="trained from sim ground truth, scenes train-000..009",
                          date=when)
    text = side_file(tmp_path / "sim.raw").read_text()
    assert side_file(tmp_path / "sim.raw").name == "sim.toml"
    assert "orange = 100" in text and "field = 250" in text and "white = 10" in text
    table = Colortable.read(tmp_path / "sim.raw")
    assert table.meta.classes == ["orange", "field", "white"]
    assert table.meta.entries == {"orange": 100, "field": 250, "white": 10}
    assert table.meta.source.startswith("trained from sim ground truth")
    assert table.meta.date == when
    # Writing again keeps the source and date unless told otherwise.
    table.write(tmp_path / "copy.raw")
    assert read_meta(tmp_path / "copy.toml") == table.meta


def test_side_file_validation_names_file_and_key(tmp_path):
    Colortable(random_lut()).write(tmp_path / "t.raw")
    toml = tmp_path / "t.toml"
    text = toml.read_text()
    toml.write_text(text.replace('classes = [', 'classes = ["purple", '))
    with pytest.raises(ColortableError) as err:
        Colortable.read(tmp_path / "t.raw")
    msg = str(err.value)
    assert str(toml) in msg and "classes" in msg and "'purple'" in msg and "robot_blue" in msg

    toml.write_text("owner = 'me'\n" + text)
    with pytest.raises(ColortableError, match=r"t\.toml: owner: unknown key"):
        Colortable.read(tmp_path / "t.raw")

    toml.write_text(text.replace("date = ", "#date = "))
    with pytest.raises(ColortableError, match=r"t\.toml: date: missing key"):
        Colortable.read(tmp_path / "t.raw")


def test_a_side_file_that_does_not_match_its_table(tmp_path):
    lut = np.zeros(LUT_SIZE, np.uint8)
    lut[:10] = int(ORANGE)
    Colortable(lut).write(tmp_path / "t.raw")
    lut[10:20] = int(ORANGE)
    (tmp_path / "t.raw").write_bytes(lut.tobytes())         # replaced without its side file
    with pytest.raises(ColortableError, match=r"t\.toml: does not describe its table: entries orange 10 \(table has 20\)"):
        Colortable.read(tmp_path / "t.raw")
    assert Colortable.read(tmp_path / "t.raw", side=False).lut[15] == int(ORANGE)


def test_writes_are_atomic_and_keep_the_previous_file(tmp_path):
    path = tmp_path / "t.raw"
    Colortable(random_lut(1)).write(path)
    first = path.read_bytes()
    Colortable(random_lut(2)).write(path)
    assert (tmp_path / "t.raw.bak").read_bytes() == first
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_entries_and_a_bad_array():
    lut = np.zeros(LUT_SIZE, np.uint8)
    lut[5] = int(Label.PINK | Label.ROBOT_BLUE)
    assert Colortable(lut).entries() == {"robot_blue": 1, "pink": 1}
    with pytest.raises(ColortableError, match="262144 uint8 entries, got 10"):
        Colortable(np.zeros(10, np.uint8))
