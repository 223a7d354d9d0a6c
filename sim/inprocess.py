"""The robots' software run in this process, as the world's controllers (lockstep, the default).

`sim.software` is the entry point (`install_software` picks this or sim/procs by the scene's
`robots`); its docstring says how the two loops, team play and perception are put together.
`InstalledSoftware` is also the base of sim/procs/host.py's `ProcessSoftware`."""
from __future__ import annotations

import itertools
import os

import numpy as np
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from runtime.motion import motion as motion_module, walk as walk_module
from runtime.motion.motion import Motion
from runtime.motion.walk import Walk
from runtime.motion.walk_params import WalkParams
from runtime.behaviour.behaviour import Behaviour
from runtime.cognition import Cognition, PerceptSource
from runtime.gamecontroller.receiver import GameControl, load_receiver_params
from runtime.team.params import TeamParams, load_team_params
from runtime.team.roles import DEFAULT_ROLE
from runtime.team.team import Team
from runtime.world.field_map import FieldMap
from runtime.world.world_model import BLUE, RED, WorldModel
from runtime.robot import RobotRuntime
from runtime.shm import Blackboard
from sim.robot import SimRobot
from sim.world import World

READS: tuple[str, ...] = ()
WRITES = ("gcm.fsm", "gcm.team")  # gcm.fsm created for behaviour before Motion (gcm.game/team: the GameControl
# receiver); gcm.team.role: the player number's role for a robot without team play

SPL_TEAMS = {"blue": 25, "red": 26}  # SPL team numbers when the scene gives none (UPenn's was 25)

# the tables the robot's modules declare they write, created on its blackboard
SOFTWARE_TABLES = tuple(dict.fromkeys(motion_module.WRITES + walk_module.WRITES))


_private = itertools.count()
COGNITION_PERIOD = 3  # ticks between GameController updates of a robot without a cognition loop (33 Hz)


@dataclass
class RobotSoftware:
    runtime: RobotRuntime
    motion: Motion
    walk: Walk
    blackboard: Blackboard | None
    cognition: Cognition | None = None
    perception: str = "off"
    behaviour: Behaviour | None = None  # Game, Body and Head FSMs (`.fsms`), when the scene asks for it
    gamecontrol: GameControl | None = None  # GameController packets and buttons -> gcm (with a blackboard)
    team: Team | None = None  # team play (robots with behaviour): in the cognition loop after the world model
    controller: Callable[[], None] = field(default=None, repr=False)  # the world controller: both loops


class Loops:
    """A robot's world controller: on every `period`-th tick of the world's grid (before the main
    loop of that tick) its GameController receiver and then its cognition loop (UPenn's
    run_cognition: GameControl.update() every frame), its main loop on every tick."""

    def __init__(self, world: World, main: Callable[[], None], cognition: Cognition | None = None,
                 gamecontrol: GameControl | None = None, period: int | None = None):
        self.world = world
        self.main = main
        self.cognition = cognition
        self.gamecontrol = gamecontrol
        self.period = period or (cognition.period_ticks if cognition is not None else COGNITION_PERIOD)

    def __call__(self) -> None:
        if self.world.tick % self.period == 0:
            if self.gamecontrol is not None:
                self.gamecontrol.update()
            if self.cognition is not None:
                self.cognition.update()
        self.main()


def build_software(robot: SimRobot, blackboard: Blackboard | None = None,
                   walk_params: WalkParams | None = None, perception: str = "off",
                   percepts: PerceptSource | None = None, field: FieldMap | None = None,
                   seed: int = 0, behaviour: bool = False, network=None,
                   team_number: int | None = None, gc_port: int | None = None,
                   return_port: int | None = None, team_port: int | None = None,
                   team_host: str | None = None, team_params: TeamParams | None = None,
                   behaviour_params=None) -> RobotSoftware:
    """A robot's software: its main loop with the motion module, the walk plugged into motion;
    with `perception` "vision" or "oracle" (then `percepts` is the source) its cognition loop too,
    on the same blackboard, with the world model on `field` (its pose filter seeded by
    (`seed`, robot index)); with `behaviour` the Game, Body and Head FSMs run before motion in
    the main loop (they need perception). With a blackboard the robot's GameController receiver
    writes gcm.game/gcm.team: from packets on `network` (a runtime.ports.Network, e.g. a
    sim.network.UdpHub's port, with the hub's `gc_port`/`return_port`) for SPL team
    `team_number`, or with no network in UPenn's Webots mode (playing from the start; the
    buttons change it). With `behaviour` and a blackboard, team play (runtime/team) runs in the
    cognition loop after the world model, sending to (`team_host`, `team_port`: the hub's port of
    the robot's team, by default 10000 + team number) and receiving there.
    `behaviour_params`: the behaviour's parameters (an object with `player`, `goalie`, `head`
    parameter sets, or one of them; None: the configs/behaviour files)."""
    if perception not in ("off", "vision", "oracle"):
        raise ValueError(f"{robot.robot_id}: perception must be off, vision or oracle, got {perception!r}")
    if perception == "oracle" and percepts is None:
        raise ValueError(f"{robot.robot_id}: perception 'oracle' needs a percept source")
    if behaviour and perception == "off":
        raise ValueError(f"{robot.robot_id}: behaviour needs perception 'oracle' or 'vision'")
    if behaviour and "gcm.fsm" not in blackboard:
        blackboard.create("gcm.fsm")  # before Motion, which writes its state there when it exists
    walk = Walk(robot, blackboard, params=walk_params)
    motion = Motion(robot, blackboard, walk=walk)
    runtime = RobotRuntime(robot.robot_id, robot, robot, blackboard)
    cognition = None
    plays = None
    gamecontrol = None
    if blackboard is not None:
        returns = {18: return_port} if return_port else None
        gamecontrol = GameControl(robot.robot_id, robot, blackboard, network,
                                  SPL_TEAMS[robot.team] if team_number is None else team_number,
                                  0 if robot.team == "blue" else 1, robot.number, load_receiver_params(),
                                  port=gc_port or 3838, return_ports=returns)
    if perception != "off":
        if field is None:
            raise ValueError(f"{robot.robot_id}: a cognition loop needs the field map for its world model")
        world = WorldModel(robot.robot_id, robot, blackboard, field,
                           rng=np.random.default_rng([seed, robot.index, 14]),
                           color=BLUE if robot.team == "blue" else RED, player=robot.number)
        team = None
        if behaviour and blackboard is not None:
            number = SPL_TEAMS[robot.team] if team_number is None else team_number
            team = Team(robot.robot_id, robot, blackboard, network, team_number=number, player=robot.number,
                        color=0 if robot.team == "blue" else 1, params=team_params or load_team_params(),
                        field_length_m=2.0 * field.half_length_m, host=team_host, port=team_port)
        cognition = Cognition(robot.robot_id, robot, robot, blackboard,
                              percepts=percepts if perception == "oracle" else None, world=world, team=team)
    if blackboard is not None and "gcm.team" in blackboard and (cognition is None or cognition.team is None):
        # no team play: the player number's role (2 attacker, ...), as behaviour would assume it
        blackboard["gcm.team"].write(role=float(DEFAULT_ROLE.get(robot.number, 0)))
    if behaviour:
        plays = runtime.add(Behaviour(robot.robot_id, robot, blackboard, motion, params=behaviour_params,
                                      rng=np.random.default_rng([seed, robot.index, 15])))
    runtime.add(motion)
    return RobotSoftware(runtime, motion, walk, blackboard, cognition, perception, plays, gamecontrol,
                         cognition.team if cognition is not None else None, runtime.tick)


def oracle_source(world: World, robot_id: str) -> PerceptSource:
    """The ground-truth percept source of a robot (sim/oracle.py)."""
    from sim.oracle import OracleSource  # ray casts and ground truth: only where a scene asks for it

    return OracleSource(world, robot_id).percepts


class InstalledSoftware:
    """Every robot's software on one world, as the world's controllers."""

    def __init__(self, world: World, namespace: str | None = None, walk_params: WalkParams | None = None,
                 robots: list[str] | None = None, network=None, teams: dict[str, int] | None = None,
                 behaviour_params: dict[str, object] | None = None):
        self.world = world
        self.behaviour_params = dict(behaviour_params or {})  # robot id -> its behaviour's parameters
        self.namespace = namespace
        self.network = network  # a sim.network.UdpHub, polled at the start of every tick, or None
        self.teams = dict(SPL_TEAMS if teams is None else teams)
        if network is not None:
            world.before_tick.append(self._poll_network)
        self._robots: dict[str, RobotSoftware] = {}
        self._taken: set[str] = set()
        self._private_ns: str | None = None
        self.field_map = FieldMap.from_config(world.field)
        self.team_params = load_team_params()
        self.team_ports: dict[str, int] = {}   # "blue"/"red" -> the hub's port for that team's messages
        try:
            if network is not None:
                self._listen_team_ports(robots)
            for rid in robots if robots is not None else world.robot_ids:
                perception = world.scene.perception_of(rid)
                ns = namespace
                if ns is None and perception != "off":
                    ns = self._private_namespace()
                board = Blackboard(rid, ns, SOFTWARE_TABLES, reclaim=False) if ns else None
                self._robots[rid] = self._build(rid, board, walk_params, perception)
                world.controllers[rid] = self._robots[rid].controller
        except BaseException:
            self.close()
            raise

    def _listen_team_ports(self, robots: list[str] | None) -> None:
        """The hub listens on each playing team's port (10000 + team number; if another program or
        game holds it, any free port: the number is not part of the game's result), for that team's
        robots only, with the scene's [network] impairment on it."""
        scene = self.world.scene
        ids = robots if robots is not None else self.world.robot_ids
        impairment = scene.network
        rng = np.random.default_rng([scene.scene.seed, 16])  # the network's own draws: the same seed, the same drops
        for colour in ("blue", "red"):
            mates = [rid for rid in ids if self.world.robots[rid].team == colour and scene.behaviour_of(rid)]
            if not mates:
                continue
            wanted = self.team_params.port_base + self.teams[colour]
            port = self.network.listen(wanted, robots=mates, name=f"team {colour}")  # busy: a free one
            self.team_ports[colour] = port
            self.network.impair(port, None if impairment.perfect else impairment, rng)

    def _poll_network(self, world: World) -> None:
        """A world hook at the start of every tick: the datagrams that arrived go to the robots
        (team messages on an impaired port when their simulated delay is over)."""
        self.network.poll(world.time_s)

    def _private_namespace(self) -> str:
        if self._private_ns is None:
            self._private_ns = f"private{os.getpid()}-{next(_private)}"
        return self._private_ns

    def _build(self, rid: str, board: Blackboard | None, walk_params: WalkParams | None,
               perception: str) -> RobotSoftware:
        percepts = oracle_source(self.world, rid) if perception == "oracle" else None
        robot = self.world.robots[rid]
        hub = self.network
        software = build_software(robot, board, walk_params, perception, percepts,
                                  field=self.field_map, seed=self.world.scene.scene.seed,
                                  behaviour=self.world.scene.behaviour_of(rid),
                                  network=hub.port(rid) if hub is not None else None,
                                  team_number=self.teams[robot.team],
                                  gc_port=hub.gc_port if hub is not None else None,
                                  return_port=getattr(hub, "return_port", None) if hub is not None else None,
                                  team_port=self.team_ports.get(robot.team),
                                  team_host=(None if hub is None or hub.bind_host in ("0.0.0.0", "")
                                             else hub.bind_host),
                                  team_params=self.team_params,
                                  behaviour_params=self.behaviour_params.get(rid))
        if software.cognition is not None or software.gamecontrol is not None:
            software.controller = Loops(self.world, software.runtime.tick, software.cognition,
                                        software.gamecontrol)
        return software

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
        return rid in self._robots and self.world.controllers.get(rid) == self._robots[rid].controller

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
            self.world.controllers[rid] = self._robots[rid].controller

    def restart(self, rid: str, walk_params: WalkParams | None = None) -> RobotSoftware:
        """Fresh software on the same blackboard (as after a scene load), as the robot's controller:
        also revives software that a fault stopped."""
        old = self._robots[rid]
        new = self._build(rid, old.blackboard, walk_params, old.perception)
        self._robots[rid] = new
        self._taken.discard(rid)
        self.world.controllers[rid] = new.controller
        return new

    def close(self) -> None:
        if self._poll_network in self.world.before_tick:
            self.world.before_tick.remove(self._poll_network)
        for rid, s in self._robots.items():
            if self.world.controllers.get(rid) == s.controller:
                del self.world.controllers[rid]
            if s.blackboard is not None:
                s.blackboard.close()
        self._robots.clear()

    def __enter__(self) -> "InstalledSoftware":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
