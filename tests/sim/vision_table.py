"""The detector tests' frames: what a robot's camera delivers, labelled with the shipped default
colortable (configs/vision/colortable.raw, sim.colortable_training.default_colortable)."""
from __future__ import annotations

from runtime.vision.frame import VisionFrame
from runtime.vision.head_transform import HeadTransform
from sim.colortable_training import default_colortable


def frame(world, robot_id: str, camera: str) -> VisionFrame:
    """The labelled frame `robot_id`'s `camera` delivers now, with its measured HeadTransform."""
    robot = world.robots[robot_id]
    return VisionFrame.make(camera, world.time_s, robot.image_yuyv(camera), default_colortable(),
                            HeadTransform.measure(robot, robot, camera))


def place(world, robot_id: str, x: float, y: float, yaw_deg: float, head_pitch_deg: float = 0.0,
          head_yaw_deg: float = 0.0) -> None:
    """Stand a robot at a field pose with its head at the given angles (held by the servos)."""
    world.place_robot(robot_id, x, y, yaw_deg, joints_deg={"HeadPitch": head_pitch_deg, "HeadYaw": head_yaw_deg})
    world.step(5)
