"""A robot's main loop, as on the NAO: every 10 ms each module ticks in order
(GameFSM → BodyFSM → HeadFSM → Motion in the paper's Fig. 1; today Motion is what exists).

A module is anything with `tick()`; modules read the hardware only through the `Body` and
`Camera` ports and talk to each other only through the robot's blackboard.
"""
from __future__ import annotations

from typing import Protocol

from runtime.ports import Body, Camera
from runtime.shm import Blackboard


class Module(Protocol):
    def tick(self) -> None: ...


class RobotRuntime:
    def __init__(self, robot_id: str, body: Body, camera: Camera, blackboard: Blackboard | None = None):
        self.robot_id = robot_id
        self.body = body
        self.camera = camera
        self.blackboard = blackboard
        self.modules: list[Module] = []

    def add(self, module: Module) -> Module:
        self.modules.append(module)
        return module

    def tick(self) -> None:
        for module in self.modules:
            module.tick()
