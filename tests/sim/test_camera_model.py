"""sim/camera_model.py and scene lighting: the camera between the render and the YUYV frame."""
from pathlib import Path

import numpy as np
import pytest

from runtime.config import ConfigError
from sim.camera import rgb_to_yuyv
from sim.camera_model import CameraModel
from sim.robot_config import CameraSettings, load_robot_config
from sim.scene import load_scene
from sim.world import World

ROOT = Path(__file__).resolve().parents[2]
QUIET = {"noise_y_dn": 0.0, "noise_uv_dn": 0.0}


def planes(yuyv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Y (every sample), U and V of a YUYV frame as int arrays."""
    q = yuyv.reshape(yuyv.shape[0], -1, 4).astype(int)
    return q[..., [0, 2]].reshape(yuyv.shape[0], -1), q[..., 1], q[..., 3]


def model(w=64, h=48, seed=(1, 0, 0), **settings) -> CameraModel:
    return CameraModel(CameraSettings(**settings), w, h, seed=seed)


def flat(rgb, w=64, h=48) -> np.ndarray:
    return np.broadcast_to(np.array(rgb, np.uint8), (h, w, 3)).copy()


@pytest.fixture(scope="module")
def field_image():
    """The single scene's top camera render (field, lines, goal, hall walls) and the world."""
    with World("single") as w:
        yield w.render_camera("blue1", "top"), w


def test_the_documented_defaults_are_upenns_settings_and_the_shipped_files_use_them():
    d = CameraSettings()
    assert (d.brightness, d.contrast, d.saturation, d.hue, d.exposure, d.gain, d.sharpness) == \
           (89, 64, 215, 0, 150, 113, 160) and not d.auto_white_balance
    for name in ("nao", "nao_urdf"):
        cams = load_robot_config(ROOT / "configs" / "robot" / f"{name}.toml").cameras
        assert cams.top == d and cams.bottom == d


def test_defaults_are_near_identity_on_a_rendered_field(field_image):
    rgb, _ = field_image
    plain = rgb_to_yuyv(rgb)
    quiet = CameraModel(CameraSettings(**QUIET), 640, 480).capture(rgb)
    assert np.abs(quiet.astype(int) - plain).max() <= 1  # without noise: the conversion itself
    noisy = CameraModel(CameraSettings(), 640, 480).capture(rgb, frame=3)
    diff = [np.abs(a - b).mean() for a, b in zip(planes(noisy), planes(plain))]
    assert diff[0] < 1.5 and diff[1] < 1.0 and diff[2] < 1.0  # noise std 1.5 (Y), 1.0 (U, V)


def test_doubling_exposure_doubles_the_signal_and_saturates_highlights(field_image):
    rgb, _ = field_image
    base = planes(model(640, 480, **QUIET).capture(rgb))[0]
    bright = planes(model(640, 480, exposure=300, **QUIET).capture(rgb))[0]
    dark = base < 100
    assert bright[dark].mean() == pytest.approx(2 * base[dark].mean(), rel=0.03)
    # the bright part (goal, lines, net: Y >= 128) clips: nothing was at 255, now most of it is
    assert (base == 255).sum() == 0 and (bright == 255).sum() > 0.6 * (base >= 128).sum() > 10000
    assert bright[base >= 128].mean() > 245
    # gain does the same as exposure (the signal is proportional to exposure x gain)
    assert np.array_equal(model(640, 480, gain=226, **QUIET).capture(rgb), model(640, 480, exposure=300, **QUIET).capture(rgb))
    # highlights clip per RGB channel: a saturated bright yellow stays yellow-ish, not white
    y, u, v = planes(model(exposure=450, **QUIET).capture(flat((200, 180, 20))))
    assert y.mean() == pytest.approx(0.299 * 255 + 0.587 * 255 + 0.114 * 60, abs=2) and u.mean() < 100


def test_contrast_scales_y_around_mid_grey_and_brightness_offsets_it():
    grey = np.concatenate([flat((64, 64, 64), 32), flat((192, 192, 192), 32)], axis=1)
    y, u, v = planes(model(contrast=128, **QUIET).capture(grey))
    assert y[:, :32].mean() == 0 and y[:, 32:].mean() == 255  # 128 -/+ 2 x 64
    y, u, v = planes(model(contrast=32, **QUIET).capture(grey))
    assert y[:, :32].mean() == 96 and y[:, 32:].mean() == 160 and np.all(u == 128) and np.all(v == 128)
    y, _, _ = planes(model(brightness=99, **QUIET).capture(grey))
    assert y[:, :32].mean() == 74 and y[:, 32:].mean() == 202


def test_saturation_scales_u_and_v_and_hue_rotates_them():
    orange = flat((230, 110, 30))
    y0, u0, v0 = planes(model(**QUIET).capture(orange))
    y, u, v = planes(model(saturation=0, **QUIET).capture(orange))
    assert np.all(u == 128) and np.all(v == 128) and np.array_equal(y, y0)
    y, u, v = planes(model(saturation=108, **QUIET).capture(orange))
    assert u.mean() - 128 == pytest.approx((u0.mean() - 128) * 108 / 215, abs=1)
    assert v.mean() - 128 == pytest.approx((v0.mean() - 128) * 108 / 215, abs=1)
    _, u, v = planes(model(hue=90, **QUIET).capture(orange))  # (U, V) -> (-V, U): blue turns to red
    assert u.mean() - 128 == pytest.approx(-(v0.mean() - 128), abs=1)
    assert v.mean() - 128 == pytest.approx(u0.mean() - 128, abs=1)


def test_white_balance_shifts_u_and_v_the_expected_way():
    grey = flat((100, 100, 100))
    _, u, v = planes(model(white_balance_rgb=(1.0, 1.0, 1.5), **QUIET).capture(grey))
    assert u.mean() > 140 and v.mean() < 128  # more blue: U up, V slightly down
    _, u, v = planes(model(white_balance_rgb=(1.5, 1.0, 1.0), **QUIET).capture(grey))
    assert v.mean() > 140 and u.mean() < 128  # more red: V up
    # grey world: a warm-lit grey card comes out grey with auto white balance, tinted without
    warm = flat((150, 128, 90))
    _, u, v = planes(model(**QUIET).capture(warm))
    assert v.mean() - u.mean() > 30
    _, u, v = planes(model(auto_white_balance=True, **QUIET).capture(warm))
    assert abs(u.mean() - 128) <= 1 and abs(v.mean() - 128) <= 1


def test_sharpness_off_its_default_sharpens_or_blurs_y():
    edge = np.concatenate([flat((40, 40, 40), 32), flat((200, 200, 200), 32)], axis=1)
    y0, _, _ = planes(model(**QUIET).capture(edge))
    y_sharp, _, _ = planes(model(sharpness=255, **QUIET).capture(edge))
    y_blur, _, _ = planes(model(sharpness=0, **QUIET).capture(edge))
    assert y_sharp.min() < y0.min() and y_sharp.max() > y0.max()  # over- and undershoot at the edge
    assert y0[0, 31] == 40 and y0[0, 32] == 200
    assert 40 < y_blur[0, 31] < 120 < y_blur[0, 32] < 200  # the edge spreads
    assert y_blur[0, 0] == 40 and y_blur[0, 63] == 200


def test_noise_has_the_configured_std_and_is_deterministic_per_seed_and_frame():
    grey = flat((128, 128, 128), 320, 240)
    cam = model(320, 240, noise_y_dn=3.0, noise_uv_dn=2.0)
    frame = cam.capture(grey, frame=5)
    y, u, v = planes(frame)
    assert y.std() == pytest.approx(3.0, rel=0.05) and abs(y.mean() - 128) < 0.1
    assert u.std() == pytest.approx(2.0, rel=0.05) and v.std() == pytest.approx(2.0, rel=0.05)
    again = model(320, 240, noise_y_dn=3.0, noise_uv_dn=2.0).capture(grey, frame=5)
    assert np.array_equal(frame, again)  # same seed, same frame: same image
    assert not np.array_equal(frame, cam.capture(grey, frame=6))
    other = model(320, 240, seed=(2, 0, 0), noise_y_dn=3.0, noise_uv_dn=2.0).capture(grey, frame=5)
    assert not np.array_equal(frame, other) and np.abs(frame.astype(int) - other).mean() > 2
    # the noise saturates instead of wrapping around
    black = model(320, 240, noise_y_dn=3.0, noise_uv_dn=2.0).capture(flat((0, 0, 0), 320, 240))
    assert planes(black)[0].max() < 20


def test_worlds_with_the_same_seed_deliver_the_same_frames_and_looking_changes_no_sensor(field_image):
    _, w = field_image
    with World("single") as other:
        a = w.robots["blue1"].image_yuyv("top")
        assert np.array_equal(a, other.robots["blue1"].image_yuyv("top"))
        assert np.array_equal(a, w.camera_yuyv("blue1", "top"))  # same tick: the same frame
        other.step(1)
        assert not np.array_equal(a, other.camera_yuyv("blue1", "top"))  # the next frame's noise
        rgb = w.robots["blue1"].image_rgb("top")
        assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8


def test_images_leave_the_sensor_noise_untouched():
    with World("single") as looked, World("single") as not_looked:
        for _ in range(3):
            looked.robots["blue1"].image_yuyv("top")
            looked.robots["blue1"].image_yuyv("bottom")
            looked.step(1)
            not_looked.step(1)
        assert np.array_equal(looked.sensors.gyro, not_looked.sensors.gyro)


def test_a_dim_scene_renders_darker_by_about_its_factor_and_warmer(field_image):
    _, bright = field_image
    lighting = load_scene("dim").lighting
    with World("dim") as dim:
        y_bright, u_bright, v_bright = planes(bright.camera_yuyv("blue1", "top"))
        y_dim, u_dim, v_dim = planes(dim.camera_yuyv("blue1", "top"))
        # the rendering changes (not a post-filter): the raw render is darker too
        assert dim.render_camera("blue1", "top").mean() < 0.5 * bright.render_camera("blue1", "top").mean()
    r, g, b = lighting.tint_rgb
    factor = lighting.intensity * (0.299 * r + 0.587 * g + 0.114 * b)  # the tint's luma
    assert y_dim.mean() / y_bright.mean() == pytest.approx(factor, rel=0.15)
    # warm light: blue falls more than red, so V - U rises relative to the mid-grey scale
    assert (v_dim.mean() - u_dim.mean()) > (v_bright.mean() - u_bright.mean()) * factor


def test_lighting_scales_the_world_lights():
    with World("dim") as dim, World("single") as plain:
        scale = dim.scene.lighting.scale()
        assert np.allclose(dim.model.light_diffuse, plain.model.light_diffuse * scale)
        assert np.allclose(dim.model.light_ambient, plain.model.light_ambient * scale)
        assert np.allclose(dim.model.vis.headlight.diffuse, plain.model.vis.headlight.diffuse * scale)
    assert load_scene("single").lighting.intensity == 1.0  # left out: today's lights


def test_an_out_of_range_camera_setting_names_the_file_the_key_and_the_range(tmp_path):
    text = (ROOT / "configs/robot/nao.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("exposure = 150             #", "exposure = 5000            #", 1))
    with pytest.raises(ConfigError) as err:
        load_robot_config(bad)
    msg = str(err.value)
    assert len(msg.splitlines()) == 1
    assert str(bad) in msg and "cameras.top.exposure" in msg and "5000" in msg and "allowed range [1, 1000]" in msg, msg
    bad.write_text(text.replace("white_balance_rgb = [1.0, 1.0, 1.0]", "white_balance_rgb = [1.0, 9.0, 1.0]", 1))
    with pytest.raises(ConfigError, match=r"cameras\.top\.white_balance_rgb\.1: .*less than or equal to 4"):
        load_robot_config(bad)
    scene = tmp_path / "scene.toml"
    scene.write_text((ROOT / "configs/scenes/dim.toml").read_text().replace("intensity = 0.4", "intensity = 10.0"))
    with pytest.raises(ConfigError, match=r"scene\.toml: lighting\.intensity: .*allowed range"):
        load_scene(scene)
