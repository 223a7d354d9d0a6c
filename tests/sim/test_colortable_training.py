"""The default colortable (trained from sim ground truth) labels fresh scenes as their ground truth says.

The quality check uses the shipped configs/vision/colortable.raw (no training here) on scenes
with seeds below 10_000, which training never uses, in normal and in dim.toml's light. It counts
the label-A cells whose pixel (row 2r, pixel 2c: the Y the table is looked up with) is inside
its ground-truth class (not on a 1-pixel class border, where colours are mixed); the figures of
all cells are printed too (pytest -s).
"""
import numpy as np
import pytest

from runtime.vision.colortable import LUT_SIZE
from runtime.vision.label import label_a
from runtime.vision.labels import FIELD, ORANGE, PINK, ROBOT_BLUE, WHITE, YELLOW
from sim.colortable_training import (CLASS_BITS, DEFAULT_PATH, HALL, IGNORED, TRAIN_BITS, TRAIN_SEED_MIN,
                                     class_bits, default_colortable, random_scene, scene_frames,
                                     train_colortable, training_mask, truth)
from sim.ground_truth import PixelClass as P
from sim.scene import load_scene

BARS = {  # class: (label bit, least share of its interior cells carrying the bit)
    "ball": (P.BALL, ORANGE, 0.95), "field": (P.FIELD, FIELD, 0.95), "line": (P.LINE, WHITE, 0.80),
    "goal": (P.GOAL, YELLOW, 0.90),
    # not issue bars: the team markers, measured 0.80 (blue) under a strongly warm light (seed 101's tint b 0.62)
    "blue torso": (P.TEAM_BLUE, ROBOT_BLUE, 0.75), "red torso": (P.TEAM_RED, PINK, 0.90),
}
MAX_ORANGE_ELSEWHERE = 0.005


def test_classes_map_to_label_bits():
    classes = np.array([[P.BACKGROUND, P.FIELD, P.LINE, P.BALL, P.GOAL, P.ROBOT, P.TEAM_BLUE, P.TEAM_RED, HALL]], np.uint8)
    assert class_bits(classes).tolist() == [[0, FIELD, WHITE, ORANGE, YELLOW, 0, ROBOT_BLUE, PINK, 0]]
    assert set(CLASS_BITS) == set(P) | {HALL}
    assert P.ROBOT not in TRAIN_BITS and HALL not in TRAIN_BITS and TRAIN_BITS[P.BACKGROUND] == 0
    assert truth(classes).tolist() == [[0, 1, 2, 3, 4, 5, 6, 7, 0]]


def test_training_drops_class_borders_and_mixed_yuyv_pairs():
    c = np.full((8, 12), P.FIELD, np.uint8)
    c[2:6, 4:8] = P.BALL          # a 4x4 ball: only its 2x2 core is not next to field
    c[:, 11] = P.LINE             # a line one pixel wide in the last column, paired with a field pixel
    m = training_mask(c)
    assert m.dtype == np.int16
    assert (m == P.BALL).sum() == 4 and (m[3:5, 5:7] == P.BALL).all()
    assert not (m == P.LINE).any()                                  # every line pixel is a border
    assert (m[:, 10] == IGNORED).all()                              # and the field pixel sharing its U, V
    assert (m[0, :3] == P.FIELD).all()                              # the image edge is no border
    assert (m[1:7, 3] == IGNORED).all() and m[0, 3] == P.FIELD      # the 8-neighbourhood of the ball
    # a YUYV pair of two classes is dropped even where no 3x3 border would drop it
    pair = np.array([[P.FIELD, P.BALL]] * 3, np.uint8)
    assert (training_mask(pair, edge_px=0) == IGNORED).all()
    assert (training_mask(c, edge_px=0)[2:6, 4:8] == P.BALL).all()


def test_training_seeds_are_never_benchmark_seeds():
    with pytest.raises(ValueError, match="10000"):
        train_colortable(1, 1, seed=9999)
    assert TRAIN_SEED_MIN == 10_000
    assert random_scene(3) == random_scene(3) and random_scene(3) != random_scene(4)
    assert "train-10000" in default_colortable().meta.source  # the shipped table came from training seeds


def test_the_shipped_table_is_a_full_upenn_table_and_cached():
    assert DEFAULT_PATH.stat().st_size == LUT_SIZE
    t = default_colortable()
    assert t is default_colortable()
    assert set(t.meta.classes) == {"orange", "yellow", "field", "white", "robot_blue", "pink"}


def _measure(scenes, frames=3):
    table = default_colortable()
    hit = {name: [0, 0, 0, 0] for name in BARS}  # interior hits, interior cells, all hits, all cells
    orange = [0, 0]
    for scene in scenes:
        for fr in scene_frames(scene, frames):
            la = label_a(fr.yuyv, table)
            classes = truth(fr.classes)
            gt = classes[::2, ::2]
            inner = training_mask(classes)[::2, ::2] != IGNORED
            for name, (cls, bit, _) in BARS.items():
                has = (la & bit) != 0
                m = gt == cls
                h = hit[name]
                h[0] += int(has[m & inner].sum()); h[1] += int((m & inner).sum())
                h[2] += int(has[m].sum()); h[3] += int(m.sum())
            orange[0] += int(((la & ORANGE) != 0)[gt != P.BALL].sum()); orange[1] += int((gt != P.BALL).sum())
    return hit, orange


@pytest.mark.parametrize("light", ["normal", "dim"])
def test_label_a_agrees_with_ground_truth_on_fresh_scenes(light):
    scenes = [random_scene(s) for s in (101, 102, 103, 104)]
    if light == "dim":
        scenes = [s.model_copy(update={"lighting": load_scene("dim").lighting}) for s in scenes]
    hit, orange = _measure(scenes)
    report = {name: (f"{h[0] / max(h[1], 1):.4f} of {h[1]} inside", f"{h[2] / max(h[3], 1):.4f} of {h[3]} all")
              for name, h in hit.items()}
    print(light, report, f"orange elsewhere {orange[0] / orange[1]:.5f}")
    for name, (_, _, bar) in BARS.items():
        h = hit[name]
        assert h[1] >= 50, f"too few {name} pixels in the test frames ({h[1]}) to judge"
        assert h[0] / h[1] >= bar, f"{light}: {name}: {h[0] / h[1]:.3f} of its cells carry its label (bar {bar})"
    assert orange[0] / orange[1] < MAX_ORANGE_ELSEWHERE
