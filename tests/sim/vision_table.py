"""A colortable for the detector tests: the shipped one (sim.colortable_training, h-v4's) when it
exists, else one trained here from the simulator's ground truth (a few frames of the default
scene, ~3 s), built once per test session."""
from __future__ import annotations

import functools

import numpy as np

from runtime.vision.colortable import Colortable
from runtime.vision.frame import VisionFrame
from runtime.vision.head_transform import HeadTransform
from runtime.vision.labels import Label


@functools.lru_cache(maxsize=1)
def colortable() -> Colortable:
    try:
        from sim.colortable_training import default_colortable
    except ImportError:
        return _trained()
    return default_colortable()


def _trained() -> Colortable:
    from runtime.vision.train import samples_from_yuyv, train
    from sim.ground_truth import PixelClass as P
    from sim.ground_truth import PixelClasses
    from sim.world import World

    parts = []
    with World("default") as w:
        classes = PixelClasses(w.model)
        for rid, (bx, by) in (("blue2", (0.5, 0.3)), ("blue2", (1.5, -0.5)), ("blue1", (-3.5, 0.2)),
                              ("red2", (1.0, 0.5)), ("blue4", (0.0, 0.8))):
            w.move_ball(bx, by)
            w.step(2)
            for cam in ("top", "bottom"):
                parts.append(samples_from_yuyv(w.camera_yuyv(rid, cam), classes.render(w, rid, cam).astype(np.int16)))
    bits = {P.FIELD: Label.FIELD, P.LINE: Label.WHITE, P.BALL: Label.ORANGE, P.GOAL: Label.YELLOW,
            P.TEAM_BLUE: Label.ROBOT_BLUE, P.TEAM_RED: Label.PINK, P.ROBOT: 0, P.BACKGROUND: 0}
    y, u, v, c = (np.concatenate([p[i] for p in parts]) for i in range(4))
    return train(y, u, v, c, {int(k): int(b) for k, b in bits.items()}, source="tests/sim/vision_table.py").colortable


def frame(world, robot_id: str, camera: str) -> VisionFrame:
    """The labelled frame `robot_id`'s `camera` delivers now, with its measured HeadTransform."""
    robot = world.robots[robot_id]
    return VisionFrame.make(camera, world.time_s, robot.image_yuyv(camera), colortable(),
                            HeadTransform.measure(robot, robot, camera))
