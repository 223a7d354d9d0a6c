"""Camera rendering: ms per frame for the top (640x480) and bottom (320x240) cameras,
RGB only and RGB + conversion to YUYV, in the 10-robot default scene.

The conversion is timed three ways on the same rendered frame: `sim.camera.rgb_to_yuyv`
(OpenCV, what the robots get), the fixed-point numpy version it replaced (kept here as the
reference, "before"), and OpenCV's one-call RGB2YUV_YUYV, which is studio range (Y 16..235)
and so not used, shown for scale.
"""
import time

import cv2
import numpy as np

from sim.camera import rgb_to_yuyv
from harness import bench_world
from sim.camera_model import CameraModel
from sim.robot_config import CameraSettings


QUICK = None  # no robot software runs here: nothing to inject a fault into (tests/server/test_bench_faults.py)


def rgb_to_yuyv_numpy(rgb: np.ndarray) -> np.ndarray:
    """The numpy conversion sim/camera.py had before OpenCV: fixed-point BT.601 full range
    (coefficients x 256), chroma from the pair's mean colour, within 1 of the exact value."""
    h, w, _ = rgb.shape
    c = rgb.reshape(h, w // 2, 2, 3).astype(np.int32)
    out = np.empty((h, w // 2, 4), dtype=np.int32)
    for k in (0, 1):
        out[..., 2 * k] = (77 * c[:, :, k, 0] + 150 * c[:, :, k, 1] + 29 * c[:, :, k, 2] + 128) >> 8
    pair = c[:, :, 0] + c[:, :, 1]  # twice the mean colour
    out[..., 1] = (-43 * pair[..., 0] - 85 * pair[..., 1] + 128 * pair[..., 2] + (128 << 9) + 256) >> 9
    out[..., 3] = (128 * pair[..., 0] - 107 * pair[..., 1] - 21 * pair[..., 2] + (128 << 9) + 256) >> 9
    return np.clip(out, 0, 255).astype(np.uint8).reshape(h, w * 2)


def rgb_to_yuyv_opencv_studio(rgb: np.ndarray) -> np.ndarray:
    h, w, _ = rgb.shape
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV_YUYV).reshape(h, 2 * w)


def _ms_per_call(fns, arg, frames: int) -> list[float]:
    """Mean ms per call of each function, the calls interleaved so that all see the same load."""
    for fn in fns:
        fn(arg)  # warm up (allocations, OpenCV dispatch) outside the timing
    total = [0.0] * len(fns)
    for _ in range(frames):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn(arg)
            total[k] += time.perf_counter() - t0
    return [t / frames * 1000 for t in total]


def run(frames: int = 100) -> str:
    """Milliseconds per frame for the top and bottom cameras (RGB, and the conversion to YUYV)."""
    figures = {}
    with bench_world("default") as world:
        world.step(10)
        for cam in ("top", "bottom"):
            world.render_camera("blue2", cam)  # create the renderer outside the timing
            t0 = time.perf_counter()
            for _ in range(frames):
                rgb = world.render_camera("blue2", cam)
            rgb_ms = (time.perf_counter() - t0) / frames * 1000
            yuyv_ms, numpy_ms, studio_ms = _ms_per_call(
                (rgb_to_yuyv, rgb_to_yuyv_numpy, rgb_to_yuyv_opencv_studio), rgb, frames)
            diff = int(np.abs(rgb_to_yuyv(rgb).astype(int) - rgb_to_yuyv_numpy(rgb)).max())
            h, w, _ = rgb.shape
            print(f"render {cam:6s} {w}x{h}: {rgb_ms:6.2f} ms/frame RGB, +{yuyv_ms:5.2f} ms to YUYV "
                  f"(OpenCV; numpy before: {numpy_ms:5.2f} ms, {numpy_ms / yuyv_ms:4.1f}x; max difference {diff}; "
                  f"OpenCV one-call studio range: {studio_ms:4.2f} ms)")
            # what the robot's camera delivers: the camera model (exposure, gain, white balance,
            # noise) and the YUYV packing, at UPenn's defaults and with two controls moved
            model_ms = []
            for settings in ({}, {"exposure": 200, "white_balance_rgb": (1.1, 1.0, 0.9)}):
                model = CameraModel(CameraSettings(**settings), w, h)
                model.capture(rgb)  # the noise bank is drawn once
                t0 = time.perf_counter()
                for k in range(frames):
                    model.capture(rgb, frame=k)
                model_ms.append((time.perf_counter() - t0) / frames * 1000)
            print(f"render {cam:6s} {w}x{h}: camera model to YUYV {model_ms[0]:5.2f} ms at the defaults, "
                  f"{model_ms[1]:5.2f} ms with exposure and white balance moved")
            figures[cam] = (rgb_ms + yuyv_ms, yuyv_ms, numpy_ms, max(model_ms))
    return (f"render render_top_ms={figures['top'][0]:.2f} render_bottom_ms={figures['bottom'][0]:.2f} "
            f"yuyv_top_ms={figures['top'][1]:.2f} yuyv_bottom_ms={figures['bottom'][1]:.2f} "
            f"yuyv_numpy_top_ms={figures['top'][2]:.2f} yuyv_numpy_bottom_ms={figures['bottom'][2]:.2f} "
            f"camera_model_top_ms={figures['top'][3]:.2f} camera_model_bottom_ms={figures['bottom'][3]:.2f}")


if __name__ == "__main__":
    print(run())
