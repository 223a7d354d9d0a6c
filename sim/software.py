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

Two loops (DESIGN.md "Two loops, as on the robot"): a robot whose `perception` (scene file,
[scene] or per robot) is not "off" also gets its cognition loop (runtime/cognition.py). Both
loops are that robot's one world controller (`RobotSoftware.controller`), so they interleave
deterministically on the 10 ms grid: on every tick whose number is a multiple of
`period_ticks` (3 for maxFPS 30: ticks 0, 3, 6, ...) cognition runs first, on the world as
sensed at the end of the previous tick (the same moment the main loop's sensors show), then
the main loop. They share only the blackboard: cognition gets the Body/Camera ports and the
blackboard, never Motion or Walk. A fault in either stops both (the world reports it).

Team play (runtime/team): every robot with behaviour runs it in its cognition loop after the world
model. With a hub, InstalledSoftware has it listen on each playing team's port (10000 + team
number, or a free port when another game holds that one; only that team's robots get its
datagrams) with the scene's [network] impairment (drop, delay, jitter, reorder) on simulation time,
its draws from an RNG seeded by the scene seed. A team message sent in tick k is read by the hub's
poll at the start of tick k + 1 (the hub waits for it), so every robot sees it at the same tick in
every run.

Cost, and why perception is "off" by default: rendering a top frame costs ~17 ms and a bottom
one ~8 ms (`touchline bench render`), so vision at 33 Hz alternating cameras costs ~13 ms of
rendering per robot per 30 ms, and ten robots would run the default scene ~5x slower than real
time. So the cognition loop is installed only where a scene asks for it; "oracle" renders
nothing: its percepts come from `sim.oracle.OracleSource(world, robot_id).percepts(camera)`
(ground truth; the runtime never imports sim, this factory passes the callable in).
Without a namespace, robots with perception get a private one (the loops talk only through
shared memory).
"""
from __future__ import annotations

from runtime.motion.walk_params import WalkParams
from sim.inprocess import (COGNITION_PERIOD, SOFTWARE_TABLES, SPL_TEAMS, InstalledSoftware, Loops,  # noqa: F401
                           RobotSoftware, build_software, oracle_source)
from sim.procs.host import ProcessSoftware
from sim.world import World

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()  # the software's tables are written by sim/inprocess.py and sim/procs


def install_software(world: World, namespace: str | None = None, walk_params: WalkParams | None = None,
                     robots: list[str] | None = None, network=None,
                     teams: dict[str, int] | None = None,
                     behaviour_params: dict[str, object] | None = None) -> InstalledSoftware:
    """Every robot of `world` (or those named) runs its software from the next tick on; with
    `network` (a sim.network.UdpHub) their GameController receivers listen on it, for the SPL team
    numbers `teams` ({"blue": 25, "red": 26} when not given); `behaviour_params` maps robot ids
    to their behaviour's parameters (a team with another parameter set). With the scene's
    `robots = "process"` each robot's software runs in its own OS process (sim/procs/host.py)."""
    if world.scene.scene.robots == "process":
        return ProcessSoftware(world, namespace, walk_params, robots, network, teams, behaviour_params)
    return InstalledSoftware(world, namespace, walk_params, robots, network, teams, behaviour_params)


def close_software(software: InstalledSoftware) -> None:
    software.close()
