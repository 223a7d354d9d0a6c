"""A simulated NAO: the runtime's `Body` and `Camera` ports on top of the simulated hardware.

The robot knows no world: it reads its row of the tick's `SensorState` (computed once per tick
for all robots by `World`), commands its joints through the `ServoBank`, and renders its cameras
through a function the world hands it (`capture`: the render through the camera model, as YUYV). Buttons and bumpers are not simulated mechanically: tests
and the dashboard press them through `press_chest_button` / `set_bumpers`.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from runtime.nao import JOINTS, NUM_JOINTS
from runtime.ports import Body, Camera, CameraInfo, Imu
from sim.camera import yuyv_to_rgb
from sim.robot_config import Battery as BatteryConfig
from sim.sensors import SensorState

LED_SIZES = {"chest": 3, "foot_left": 3, "foot_right": 3, "face_left": 24, "face_right": 24,
             "ears_left": 10, "ears_right": 10}
# Mean current of a joint motor working at its nominal (URDF effort) torque; a rough figure that
# makes the battery drain with effort.
NOMINAL_JOINT_CURRENT_A = 0.5
TYPICAL_MOTOR_CURRENT_A = 2.0
EFFORT_NM = np.array([j.effort_nm for j in JOINTS])


class Servos(Protocol):
    """What a robot needs of the servos (sim.servo.ServoBank): per-robot commands and stiffness."""

    command: np.ndarray  # (R, 22)
    stiffness: np.ndarray  # (R, 22)

    def set_command(self, robot: int, q: np.ndarray, mask: np.ndarray | None = None) -> None: ...
    def set_stiffness(self, robot: int, s: np.ndarray | float, mask: np.ndarray | None = None) -> None: ...


def motor_current_a(torque_nm: np.ndarray) -> np.ndarray:
    """Rough motor current per joint from its torque (what the DCM reports and the battery drains)."""
    return NOMINAL_JOINT_CURRENT_A * np.abs(torque_nm) / EFFORT_NM


class SimRobot(Body, Camera):
    def __init__(self, index: int, robot_id: str, team: str, number: int, *,
                 sensors: Callable[[], SensorState], servos: Servos,
                 cameras: dict[str, CameraInfo], capture: Callable[[str], np.ndarray], battery: BatteryConfig):
        self.index = index
        self.robot_id = robot_id
        self.team = team
        self.number = number
        self._sensors = sensors
        self._servos = servos
        self._cameras = cameras
        self._capture = capture
        self._battery_config = battery
        self.reset_devices()

    def reset_devices(self) -> None:
        self._chest_button = False
        self._bumpers = (np.zeros(2, bool), np.zeros(2, bool))
        self.leds = {name: np.zeros(n) for name, n in LED_SIZES.items()}
        self.battery_charge = 1.0
        self.battery_current_a = 0.0

    def device_state(self) -> dict:
        return {"chest": self._chest_button, "bumpers": (self._bumpers[0].copy(), self._bumpers[1].copy()),
                "leds": {k: v.copy() for k, v in self.leds.items()},
                "battery": (self.battery_charge, self.battery_current_a)}

    def restore_device_state(self, st: dict) -> None:
        self._chest_button = st["chest"]
        self._bumpers = (st["bumpers"][0].copy(), st["bumpers"][1].copy())
        self.leds = {k: v.copy() for k, v in st["leds"].items()}
        self.battery_charge, self.battery_current_a = st["battery"]

    # ---------------------------------------------------------------- Body: joints
    def time_s(self) -> float:
        return self._sensors().time_s

    def joint_positions_rad(self) -> np.ndarray:
        return self._sensors().q[self.index].copy()

    def joint_velocities_rad_s(self) -> np.ndarray:
        return self._sensors().dq[self.index].copy()

    def joint_torques_nm(self) -> np.ndarray:
        return self._sensors().torque[self.index].copy()

    def joint_commands_rad(self) -> np.ndarray:
        return self._servos.command[self.index].copy()

    def set_joint_commands_rad(self, q: np.ndarray, mask: np.ndarray | None = None) -> None:
        q = np.asarray(q, dtype=float)
        if q.shape != (NUM_JOINTS,):
            raise ValueError(f"expected {NUM_JOINTS} joint commands, got shape {q.shape}")
        self._servos.set_command(self.index, q, mask)

    def stiffness(self) -> np.ndarray:
        return self._servos.stiffness[self.index].copy()

    def set_stiffness(self, s: np.ndarray | float, mask: np.ndarray | None = None) -> None:
        self._servos.set_stiffness(self.index, s, mask)

    # ---------------------------------------------------------------- Body: sensors
    def imu(self) -> Imu:
        s, k = self._sensors(), self.index
        return Imu(gyro_rad_s=s.gyro[k].copy(), acc_m_s2=s.acc[k].copy(), angle_rad=s.angle[k].copy())

    def fsr_kg(self) -> tuple[np.ndarray, np.ndarray]:
        f = self._sensors().fsr[self.index]
        return f[0].copy(), f[1].copy()

    def sonar_m(self) -> tuple[float, float]:
        left, right = self._sensors().sonar[self.index]
        return float(left), float(right)

    def chest_button(self) -> bool:
        return self._chest_button

    def press_chest_button(self, pressed: bool = True) -> None:
        self._chest_button = bool(pressed)

    def bumpers(self) -> tuple[np.ndarray, np.ndarray]:
        return self._bumpers[0].copy(), self._bumpers[1].copy()

    def set_bumpers(self, left: tuple[bool, bool] = (False, False), right: tuple[bool, bool] = (False, False)) -> None:
        self._bumpers = (np.array(left, bool), np.array(right, bool))

    def battery(self) -> tuple[float, float]:
        return self.battery_charge, self.battery_current_a

    def update_battery(self, dt_s: float) -> None:
        """Drain the battery by this tick's motor currents (called by the world after sensing)."""
        cfg = self._battery_config
        self.battery_current_a = cfg.idle_current_a + float(motor_current_a(self._sensors().torque[self.index]).sum())
        capacity_as = cfg.runtime_min * 60.0 * (cfg.idle_current_a + TYPICAL_MOTOR_CURRENT_A)
        self.battery_charge = max(0.0, self.battery_charge - self.battery_current_a * dt_s / capacity_as)

    def set_leds(self, name: str, rgb: np.ndarray) -> None:
        if name not in self.leds:
            raise KeyError(f"unknown LED group {name!r}; groups are {', '.join(LED_SIZES)}")
        value = np.clip(np.asarray(rgb, dtype=float), 0.0, 1.0)
        self.leds[name] = np.broadcast_to(value, self.leds[name].shape).copy()

    # ---------------------------------------------------------------- Camera
    def info(self, name: str) -> CameraInfo:
        try:
            return self._cameras[name]
        except KeyError:
            raise KeyError(f"unknown camera {name!r}; cameras are {', '.join(self._cameras)}") from None

    def image_yuyv(self, name: str) -> np.ndarray:
        """What the camera delivers: the render through this camera's model (sim.camera_model)."""
        self.info(name)
        return self._capture(name)

    def image_rgb(self, name: str) -> np.ndarray:
        """The delivered frame as RGB, for looking at it (chroma shared by pixel pairs, noise and
        all); the raw render before the camera model is `World.render_camera`."""
        return yuyv_to_rgb(self.image_yuyv(name))
