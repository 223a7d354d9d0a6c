"""The quick score of the colortable tool: the vision bench's scenes and matching on a few seeded scenes, so a
table that sees the ball and the posts scores above one that sees nothing, and the same table scores the same."""
import numpy as np
import pytest

from runtime.vision.colortable import LUT_SIZE
from server.vision_score import QuickScore
from sim.colortable_training import default_colortable


@pytest.fixture(scope="module")
def quick():
    q = QuickScore(scenes=10, seed=0)
    q.build()
    return q


def test_the_shipped_table_scores_and_an_empty_one_finds_nothing(quick):
    shipped = quick.score(default_colortable().lut)
    empty = quick.score(np.zeros(LUT_SIZE, np.uint8))
    assert shipped["frames"] == 20 and shipped["counts"]["balls_visible"] > 0
    assert shipped["ball_recall"] > 0.5 and shipped["ball_precision"] > 0.5
    assert empty["ball_recall"] == 0.0 and empty["ball_precision"] is None and empty["counts"]["ball_detections"] == 0
    assert empty["post_recall"] in (0.0, None)


def test_a_table_without_orange_loses_the_ball_but_keeps_the_posts(quick):
    lut = default_colortable().lut.copy()
    lut[(lut & 1) != 0] = 0
    s, shipped = quick.score(lut), quick.score(default_colortable().lut)
    assert s["ball_recall"] == 0.0 and s["post_recall"] == shipped["post_recall"]
    again = quick.score(default_colortable().lut)
    assert {k: v for k, v in again.items() if k != "score_s"} == {k: v for k, v in shipped.items() if k != "score_s"}
