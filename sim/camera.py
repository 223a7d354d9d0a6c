"""Offscreen rendering of the robots' head cameras, and the NAO's YUYV 4:2:2 pixel format.

MuJoCo renderers are bound to the thread that made them (EGL), so each thread keeps its own,
one per resolution, and switches cameras in `update_scene` (cheaper than one per camera).
"""
from __future__ import annotations

import threading

import cv2
import mujoco
import numpy as np


def rgb_to_yuyv(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (H, 2W) uint8 YUYV: Y0 U Y1 V per horizontal pixel pair.

    BT.601 full range (as JPEG and V4L2 webcams use: Y = 0.299 R + 0.587 G + 0.114 B, U and V
    centred on 128), chroma from the pair's mean colour; within 1 of the exact value. OpenCV
    does the arithmetic: luma per pixel (RGB2GRAY has the BT.601 weights), the pair means by a
    2:1 linear resize (exactly the rounded mean of the two pixels), their chroma by RGB2YCrCb,
    and `merge` packs the four planes. (OpenCV's own RGB2YUV_YUYV packs in one call but in
    studio range, Y 16..235, which would change every pixel value.)
    """
    h, w = rgb.shape[:2]
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb_to_yuyv needs an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    if w % 2:
        raise ValueError(f"YUYV needs an even image width, got {w}")
    rgb = np.ascontiguousarray(rgb)
    y0, y1 = cv2.split(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).reshape(h, w // 2, 2))
    pair = cv2.resize(rgb, (w // 2, h), interpolation=cv2.INTER_LINEAR)  # mean colour of each pair
    _, cr, cb = cv2.split(cv2.cvtColor(pair, cv2.COLOR_RGB2YCrCb))
    return cv2.merge([y0, cb, y1, cr]).reshape(h, 2 * w)


def yuyv_to_rgb(yuyv: np.ndarray) -> np.ndarray:
    """(H, 2W) YUYV -> (H, W, 3) RGB, for looking at camera images (the inverse of `rgb_to_yuyv`,
    BT.601 full range; OpenCV's YUV2RGB_YUYV would read it as studio range)."""
    h, w2 = yuyv.shape
    w = w2 // 2
    y0, u, y1, v = cv2.split(np.ascontiguousarray(yuyv).reshape(h, w // 2, 4))
    y = cv2.merge([y0, y1]).reshape(h, w)
    cr = cv2.resize(v, (w, h), interpolation=cv2.INTER_NEAREST)  # each pair's chroma on both pixels
    cb = cv2.resize(u, (w, h), interpolation=cv2.INTER_NEAREST)
    return cv2.cvtColor(cv2.merge([y, cr, cb]), cv2.COLOR_YCrCb2RGB)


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
