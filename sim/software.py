"""The robots' software on the simulated robots, built in one place.

    software = install_software(world, namespace)   # every robot of the world runs its software
    software["blue2"].motion.request("walk"); software["blue2"].motion.set_velocity(0.2, 0, 0)
    software.take("blue2", player.tick)             # a trial drives the robot for a while ...
    software.give_back("blue2")                     # ... and hands it back to its software
    software.restart("blue2", walk_params=p)        # fresh motion and walk (revives a faulted robot)
    software.close()                                # before world.close()

`build_software` is the one factory: it makes a robot's runtime (today the motion state machine
with the walk plugged in) on a robot's `Body`/`Camera` ports. `install_software` makes it the
world's controller of each robot (its main loop, ticked by `World.step`). The server, the walk
tuner, the keyframe trials, `touchline run`, the benches and the tests all go through here.

With a namespace, each robot gets a blackboard with its mcm and gcm tables in it, so the
dashboard and `touchline shm` see the motion and walk state beside the DCM tables; without one
(benches, tests) the software runs without shared memory.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from runtime.motion import motion as motion_module, walk as walk_module
from runtime.motion.motion import Motion
from runtime.motion.walk import Walk
from runtime.motion.walk_params import WalkParams
from runtime.robot import RobotRuntime
from runtime.shm import Blackboard
from sim.robot import SimRobot
from sim.world import World

# the tables the robot's modules declare they write, created on its blackboard
SOFTWARE_TABLES = tuple(dict.fromkeys(motion_module.WRITES + walk_module.WRITES))


@dataclass
class RobotSoftware:
    runtime: RobotRuntime
    motion: Motion
    walk: Walk
    blackboard: Blackboard | None


def build_software(robot: SimRobot, blackboard: Blackboard | None = None,
                   walk_params: WalkParams | None = None) -> RobotSoftware:
    """A robot's software: its main loop with the motion module, the walk plugged into motion."""
    walk = Walk(robot, blackboard, params=walk_params)
    motion = Motion(robot, blackboard, walk=walk)
    runtime = RobotRuntime(robot.robot_id, robot, robot, blackboard)
    runtime.add(motion)
    return RobotSoftware(runtime, motion, walk, blackboard)


class InstalledSoftware:
    """Every robot's software on one world, as the world's controllers."""

    def __init__(self, world: World, namespace: str | None = None, walk_params: WalkParams | None = None,
                 robots: list[str] | None = None):
        self.world = world
        self.namespace = namespace
        self._robots: dict[str, RobotSoftware] = {}
        self._taken: set[str] = set()
        try:
            for rid in robots if robots is not None else world.robot_ids:
                board = Blackboard(rid, namespace, SOFTWARE_TABLES, reclaim=False) if namespace else None
                self._robots[rid] = build_software(world.robots[rid], board, walk_params)
                world.controllers[rid] = self._robots[rid].runtime.tick
        except BaseException:
            self.close()
            raise

    # a read-only mapping of robot id -> RobotSoftware
    def __getitem__(self, rid: str) -> RobotSoftware:
        return self._robots[rid]

    def __contains__(self, rid: object) -> bool:
        return rid in self._robots

    def __iter__(self) -> Iterator[str]:
        return iter(self._robots)

    def __len__(self) -> int:
        return len(self._robots)

    def get(self, rid: str, default=None):
        return self._robots.get(rid, default)

    def items(self):
        return self._robots.items()

    def values(self):
        return self._robots.values()

    def running(self, rid: str) -> bool:
        """True while the robot's own software is its controller (not stopped by a fault, not taken)."""
        return rid in self._robots and self.world.controllers.get(rid) == self._robots[rid].runtime.tick

    def take(self, rid: str, controller: Callable[[], None] | None = None) -> None:
        """Stop the robot's software and let `controller` (or nothing: the servos hold) drive it."""
        self._taken.add(rid)
        self.world.controllers.pop(rid, None)
        if controller is not None:
            self.world.controllers[rid] = controller

    def give_back(self, rid: str) -> None:
        """The robot's software drives it again (a no-op if it was never taken)."""
        if rid in self._taken:
            self._taken.discard(rid)
            self.world.controllers[rid] = self._robots[rid].runtime.tick

    def restart(self, rid: str, walk_params: WalkParams | None = None) -> RobotSoftware:
        """Fresh software on the same blackboard (as after a scene load), as the robot's controller:
        also revives software that a fault stopped."""
        old = self._robots[rid]
        new = build_software(self.world.robots[rid], old.blackboard, walk_params)
        self._robots[rid] = new
        self._taken.discard(rid)
        self.world.controllers[rid] = new.runtime.tick
        return new

    def close(self) -> None:
        for rid, s in self._robots.items():
            if self.world.controllers.get(rid) == s.runtime.tick:
                del self.world.controllers[rid]
            if s.blackboard is not None:
                s.blackboard.close()
        self._robots.clear()

    def __enter__(self) -> "InstalledSoftware":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def install_software(world: World, namespace: str | None = None, walk_params: WalkParams | None = None,
                     robots: list[str] | None = None) -> InstalledSoftware:
    """Every robot of `world` (or those named) runs its software from the next tick on."""
    return InstalledSoftware(world, namespace, walk_params, robots)


def close_software(software: InstalledSoftware) -> None:
    software.close()
