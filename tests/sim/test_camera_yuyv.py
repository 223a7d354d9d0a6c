"""sim/camera.py's YUYV 4:2:2 conversion (OpenCV): BT.601 full range, within 1 of the exact value."""
import numpy as np
import pytest

from sim.camera import rgb_to_yuyv, yuyv_to_rgb

# BT.601 full range (JPEG): rows Y, U (Cb), V (Cr); chroma centred on 128
BT601 = np.array([[0.299, 0.587, 0.114], [-0.168736, -0.331264, 0.5], [0.5, -0.418688, -0.081312]])


def exact_yuyv(rgb: np.ndarray) -> np.ndarray:
    h, w, _ = rgb.shape
    c = rgb.reshape(h, w // 2, 2, 3).astype(float)
    y = c @ BT601[0]
    uv = c.mean(axis=2) @ BT601[1:].T + 128  # chroma of each pair's mean colour
    return np.clip(np.rint(np.stack([y[..., 0], uv[..., 0], y[..., 1], uv[..., 1]], -1)), 0, 255).reshape(h, 2 * w)


@pytest.mark.parametrize("h, w", [(480, 640), (240, 320), (3, 2), (1, 6)])
def test_rgb_to_yuyv_is_within_one_of_the_exact_bt601_full_range_value(h, w):
    rgb = np.random.default_rng(h * w).integers(0, 256, (h, w, 3), dtype=np.uint8)
    yuyv = rgb_to_yuyv(rgb)
    assert yuyv.shape == (h, 2 * w) and yuyv.dtype == np.uint8
    assert np.abs(yuyv.astype(int) - exact_yuyv(rgb)).max() <= 1


def test_known_colours_and_layout():
    assert rgb_to_yuyv(np.full((2, 2, 3), 255, np.uint8))[0].tolist() == [255, 128, 255, 128]
    assert rgb_to_yuyv(np.zeros((2, 2, 3), np.uint8))[0].tolist() == [0, 128, 0, 128]
    # Y0 U Y1 V: luma per pixel, chroma of the pair's mean (red | blue)
    red_blue = rgb_to_yuyv(np.array([[[255, 0, 0], [0, 0, 255]]], np.uint8))[0].tolist()
    assert red_blue == pytest.approx([76, 128 + (-43.03 + 127.5) / 2, 29, 128 + (127.5 - 20.73) / 2], abs=1)


def test_round_trip_and_the_inverse():
    rng = np.random.default_rng(1)
    rgb = np.repeat(rng.integers(0, 256, (48, 32, 3), dtype=np.uint8), 2, axis=1)  # pairs share a colour
    back = yuyv_to_rgb(rgb_to_yuyv(rgb))
    assert back.shape == rgb.shape and back.dtype == np.uint8
    assert np.abs(back.astype(int) - rgb).max() <= 2
    # a rendered-like image (smooth): the round trip stays close although pairs differ
    x = np.linspace(0, 255, 64)
    smooth = np.stack(np.broadcast_arrays(x[None, :], x[:, None], 255 - x[None, :]), -1).astype(np.uint8)
    assert np.abs(yuyv_to_rgb(rgb_to_yuyv(smooth)).astype(int) - smooth).mean() < 2


def test_non_contiguous_input_and_bad_shapes():
    rgb = np.random.default_rng(2).integers(0, 256, (8, 16, 3), dtype=np.uint8)
    assert np.array_equal(rgb_to_yuyv(rgb[:, ::-1]), rgb_to_yuyv(np.ascontiguousarray(rgb[:, ::-1])))
    with pytest.raises(ValueError, match="even image width"):
        rgb_to_yuyv(rgb[:, :15])
    with pytest.raises(ValueError, match="uint8"):
        rgb_to_yuyv(rgb.astype(np.float32))
