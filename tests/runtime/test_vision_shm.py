"""Frames and label images through a real vcm.image segment; tools summarise the byte buffers."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from runtime.shm import SHM_DIR, Blackboard, TableReader, segment_name
from runtime.shm.cli import app
from runtime.shm.tables import LABEL_A_BYTES, LABEL_B_BYTES, VCM_IMAGE, YUYV_BYTES
from runtime.vision.colortable import LUT_SIZE
from runtime.vision.label import label_a, label_b
from runtime.vision.shm_image import image_from_values, publish_image

ROOT = Path(__file__).resolve().parents[2]

READER = """
import hashlib, json, sys
from runtime.shm import attach
from runtime.vision.shm_image import image_from_values
img = image_from_values(attach("blue1", "vcm.image", sys.argv[1]).read())
print(json.dumps({"w": img.width, "h": img.height, "shapes": [img.yuyv.shape, img.label_a.shape, img.label_b.shape],
                  "sha": [hashlib.sha256(a.tobytes()).hexdigest() for a in (img.yuyv, img.label_a, img.label_b)]}))
"""


@pytest.fixture
def ns():
    name = f"v{os.getpid()}-{uuid.uuid4().hex[:8]}"
    yield name
    for f in os.listdir(SHM_DIR):
        if f.startswith(f"tl.{name}."):
            os.unlink(os.path.join(SHM_DIR, f))


def frame(width: int, height: int, seed: int):
    rng = np.random.default_rng(seed)
    yuyv = rng.integers(0, 256, (height, 2 * width), dtype=np.uint8)
    lut = rng.integers(0, 128, LUT_SIZE, dtype=np.uint8)
    a = label_a(yuyv, lut)
    return yuyv, a, label_b(a)


def sha(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def test_buffer_sizes_are_the_top_cameras():
    assert (YUYV_BYTES, LABEL_A_BYTES, LABEL_B_BYTES) == (614400, 76800, 4800)
    for name, n in (("yuyv", YUYV_BYTES), ("labelA", LABEL_A_BYTES), ("labelB", LABEL_B_BYTES)):
        f = VCM_IMAGE.field(name)
        assert f.dtype == "|u1" and f.shape == (n,) and f.is_buffer
    assert not VCM_IMAGE.field("headAngles").is_buffer


def test_full_frames_round_trip_through_a_real_segment_to_another_process(ns):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with Blackboard("blue1", ns, ["vcm.image"]) as bb:
        for (w, h), select in (((640, 480), 0), ((320, 240), 1)):     # the bottom frame after the top one
            yuyv, a, b = frame(w, h, w)
            publish_image(bb["vcm.image"], yuyv, a, b, select=select, time=12.5, headAngles=(0.1, -0.2))
            out = subprocess.run([sys.executable, "-c", READER, ns], capture_output=True, text=True, env=env,
                                 timeout=60)
            assert out.returncode == 0, out.stderr
            doc = json.loads(out.stdout)
            assert (doc["w"], doc["h"]) == (w, h)
            assert doc["shapes"] == [[h, 2 * w], [h // 2, w // 2], [h // 8, w // 8]]
            assert doc["sha"] == [sha(yuyv), sha(a), sha(b)]
            # And in this process through a read-only reader.
            with TableReader(segment_name(ns, "blue1", "vcm.image")) as r:
                values = r.read()
                img = image_from_values(values)
                np.testing.assert_array_equal(img.yuyv, yuyv)
                np.testing.assert_array_equal(img.label_a, a)
                np.testing.assert_array_equal(img.label_b, b)
                assert values["select"] == select and values["time"] == 12.5 and values["scaleB"] == 4
                np.testing.assert_array_equal(values["headAngles"], [0.1, -0.2])
                np.testing.assert_array_equal(r.read_field("labelB")[:b.size], b.ravel())


def test_publish_refuses_mismatched_images(ns):
    yuyv, a, b = frame(320, 240, 1)
    with Blackboard("blue1", ns, ["vcm.image"]) as bb:
        with pytest.raises(ValueError, match=r"label A of a 320x240 frame must be \(120, 160\)"):
            publish_image(bb["vcm.image"], yuyv, a[:-2], b)
        with pytest.raises(ValueError, match=r"vcm.image.yuyv: \(960, 1280\) needs 1228800 bytes"):
            big = np.zeros((960, 1280), np.uint8)
            publish_image(bb["vcm.image"], big, np.zeros((480, 320), np.uint8), np.zeros((120, 80), np.uint8))
        with pytest.raises(ValueError, match="holds no image yet"):
            image_from_values(bb["vcm.image"].read())


def test_touchline_shm_get_summarises_byte_buffers(ns):
    runner = CliRunner()
    yuyv, a, b = frame(640, 480, 2)
    with Blackboard("blue1", ns, ["vcm.image"]) as bb:
        publish_image(bb["vcm.image"], yuyv, a, b, count=7)
        r = runner.invoke(app, ["get", "blue1", "vcm.image", "--ns", ns])
        assert r.exit_code == 0, r.output
        assert len(r.stdout) < 5000                                      # not 600 KB of numbers
        line = next(x for x in r.stdout.splitlines() if x.strip().startswith("yuyv[614400]"))
        assert "<uint8[614400], 614400 bytes; --full prints them>" in line
        assert any(x.strip().startswith("count") and x.strip().endswith("7") for x in r.stdout.splitlines())
        doc = json.loads(runner.invoke(app, ["get", "blue1", "vcm.image", "--ns", ns, "--json"]).stdout)
        assert doc["fields"]["labelA"] == {"buffer": True, "dtype": "uint8", "shape": [76800], "bytes": 76800}
        assert doc["fields"]["width"] == 640
        full = json.loads(runner.invoke(app, ["get", "blue1", "vcm.image.labelB", "--ns", ns, "--json", "--full"]).stdout)
        assert full["fields"]["labelB"] == b.ravel().tolist()
        text_full = runner.invoke(app, ["get", "blue1", "vcm.image.labelB", "--ns", ns, "--full"]).stdout
        assert len(text_full) > 4800 and "bytes;" not in text_full
