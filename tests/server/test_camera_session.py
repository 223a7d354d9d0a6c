"""The dashboard's camera images are the robot's camera frames (through its camera model)."""
import time
import uuid

import numpy as np

from sim.camera import yuyv_to_rgb
from server.session import Session


def test_dashboard_images_are_the_frames_the_robot_gets():
    s = Session("dim", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
    try:
        key = ("blue1", "top")
        s.camera_demand = {key: 30.0}
        deadline = time.time() + 60
        while key not in s.images and time.time() < deadline:
            time.sleep(0.02)
        img = s.images[key]
        s.camera_demand = {}
        tick, frame = s.call(lambda w: (w.tick, w.robots["blue1"].image_yuyv("top")))
        assert img.tick == tick  # paused: the same tick, so the same noise
        assert img.yuyv is not None and img.yuyv.shape == (480, 1280)
        # rendered by another thread's renderer from a copy of the state: the same pixels
        assert np.abs(img.yuyv.astype(int) - frame).mean() < 0.01
        assert np.array_equal(img.rgb, yuyv_to_rgb(img.yuyv))
        assert img.rgb.mean() < 60  # the dim hall, as the robot sees it
    finally:
        s.close()
