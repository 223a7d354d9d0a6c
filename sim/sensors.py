"""The simulated sensors' readings of one tick, for every robot of a world at once.

`World` computes a new `SensorState` after each tick (vectorised over robots) and the simulated
robots, the shared-memory publisher and snapshots read it; nothing else carries sensor values.
Arrays are indexed by the robot's index in the world (the order of `World.robot_ids`).
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class SensorState:
    tick: int
    time_s: float
    q: np.ndarray  # (R, 22) joint positions, rad
    dq: np.ndarray  # (R, 22) joint velocities, rad/s
    torque: np.ndarray  # (R, 22) actuator torques, N·m (RHipYawPitch 0: one motor, the left)
    gyro: np.ndarray  # (R, 3) rad/s, with noise
    acc: np.ndarray  # (R, 3) m/s², with noise
    angle: np.ndarray  # (R, 2) fused roll, pitch, rad
    sonar: np.ndarray  # (R, 2) left, right distance, m (clipped to the sonar's range)
    fsr: np.ndarray  # (R, 2, 4) left/right foot, FL RL FR RR, kg

    def copy(self) -> "SensorState":
        return dataclasses.replace(self, **{f.name: getattr(self, f.name).copy()
                                            for f in dataclasses.fields(self) if f.type == "np.ndarray"})

    @classmethod
    def zeros(cls, n_robots: int) -> "SensorState":
        z = np.zeros
        return cls(0, 0.0, z((n_robots, 22)), z((n_robots, 22)), z((n_robots, 22)), z((n_robots, 3)),
                   z((n_robots, 3)), z((n_robots, 2)), z((n_robots, 2)), z((n_robots, 2, 4)))
