"""Label A, label B and colour counts against slow per-pixel reference implementations."""
from __future__ import annotations

import numpy as np
import pytest

from runtime.vision.colortable import LUT_SIZE, Colortable
from runtime.vision.label import color_count, label_a, label_b
from runtime.vision.labels import FIELD, LABELS, ORANGE, PALETTE, WHITE, YELLOW, label_to_rgb, names_of


def slow_label_a(yuyv: np.ndarray, lut: np.ndarray) -> np.ndarray:
    """Obviously correct: for every second row, for every pixel pair, the LUT at (Y0, U, V)."""
    h, w2 = yuyv.shape
    out = np.zeros((h // 2, w2 // 4), np.uint8)
    for r in range(0, h, 2):
        for p in range(w2 // 4):
            y0, u, _y1, v = (int(b) for b in yuyv[r, 4 * p:4 * p + 4])
            out[r // 2, p] = lut[(y0 >> 2) * 4096 + (u >> 2) * 64 + (v >> 2)]
    return out


def slow_label_b(a: np.ndarray, scale: int) -> np.ndarray:
    h, w = a.shape[0] // scale, a.shape[1] // scale
    out = np.zeros((h, w), np.uint8)
    for i in range(h):
        for j in range(w):
            acc = 0
            for di in range(scale):
                for dj in range(scale):
                    acc |= int(a[i * scale + di, j * scale + dj])
            out[i, j] = acc
    return out


@pytest.fixture(scope="module")
def lut():
    # Random entries of random bit combinations, mostly single bits or 0 like a real table.
    rng = np.random.default_rng(12)
    return rng.choice(np.array([0, 1, 2, 4, 8, 16, 32, 64, 9, 24, 127], np.uint8), LUT_SIZE)


@pytest.mark.parametrize("width, height", [(640, 480), (320, 240)])
def test_label_a_and_b_match_the_slow_reference(lut, width, height):
    rng = np.random.default_rng(width)
    for _ in range(2):
        yuyv = rng.integers(0, 256, (height, 2 * width), dtype=np.uint8)
        a = label_a(yuyv, lut)
        assert a.shape == (height // 2, width // 2) and a.dtype == np.uint8
        np.testing.assert_array_equal(a, slow_label_a(yuyv, lut))
        b = label_b(a)
        assert b.shape == (height // 8, width // 8)
        np.testing.assert_array_equal(b, slow_label_b(a, 4))


def test_label_a_uses_the_first_y_of_each_pair_and_skips_odd_rows():
    lut = np.zeros(LUT_SIZE, np.uint8)
    lut[(200 >> 2) << 12 | (100 >> 2) << 6 | (50 >> 2)] = int(ORANGE)
    yuyv = np.zeros((4, 8), np.uint8)                    # 4x4 pixels: 2 pairs per row
    yuyv[0, 0:4] = (200, 100, 0, 50)                     # row 0, pair 0: Y0 matches -> orange
    yuyv[0, 4:8] = (0, 100, 200, 50)                     # row 0, pair 1: only Y1 matches -> nothing
    yuyv[1, :] = np.tile((200, 100, 200, 50), 2)         # row 1 is skipped
    a = label_a(yuyv, Colortable(lut))                   # a Colortable works as well as its array
    np.testing.assert_array_equal(a, [[1, 0], [0, 0]])


def test_label_a_of_a_strided_view_and_into_out():
    rng = np.random.default_rng(3)
    lut = rng.integers(0, 128, LUT_SIZE, dtype=np.uint8)
    big = rng.integers(0, 256, (240, 1000), dtype=np.uint8)
    view = big[:, 40:40 + 640]                           # not contiguous
    out = np.full((120, 160), 255, np.uint8)
    assert label_a(view, lut, out=out) is out
    np.testing.assert_array_equal(out, slow_label_a(np.ascontiguousarray(view), lut))


def test_label_b_other_scales_and_ragged_edges():
    rng = np.random.default_rng(5)
    a = rng.choice(np.array([0, 1, 8, 16], np.uint8), (30, 42))
    for scale in (1, 2, 3, 4, 5):
        np.testing.assert_array_equal(label_b(a, scale), slow_label_b(a, scale))
    np.testing.assert_array_equal(label_b(a[:, 1:], 4), slow_label_b(a[:, 1:], 4))  # strided input


def test_label_b_is_or_not_xor():
    a = np.zeros((4, 4), np.uint8)
    a[0, 0] = a[1, 1] = int(ORANGE)                      # XOR would cancel these two
    a[2, 2] = int(FIELD)
    assert label_b(a)[0, 0] == int(ORANGE | FIELD)


def test_bad_frames_are_refused_with_their_shape():
    lut = np.zeros(LUT_SIZE, np.uint8)
    with pytest.raises(ValueError, match=r"\(H, 2W\) uint8.*\(480, 640, 3\)"):
        label_a(np.zeros((480, 640, 3), np.uint8), lut)
    with pytest.raises(ValueError, match="even number of rows"):
        label_a(np.zeros((479, 1280), np.uint8), lut)
    with pytest.raises(ValueError, match="262144 uint8 entries, got 1000"):
        label_a(np.zeros((480, 1280), np.uint8), np.zeros(1000, np.uint8))


def test_color_count_counts_pixels_per_bit():
    rng = np.random.default_rng(8)
    a = rng.choice(np.array([0, 1, 2, 8, 16, 9, 24], np.uint8), (120, 160))
    counts = color_count(a)
    for lb in LABELS:
        assert counts[lb] == sum(1 for x in a.ravel() if int(x) & lb), lb.name
    assert counts[ORANGE] == np.count_nonzero((a == 1) | (a == 9))


def test_label_colours_and_names():
    assert names_of(int(ORANGE | WHITE)) == ["orange", "white"]
    rgb = label_to_rgb(np.array([[0, int(YELLOW)], [int(FIELD), int(ORANGE | FIELD)]], np.uint8))
    assert rgb.shape == (2, 2, 3)
    assert tuple(rgb[0, 0]) == (0, 0, 0) and tuple(rgb[0, 1]) == tuple(PALETTE[int(YELLOW)])
    assert len({tuple(PALETTE[int(lb)]) for lb in LABELS}) == len(LABELS)  # every label its own colour
