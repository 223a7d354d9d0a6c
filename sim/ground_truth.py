"""What each pixel of a robot's camera image really shows, from MuJoCo's segmentation rendering.

    classes = PixelClasses(world.model)               # geom id -> class, built once
    seg = classes.render(world, "blue1", "top")       # (H, W) uint8 class per pixel

Classes: background (the hall, nets, anything unnamed), field (carpet), line, ball, goal (posts,
crossbar and frame), robot (any part of a NAO), and the two team markers (the torso of a blue or
a red robot). The colortable trainer turns these into label bits, and the vision benchmark
judges detections against them. Rendering uses the calling thread's renderers
(sim.camera.Renderers), so call it on the thread that renders that world's cameras.
"""
from __future__ import annotations

import enum

import mujoco
import numpy as np

from sim.camera import Renderers


class PixelClass(enum.IntEnum):
    BACKGROUND = 0
    FIELD = 1
    LINE = 2
    BALL = 3
    GOAL = 4
    ROBOT = 5
    TEAM_BLUE = 6  # a blue robot's torso (its team colour)
    TEAM_RED = 7   # a red robot's torso


def geom_class(name: str) -> PixelClass:
    """The class of a geom by its name in the world (see sim.field and sim.world for the names)."""
    if name == "carpet":
        return PixelClass.FIELD
    if name.startswith("line_"):
        return PixelClass.LINE
    if name == "ball":
        return PixelClass.BALL
    if name.startswith("goal_"):
        return PixelClass.BACKGROUND if "_net_" in name else PixelClass.GOAL
    robot, _, part = name.partition("/")
    if part:
        if part == "Torso":
            return PixelClass.TEAM_BLUE if robot.startswith("blue") else PixelClass.TEAM_RED
        return PixelClass.ROBOT
    return PixelClass.BACKGROUND


class PixelClasses:
    """Per-pixel ground truth of camera images for one compiled world model."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        # index by geom id + 1: segmentation reports -1 for the background
        self.table = np.array([PixelClass.BACKGROUND] + [geom_class(model.geom(g).name) for g in range(model.ngeom)],
                              dtype=np.uint8)

    def classify(self, segmentation: np.ndarray) -> np.ndarray:
        """(H, W, 2) MuJoCo segmentation (object id, object type) -> (H, W) uint8 classes."""
        ids, types = segmentation[..., 0], segmentation[..., 1]
        geom = np.where(types == int(mujoco.mjtObj.mjOBJ_GEOM), ids, -1)
        return self.table[geom + 1]

    def render(self, world, robot_id: str, camera: str, renderers: Renderers | None = None) -> np.ndarray:
        """(H, W) classes of what `robot_id`'s `camera` sees now, at the camera's resolution."""
        cams = world.robot_config.cameras
        w, h = (cams.top_width, cams.top_height) if camera == "top" else (cams.bottom_width, cams.bottom_height)
        renderer = (renderers or world.renderers).get(w, h)
        renderer.update_scene(world.data, camera=world.camera_ids[(robot_id, camera)],
                              scene_option=(renderers or world.renderers).scene_option)
        renderer.enable_segmentation_rendering()
        try:
            seg = renderer.render()
        finally:
            renderer.disable_segmentation_rendering()
        return self.classify(seg)
