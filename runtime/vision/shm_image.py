"""A frame and its label images in the vcm.image buffers (runtime/shm/tables.py), and back.

The buffers are sized for the top camera (640×480); a bottom-camera frame (320×240) fills their
start, row-major, and `width`/`height`/`scaleB` say what is in them:

    publish_image(bb["vcm.image"], yuyv, a, b, time=t, headAngles=(yaw, pitch), select=1)
    img = image_from_values(attach("blue1", "vcm.image").read())   # img.yuyv, img.label_a, img.label_b
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from runtime.shm.segment import TableWriter

from .label import check_yuyv

READS = ("vcm.image",)   # image_from_values
WRITES = ("vcm.image",)  # publish_image


@dataclass(frozen=True)
class ImageBuffers:
    width: int       # of the YUYV image, px
    height: int
    scale_b: int
    yuyv: np.ndarray     # (height, 2*width) uint8
    label_a: np.ndarray  # (height/2, width/2)
    label_b: np.ndarray  # (height/2/scale_b, width/2/scale_b)


def _put(view: np.ndarray, image: np.ndarray, name: str) -> None:
    flat = np.ascontiguousarray(image).reshape(-1)
    if flat.size > view.size:
        raise ValueError(f"vcm.image.{name}: {image.shape} needs {flat.size} bytes, the buffer holds {view.size}")
    view[:flat.size] = flat


def publish_image(writer: TableWriter, yuyv: np.ndarray, label_a: np.ndarray, label_b: np.ndarray,
                  scale_b: int = 4, **fields: Any) -> None:
    """Write a frame, its label images and any other vcm.image `fields` in one seqlock section."""
    w, h = check_yuyv(yuyv)
    if label_a.shape != (h // 2, w // 2):
        raise ValueError(f"label A of a {w}x{h} frame must be {(h // 2, w // 2)}, got {label_a.shape}")
    if label_b.shape != (h // 2 // scale_b, w // 2 // scale_b):
        raise ValueError(f"label B must be {(h // 2 // scale_b, w // 2 // scale_b)}, got {label_b.shape}")
    with writer.section():
        _put(writer.view("yuyv"), yuyv, "yuyv")
        _put(writer.view("labelA"), label_a, "labelA")
        _put(writer.view("labelB"), label_b, "labelB")
        writer.write_many(dict(fields, width=w, height=h, scaleB=scale_b))


def image_from_values(values: Mapping[str, Any]) -> ImageBuffers:
    """The images in a vcm.image sample (`TableReader.read()`), cut to their size and shaped."""
    w, h, s = int(values["width"]), int(values["height"]), int(values["scaleB"] or 4)
    if w <= 0 or h <= 0:
        raise ValueError(f"vcm.image holds no image yet (width {w}, height {h})")
    aw, ah = w // 2, h // 2
    return ImageBuffers(
        w, h, s,
        np.asarray(values["yuyv"])[:2 * w * h].reshape(h, 2 * w),
        np.asarray(values["labelA"])[:aw * ah].reshape(ah, aw),
        np.asarray(values["labelB"])[:(aw // s) * (ah // s)].reshape(ah // s, aw // s),
    )
