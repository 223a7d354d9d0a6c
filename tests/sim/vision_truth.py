"""Ground truth for the detector tests: field points in a robot's ground frame."""
from __future__ import annotations

import math

from sim.field import post_centre_x, post_centre_y


def in_robot_frame(world, robot_id: str, x: float, y: float) -> tuple[float, float]:
    """(x, y) of a field point in the robot's ground frame (below the torso, x along its heading)."""
    rx, ry, yaw = world.torso_pose(robot_id)
    c, s = math.cos(yaw), math.sin(yaw)
    return (x - rx) * c + (y - ry) * s, -(x - rx) * s + (y - ry) * c


def posts(world) -> dict[str, tuple[float, float]]:
    """The +x goal's posts as a robot facing it sees them: "left" (y > 0) and "right"."""
    x, y = post_centre_x(world.field), post_centre_y(world.field)
    return {"left": (x, y), "right": (x, -y)}
