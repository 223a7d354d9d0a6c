"""The camera between the renderer and the YUYV frame: exposure, gain, white balance, brightness,
contrast, saturation, hue, sharpness and sensor noise of one head camera (sim.robot_config.CameraSettings).

    model = CameraModel(settings, 640, 480, seed=(scene_seed, robot_index, 0))
    yuyv = model.capture(rgb, frame=tick)     # what the camera delivers

The settings' defaults (UPenn's 2013 V4L2 values) are the neutral point: there the frame is the
render converted to YUYV plus noise. Around it, in this order:

1. **Signal** (per RGB channel, clipped at 255): × (exposure / 150) × (gain / 113) × the white
   balance gain. The render is linear in the light (MuJoCo's lighting has no gamma), so halving
   the exposure darkens like halving the scene's light (`[lighting] intensity`), and doubling it
   saturates highlights. With `auto_white_balance` the gains make the frame's R, G, B means equal
   (grey world), each within 0.25..4.
2. **YUV** (one `cv2.transform`, BT.601 full range): Y' = 128 + (contrast / 64)(Y − 128) +
   (brightness − 89); (U, V) − 128 rotated by `hue` and scaled by saturation / 215.
3. **Sharpness** (only off its default): Y += a (Y − blur(Y)), a = (sharpness − 160) / 160.
4. **YUYV**: Y per pixel, U and V the mean of each horizontal pair.
5. **Noise**: each Y sample gets N(0, noise_y_dn²), each U/V sample N(0, noise_uv_dn²), rounded,
   with saturation at 0 and 255.

Noise trade-off: fresh Gaussian draws per sample cost 7-11 ms a 640×480 frame, so the model draws a noise
bank once (the frame plus 64 rows and 64 pixel pairs, for each robot and camera) and each frame
takes a window of it at an offset from a generator seeded by (scene seed, robot, camera, frame):
in one frame the noise is white; between frames it is one of 4096 shifted copies of one field
rather than independent (a detector that averaged many frames could learn the pattern; ours do
not). The offset comes from that seed, not from the world's per-robot generator, so looking at
a camera (the dashboard) never changes the random numbers the robot's sensors draw, and the same
seed, robot and tick give the same frame in the robot's vision and on the dashboard.

Cost per 640×480 frame (this 2-core machine, shared): 0.9-1.0 ms at the defaults (conversion and
noise; `rgb_to_yuyv` alone is ~0.7 ms), 1.1-1.2 ms with exposure, gain or white balance changed
(the gain stage is one more `cv2.transform`), +~1 ms with sharpness off its default;
`tests/sim/test_camera_model.py` measures it.
"""
from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from sim.camera import RGB_TO_YUV, pack_yuyv
from sim.robot_config import CameraSettings

DEFAULTS = CameraSettings()
BANK_ROWS = 64   # row offsets of the noise window
BANK_PAIRS = 64  # pixel-pair offsets (4 bytes each, so Y stays on Y and U/V on U/V)
AWB_RANGE = (0.25, 4.0)


class CameraModel:
    def __init__(self, settings: CameraSettings, width: int, height: int, seed: Sequence[int] = (0,)):
        if width % 2:
            raise ValueError(f"YUYV needs an even image width, got {width}")
        self.settings = settings
        self.width, self.height = width, height
        self.seed = [int(s) for s in seed]
        s, d = settings, DEFAULTS
        self.signal = (s.exposure / d.exposure) * (s.gain / d.gain)
        self.white_balance = np.array(s.white_balance_rgb, float)
        contrast = s.contrast / d.contrast
        saturation = s.saturation / d.saturation
        h = np.deg2rad(s.hue)
        rot = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])  # U (blue) towards V (red)
        m = RGB_TO_YUV.copy()
        m[0, :3] *= contrast
        m[0, 3] = 128.0 * (1.0 - contrast) + (s.brightness - d.brightness)
        m[1:, :3] = saturation * rot @ RGB_TO_YUV[1:, :3]
        self.to_yuv = m
        self.sharpen = (s.sharpness - d.sharpness) / d.sharpness
        self._bank: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def noisy(self) -> bool:
        return self.settings.noise_y_dn > 0 or self.settings.noise_uv_dn > 0

    def gains(self, rgb: np.ndarray) -> np.ndarray:
        """The per-channel signal gains for this frame (exposure × gain × white balance)."""
        if self.settings.auto_white_balance:
            mean = np.array(cv2.mean(rgb)[:3])
            wb = np.clip(mean.mean() / np.maximum(mean, 1e-3), *AWB_RANGE)
        else:
            wb = self.white_balance
        return self.signal * wb

    def capture(self, rgb: np.ndarray, frame: int = 0) -> np.ndarray:
        """(H, W, 3) uint8 render -> (H, 2W) uint8 YUYV frame number `frame` (its noise)."""
        if rgb.shape != (self.height, self.width, 3) or rgb.dtype != np.uint8:
            raise ValueError(f"camera model for {self.width}×{self.height} got an image {rgb.shape} {rgb.dtype}")
        rgb = np.ascontiguousarray(rgb)
        g = self.gains(rgb)
        if np.any(g != 1.0):
            rgb = cv2.transform(rgb, np.diag(g))  # saturates at 255 per channel
        yuv = cv2.transform(rgb, self.to_yuv)
        y = None
        if self.sharpen:
            y0 = np.ascontiguousarray(yuv[..., 0])
            y = cv2.addWeighted(y0, 1.0 + self.sharpen, cv2.GaussianBlur(y0, (0, 0), 1.0), -self.sharpen, 0.0)
        yuyv = pack_yuyv(yuv, y)
        if self.noisy:
            yuyv = self.add_noise(yuyv, frame)
        return yuyv

    def add_noise(self, yuyv: np.ndarray, frame: int) -> np.ndarray:
        """Sensor noise of frame `frame`: a window of the noise bank, added with saturation."""
        pos, neg = self._noise_bank()
        r, c = np.random.default_rng([*self.seed, int(frame)]).integers(0, (BANK_ROWS, BANK_PAIRS), 2)
        h, w2 = self.height, 2 * self.width
        win = (slice(r, r + h), slice(4 * c, 4 * c + w2))
        return cv2.subtract(cv2.add(yuyv, pos[win]), neg[win])

    def _noise_bank(self) -> tuple[np.ndarray, np.ndarray]:
        """Positive and negative parts (uint8) of the rounded noise, drawn once (~20 ms)."""
        if self._bank is None:
            rng = np.random.default_rng([*self.seed, 2**32 - 1])
            shape = (self.height + BANK_ROWS, 2 * self.width + 4 * BANK_PAIRS)
            std = np.empty(shape[1], np.float32)
            std[0::2] = self.settings.noise_y_dn   # Y0, Y1
            std[1::2] = self.settings.noise_uv_dn  # U, V
            n = np.rint(rng.standard_normal(shape, dtype=np.float32) * std)
            self._bank = (np.clip(n, 0, 255).astype(np.uint8), np.clip(-n, 0, 255).astype(np.uint8))
        return self._bank
