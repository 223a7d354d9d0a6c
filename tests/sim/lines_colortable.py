"""A colortable for the line and spot detector tests: the shipped default table once h-v4's
`sim.colortable_training.default_colortable()` exists, otherwise one trained here from the
simulator's ground truth (a few views of the `single` scene), built once per test session."""
from __future__ import annotations

import functools

import numpy as np

from runtime.vision.labels import Label
from runtime.vision.train import samples_from_yuyv, train
from sim.ground_truth import PixelClass, PixelClasses

BITS = {PixelClass.BACKGROUND: 0, PixelClass.FIELD: Label.FIELD, PixelClass.LINE: Label.WHITE,
        PixelClass.BALL: Label.ORANGE, PixelClass.GOAL: Label.YELLOW, PixelClass.ROBOT: 0,
        PixelClass.TEAM_BLUE: Label.ROBOT_BLUE, PixelClass.TEAM_RED: Label.PINK}
# (x, y, yaw_deg, head pitch deg): views with lines near and far, the circle and a goal
VIEWS = [(0.0, 0.0, 0.0, 10.0), (3.0, 1.5, 0.0, 20.0), (-3.5, -2.2, 200.0, 15.0), (2.9, 0.4, -20.0, 0.0)]


@functools.lru_cache(maxsize=1)
def line_test_colortable():
    try:
        from sim.colortable_training import default_colortable  # h-v4's shipped table
        return default_colortable()
    except ImportError:
        pass
    from sim.world import World
    ys, us, vs, cs = [], [], [], []
    with World("single") as w:
        classes = PixelClasses(w.model)
        for x, y, yaw, pitch in VIEWS:
            place(w, "blue1", x, y, yaw, pitch)
            for cam in ("top", "bottom"):
                yy, uu, vv, cc = samples_from_yuyv(w.camera_yuyv("blue1", cam), classes.render(w, "blue1", cam))
                ys.append(yy), us.append(uu), vs.append(vv), cs.append(cc)
    return train(np.concatenate(ys), np.concatenate(us), np.concatenate(vs), np.concatenate(cs),
                 {int(k): int(b) for k, b in BITS.items()}, seed=0).colortable


def place(world, robot_id: str, x: float, y: float, yaw_deg: float, head_pitch_deg: float = 0.0,
          head_yaw_deg: float = 0.0) -> None:
    """Stand a robot at a field pose with its head at the given angles (held by the servos)."""
    world.place_robot(robot_id, x, y, yaw_deg, joints_deg={"HeadPitch": head_pitch_deg, "HeadYaw": head_yaw_deg})
    world.step(5)
