"""The only ways the runtime touches hardware: `Body`, `Camera` and `Network`.

`sim/` implements them on MuJoCo (and real UDP sockets for `Network`, sim/network.py); a real NAO
platform would implement them on the DCM, V4L2 and its own UDP sockets. Every value is a fresh numpy array (callers may keep or modify it). Units are in the
names: radians, rad/s, m/s², kg (FSRs, as NAOqi reports them), metres, seconds.
Joint vectors are 22 long, in `runtime.nao.JOINT_NAMES` order.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Imu:
    gyro_rad_s: np.ndarray  # (3,) angular rate about torso x, y, z
    acc_m_s2: np.ndarray  # (3,) specific force in the torso frame (reads +g up at rest)
    angle_rad: np.ndarray  # (2,) fused torso roll (AngleX) and pitch (AngleY)


@dataclass(frozen=True)
class CameraInfo:
    name: str  # "top" or "bottom"
    width: int
    height: int
    fov_x_rad: float
    fov_y_rad: float
    focal_px: float  # pinhole focal length in pixels at this resolution
    pose_in_head: np.ndarray  # (4, 4) camera body frame (x forward, z up) in the HeadPitch frame


class Body(ABC):
    """Joints, stiffness and the robot's sensors and LEDs, read and written once per 10 ms tick."""

    @abstractmethod
    def time_s(self) -> float:
        """Robot clock (the only clock the runtime may use)."""

    @abstractmethod
    def joint_positions_rad(self) -> np.ndarray: ...

    @abstractmethod
    def joint_commands_rad(self) -> np.ndarray:
        """The last position command per joint."""

    @abstractmethod
    def set_joint_commands_rad(self, q: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Command positions; `mask` (22 bools) selects which joints take the new value."""

    @abstractmethod
    def stiffness(self) -> np.ndarray: ...

    @abstractmethod
    def set_stiffness(self, s: np.ndarray | float, mask: np.ndarray | None = None) -> None:
        """Stiffness 0..1 per joint (0 = limp)."""

    @abstractmethod
    def imu(self) -> Imu: ...

    @abstractmethod
    def fsr_kg(self) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) foot force sensors, each (4,) in the UPenn order FL, RL, FR, RR."""

    @abstractmethod
    def sonar_m(self) -> tuple[float, float]:
        """(left, right) first-echo distance; the maximum range when nothing is seen."""

    @abstractmethod
    def chest_button(self) -> bool: ...

    @abstractmethod
    def bumpers(self) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) foot bumpers, each (2,) booleans (outer, inner)."""

    @abstractmethod
    def battery(self) -> tuple[float, float]:
        """(charge 0..1, current in A)."""

    @abstractmethod
    def set_leds(self, name: str, rgb: np.ndarray) -> None:
        """Set an LED group ('chest', 'foot_left', 'foot_right', 'ears_left', ...)."""


class Camera(ABC):
    """Top and bottom head cameras delivering YUYV 4:2:2 like the NAO's V4L2 devices."""

    @abstractmethod
    def info(self, name: str) -> CameraInfo: ...

    @abstractmethod
    def image_yuyv(self, name: str) -> np.ndarray:
        """(height, width * 2) uint8: Y0 U Y1 V per pixel pair, as the NAO camera delivers."""


class Network(ABC):
    """The robot's UDP network: GameController packets now, team messages later (#16).

    Both calls return at once: the robot's loops must never wait for the network."""

    @abstractmethod
    def receive(self, port: int) -> list[tuple[bytes, tuple[str, int]]]:
        """Datagrams that arrived for this robot on UDP `port` since the last call, oldest first, with the
        sender's (host, port). Never blocks."""

    @abstractmethod
    def send(self, data: bytes, address: tuple[str, int]) -> None:
        """Send one datagram (never blocks; errors are counted, not raised)."""
