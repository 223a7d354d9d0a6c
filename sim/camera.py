"""Offscreen rendering of the robots' head cameras, and the NAO's YUYV 4:2:2 pixel format.

MuJoCo renderers are bound to the thread that made them (EGL), so each thread keeps its own,
one per resolution, and switches cameras in `update_scene` (cheaper than one per camera).
"""
from __future__ import annotations

import threading

import cv2
import mujoco
import numpy as np


# BT.601 full range (as JPEG and V4L2 webcams use), as cv2.transform matrices with offsets
RGB_TO_YUV = np.array([[0.299, 0.587, 0.114, 0.0],
                       [-0.168736, -0.331264, 0.5, 128.0],
                       [0.5, -0.418688, -0.081312, 128.0]])
YUV_TO_RGB = np.array([[1.0, 0.0, 1.402, -1.402 * 128],
                       [1.0, -0.344136, -0.714136, (0.344136 + 0.714136) * 128],
                       [1.0, 1.772, 0.0, -1.772 * 128]])


def _check_rgb(rgb: np.ndarray) -> np.ndarray:
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb_to_yuyv needs an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    if rgb.shape[1] % 2:
        raise ValueError(f"YUYV needs an even image width, got {rgb.shape[1]}")
    return np.ascontiguousarray(rgb)


def pack_yuyv(yuv: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3) uint8 per-pixel Y U V -> (H, 2W) YUYV: Y per pixel (from `y`, an (H, W) plane,
    if given), U and V the rounded mean of each horizontal pair (a 2:1 linear resize is exactly
    that), packed by one `mixChannels`."""
    h, w = yuv.shape[:2]
    pair = cv2.resize(yuv, (w // 2, h), interpolation=cv2.INTER_LINEAR)
    out = np.empty((h, w // 2, 4), np.uint8)
    if y is None:  # sources: yuv as 6 channels per pair (Y0 U0 V0 Y1 U1 V1), then pair (Y U V)
        cv2.mixChannels([np.ascontiguousarray(yuv).reshape(h, w // 2, 6), pair], [out], [0, 0, 3, 2, 7, 1, 8, 3])
    else:  # sources: y as 2 channels per pair (Y0 Y1), then pair (Y U V)
        cv2.mixChannels([np.ascontiguousarray(y).reshape(h, w // 2, 2), pair], [out], [0, 0, 1, 2, 3, 1, 4, 3])
    return out.reshape(h, 2 * w)


def rgb_to_yuyv(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (H, 2W) uint8 YUYV: Y0 U Y1 V per horizontal pixel pair.

    BT.601 full range (as JPEG and V4L2 webcams use: Y = 0.299 R + 0.587 G + 0.114 B, U and V
    centred on 128), chroma the mean of the pair's two pixels; within 1 of the exact value.
    OpenCV does the arithmetic: one `transform` to per-pixel YUV, then `pack_yuyv`. (OpenCV's
    own RGB2YUV_YUYV packs in one call but in studio range, Y 16..235, which would change every
    pixel value.) About 0.7 ms for 640×480.
    """
    return pack_yuyv(cv2.transform(_check_rgb(rgb), RGB_TO_YUV))


def yuyv_to_rgb(yuyv: np.ndarray) -> np.ndarray:
    """(H, 2W) YUYV -> (H, W, 3) RGB, for looking at camera images (the inverse of `rgb_to_yuyv`,
    BT.601 full range, each pair's chroma on both pixels; OpenCV's YUV2RGB_YUYV would read it as
    studio range). About 0.5 ms for 640×480."""
    h, w2 = yuyv.shape
    w = w2 // 2
    yuv = np.empty((h, w, 3), np.uint8)
    cv2.mixChannels([np.ascontiguousarray(yuyv).reshape(h, w // 2, 4)], [yuv.reshape(h, w // 2, 6)],
                    [0, 0, 1, 1, 3, 2, 2, 3, 1, 4, 3, 5])
    return cv2.transform(yuv, YUV_TO_RGB)


class Renderers:
    """Per-thread, per-resolution mujoco.Renderer cache for one model."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self._local = threading.local()
        self._all: list[mujoco.Renderer] = []
        self._lock = threading.Lock()
        # what a camera sees: no sensor rays, sites or other debug drawing
        self.scene_option = mujoco.MjvOption()
        self.scene_option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = False

    def get(self, width: int, height: int) -> mujoco.Renderer:
        cache = getattr(self._local, "cache", None)
        if cache is None:
            cache = self._local.cache = {}
        r = cache.get((width, height))
        if r is None:
            r = cache[(width, height)] = mujoco.Renderer(self.model, height=height, width=width)
            with self._lock:
                self._all.append(r)
        return r

    def render(self, data: mujoco.MjData, camera_id: int, width: int, height: int) -> np.ndarray:
        r = self.get(width, height)
        r.update_scene(data, camera=camera_id, scene_option=self.scene_option)
        return r.render()

    def close(self) -> None:
        """Close the renderers made by the calling thread (others must close their own)."""
        cache = getattr(self._local, "cache", None) or {}
        for r in cache.values():
            r.close()
            with self._lock:
                self._all.remove(r)
        cache.clear()
