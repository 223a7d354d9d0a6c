"""The detectors' shared contract: a labelled frame and rejections that say which check failed."""
import numpy as np

from runtime.vision.frame import SCALE_B, VisionFrame, check
from runtime.vision.head_transform import HeadTransform
from runtime.vision.labels import Label
from runtime.nao import NUM_JOINTS
from runtime.ports import CameraInfo


def test_a_failed_check_is_recorded_with_its_value_and_limit():
    rejected = []
    assert not check(rejected, "ball", "fill rate", 0.21, ">=", 0.35, (1, 2, 3, 4))
    assert check(rejected, "ball", "area", 10, ">=", 6, (0, 0, 1, 1))
    assert not check(rejected, "goal", "aspect ratio", 20.0, "in", (2.5, 15.0), (0, 0, 1, 1))
    assert not check(rejected, "ball", "height", float("nan"), "<=", 0.2, (0, 0, 1, 1))  # NaN never passes
    assert [r.text() for r in rejected] == ["fill rate 0.21 < 0.35", "aspect ratio 20 outside [2.5, 15]",
                                            "height nan > 0.2"]
    assert rejected[0].box == (1.0, 2.0, 3.0, 4.0) and rejected[0].detector == "ball"


def test_a_frame_carries_both_label_images_and_the_colour_counts():
    lut = np.zeros(1 << 18, np.uint8)
    lut[(200 >> 2) << 12 | (100 >> 2) << 6 | (200 >> 2)] = Label.ORANGE
    yuyv = np.zeros((480, 1280), np.uint8)
    yuyv[100:120:2, 400:440:4] = 200  # Y0 of 10 rows x 10 pairs
    yuyv[100:120:2, 401:440:4] = 100  # U
    yuyv[100:120:2, 403:440:4] = 200  # V
    info = CameraInfo("top", 640, 480, 1.064, 0.831, 545.6, np.eye(4))
    transform = HeadTransform.from_measurements(info, np.zeros(NUM_JOINTS), np.zeros(2))
    frame = VisionFrame.make("top", 1.5, yuyv, lut, transform)
    assert frame.size_a == (320, 240) and frame.label_b.shape == (240 // SCALE_B, 320 // SCALE_B)
    assert frame.counts[Label.ORANGE] == 100
    assert frame.label_a[50, 100] == Label.ORANGE and frame.label_b[50 // 4, 100 // 4] == Label.ORANGE
