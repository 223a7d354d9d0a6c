"""The simulator's side of the blackboard: it plays the NAO's DCM.

Attached to a world by its owner (`ShmPublisher(world, namespace)`), it writes each robot's
`dcm.sensor` and `dcm.actuator` tables after every tick, reset and restore (as UPenn's NaoQi
module does every 10 ms) and the ground truth in `dcm.gps` (Webots' GPS), so that any process
(`touchline shm`, the dashboard, the robot's own software) can read a running simulation.

Writes: dcm.sensor, dcm.actuator, dcm.gps.
Reads: the world's `SensorState`, servo state, devices and ground truth.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from runtime.nao import NUM_JOINTS
from runtime.shm import Blackboard
from sim.robot import motor_current_a

if TYPE_CHECKING:
    from sim.world import World

SIM_TABLES = ("dcm.sensor", "dcm.actuator", "dcm.gps")
READS: tuple[str, ...] = ()
WRITES = SIM_TABLES
ECHOES = 10


class ShmPublisher:
    """The DCM tables of every robot of `world` in `namespace`, kept current until `close()`."""

    def __init__(self, world: "World", namespace: str):
        self.world = world
        self.namespace = namespace
        self.boards: list[Blackboard] = []
        try:
            # process mode: the robots' processes own dcm.actuator and sim/procs/host.py writes dcm.sensor
            self.tables = SIM_TABLES if world.scene.scene.robots != "process" else ("dcm.gps",)
            for rid in world.robot_ids:
                self.boards.append(Blackboard(rid, namespace, self.tables))
        except BaseException:
            self.close()
            raise
        world.state_listeners.append(self.publish)
        self.publish(world)

    def publish(self, world: "World | None" = None) -> None:
        w = self.world
        sensed = w.sensors
        t = sensed.time_s
        applied_q, applied_s = w.servo.applied()
        current = motor_current_a(sensed.torque)
        ball = w.ball_position()
        for k, (rid, board) in enumerate(zip(w.robot_ids, self.boards)):
            robot = w.robots[rid]
            left_bumper, right_bumper = robot.bumpers()
            charge, battery_current = robot.battery()
            if "dcm.sensor" not in board:
                self._gps(rid, board, t, ball)
                continue
            us = np.full((2, ECHOES), w.robot_config.sonar.max_range_m)
            us[:, 0] = sensed.sonar[k]
            board["dcm.sensor"].write_many({
                "time": t, "count": sensed.tick,
                "position": sensed.q[k], "command": applied_q[k],
                "imuAngle": sensed.angle[k], "imuAcc": sensed.acc[k], "imuGyr": sensed.gyro[k],
                "hardness": applied_s[k], "current": current[k],
                "button": float(robot.chest_button()),
                "bumperLeft": left_bumper.astype(float), "bumperRight": right_bumper.astype(float),
                "fsrLeft": sensed.fsr[k, 0], "fsrRight": sensed.fsr[k, 1],
                "usLeft": us[0], "usRight": us[1],
                "batteryCharge": charge, "batteryCurrent": -battery_current,
            })
            leds = robot.leds
            board["dcm.actuator"].write_many({
                "time": t, "count": sensed.tick,
                "position": applied_q[k], "hardness": w.servo.stiffness[k],
                "command": w.servo.command[k], "velocity": np.zeros(NUM_JOINTS),
                "ledChest": leds["chest"], "ledFootLeft": leds["foot_left"], "ledFootRight": leds["foot_right"],
                "ledFaceLeft": leds["face_left"], "ledFaceRight": leds["face_right"],
                "ledEarsLeft": leds["ears_left"], "ledEarsRight": leds["ears_right"],
            })
            self._gps(rid, board, t, ball)

    def _gps(self, rid: str, board: Blackboard, t: float, ball: np.ndarray) -> None:
        pose = self.world.torso_pose(rid)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        rel = ball - np.array([pose[0], pose[1], 0.0])
        board["dcm.gps"].write_many({
            "time": t, "pose": pose, "ball": ball,
            "ballRel": np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], rel[2]]),
        })

    def close(self) -> None:
        if self.publish in self.world.state_listeners:
            self.world.state_listeners.remove(self.publish)
        for board in self.boards:
            board.close()
        self.boards = []

    def __enter__(self) -> "ShmPublisher":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
