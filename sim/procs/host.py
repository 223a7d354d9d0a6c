"""Process mode, the simulator's side: the robots' software in robot processes, in lockstep.

    software = install_software(world)    # with [scene] robots = "process" (or ProcessSoftware(world))
    world.step(100)                       # each tick: sensors out, every robot runs, commands in
    software.stats()                      # per robot: ticks, misses, pid, fault
    software.restart("blue2")             # a new process for a crashed or hung robot
    software.close()                      # no process and no segment stays behind

Layout (`groups`, [scene] robot_groups): the robots are split into that many spawned processes
(contiguous runs in the world's order; 0, the default: one per core the simulator may use, at most
one per robot; as many as robots: one process per robot, the NAO's layout). A process runs its
robots one after another each tick, each on its own blackboard with its own software objects.
Measured on the 10-robot game (2 cores): the robot processes' CPU per tick was 8.4 ms in 10
processes, 5.7 in 2 and 5.3 in 1 (the same software: fewer wake-ups, warmer caches).

Each tick, when the world runs its first robot controller (after the network's poll), the host
writes every robot's `dcm.sensor` (as sim/publish.py does, one block copy per robot) and
`dcm.host` (servo state, network inbox and, with oracle_in = "simulator", on its cognition ticks
the oracle percepts of the camera the robot announced), sends each process `T<tick><robots>`,
runs the tick's physics while they compute, and waits for their `D<tick>`; then each robot's
commands (its process wrote `dcm.actuator`: commands, stiffness, LEDs) are applied and the
datagrams of its `dcm.reply` go on the UDP hub, in controller order.

Oracle percepts (`oracle_in`): "robot" (default): each robot process computes its robots'
percepts itself (sim.oracle.OracleSource on child.MirrorWorld: a copy of the model whose
kinematics the host copies into `dcm.world` once a cognition tick), so the oracle (~3 ms a tick for
ten robots) leaves the simulator's critical path and runs on the robots' cores; "simulator": the
host computes them before it releases a robot and sends them in dcm.host. Both give the
in-process percepts bit for bit.

Slow robots (`policy`): "wait" (default) waits for every robot, so a seed gives the same game as
in-process mode; "skip" waits at most `deadline_ms` per tick, then the tick goes on with the
robot's last commands and the miss is counted (`stats()[rid]["misses"]`, `missed_ticks` in
the fault text when it hangs); the robot's late answer is applied at the tick it arrives. A
process's robots are late together.

Faults: an exception in a robot's software (reported in its process's `D`; the process drops that
robot, whose segments go, and plays on with the others), a process dying (pipe EOF, exit code) or
giving no answer within `hang_timeout_s` (1 s; the process is killed: all its robots fault) make
the robot's controller raise `RobotProcessFault`, so World records it in `world.faults` like any
in-process fault (the referee penalises the robot as crashed) and the others play on.
`restart(rid)` starts a new process for that robot alone. Segments of dead robot processes are
reclaimed at once.

Writes: dcm.sensor, dcm.host (per robot), dcm.world (one, robot name "world"; this process owns
them). Reads: dcm.actuator, dcm.reply.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import time
from collections import deque
from multiprocessing.connection import wait

import numpy as np

from runtime.cognition import CAMERAS
from runtime.shm import Blackboard, ShmError, attach, get_table, reclaim_stale
from sim.procs.child import LED_FIELDS, robot_main
from sim.procs.status import StatusWriter, cpu_seconds
from sim.procs.link import (DROP, DROPPED, HOST_F8, HOST_HEAD, HOST_PAYLOAD_BYTES, KINEMATICS, QUIT, TICK, WORLD_DOUBLES,
                            WORLD_ROBOT, f8_layout, kinematics_doubles, read_numbers, read_reply, write_block)
from sim.robot import motor_current_a
from sim.inprocess import InstalledSoftware, oracle_source
from sim.world import World

READS = ("dcm.actuator", "dcm.reply")
WRITES = ("dcm.sensor", "dcm.host", "dcm.world")  # and pcm.procs, through sim/procs/status.py
HOST_TABLES = ("dcm.sensor", "dcm.host")
SENSOR_F8 = f8_layout(get_table("dcm.sensor"))
ACTUATOR_F8 = f8_layout(get_table("dcm.actuator"))


class RobotProcessFault(RuntimeError):
    """A robot process crashed, hung or its software raised (the world records it as a fault)."""


class _ReadOnlyTable:
    """A robot's table seen from the simulator's process: `view(name)` is a consistent copy."""

    def __init__(self, reader):
        self.reader = reader
        self.schema = reader.schema

    def view(self, name: str, *, writes: bool = False):
        return self.reader.read_field(name)

    def read(self) -> dict:
        return self.reader.read()


class ReaderBoard:
    """The robot's blackboard as its simulator sees it: its process's segments, attached read-only
    when first asked for (again after a restart made new ones), e.g. for the game statistics'
    gcm.team / wcm.robot reads."""

    def __init__(self, robot: str, namespace: str):
        self.robot = robot
        self.namespace = namespace
        self.closed = False
        self._readers: dict = {}

    def _reader(self, key: str):
        r = self._readers.get(key)
        if r is None or not r.is_current():
            if r is not None:
                r.close()
            self._readers[key] = r = attach(self.robot, key, self.namespace)
        return r

    def __contains__(self, key: object) -> bool:
        if self.closed or not isinstance(key, str):
            return False
        try:
            self._reader(key)
        except (ShmError, ValueError):
            return False
        return True

    def __getitem__(self, key: str) -> _ReadOnlyTable:
        return _ReadOnlyTable(self._reader(key))

    def close(self) -> None:
        self.closed = True
        for r in self._readers.values():
            r.close()
        self._readers.clear()


class RobotProcess:
    """The simulator's handle of one robot in a robot process (what `software[rid]` gives in process mode)."""

    behaviour = cognition = gamecontrol = team = None

    def __init__(self, rid: str, index: int, perception: str, board: Blackboard, controller):
        self.robot_id = rid
        self.index = index
        self.perception = perception
        self.board = board          # the host's dcm.sensor / dcm.host of this robot
        self.blackboard = ReaderBoard(rid, board.namespace)  # the robot's own tables, read-only
        self.controller = controller
        self.worker: Worker | None = None   # the process it runs in
        self.slot = 0                       # its position in that process's list
        self.period = 0
        self.oracle = False
        self.next_camera = -1
        self.fresh = False             # a reply not applied yet
        self.result = None             # (dcm.actuator, dcm.reply) blocks of its last answer
        self.fault: str | None = None
        self.traceback = ""
        self.ticks = 0
        self.misses = 0
        self.frames = 0                # cognition ticks it was released for (pcm.procs)
        self.lag = 0.0                 # s from releasing its last answered tick to the answer
        self.readers = {}
        self.pending: dict[int, deque] = {}   # port -> datagrams not yet handed to the process

    @property
    def pid(self) -> int:
        return self.worker.pid if self.worker is not None else 0

    @property
    def alive(self) -> bool:
        return self.worker is not None and self.worker.alive


class Worker:
    """One robot process: the robots it runs (in its slot order) and its lockstep state."""

    def __init__(self, robots: list[RobotProcess]):
        self.robots = robots
        self.proc: mp.Process | None = None
        self.conn = None
        self.pid = 0
        self.busy: int | None = None   # the tick it is working on
        self.released_at = 0.0
        self.released: list[RobotProcess] = []  # the robots of that tick, in the order they run

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.is_alive()

    @property
    def live(self) -> list[RobotProcess]:
        return [p for p in self.robots if p.fault is None and p.worker is self]


class ProcessSoftware(InstalledSoftware):
    """Every robot's software in its own process; the world's controllers drive the lockstep."""

    def __init__(self, world: World, namespace: str | None = None, walk_params=None,
                 robots: list[str] | None = None, network=None, teams: dict[str, int] | None = None,
                 behaviour_params: dict[str, object] | None = None, *, policy: str | None = None,
                 deadline_ms: float | None = None, hang_timeout_s: float = 1.0, start_timeout_s: float = 120.0,
                 groups: int | None = None, oracle_in: str | None = None):
        info = world.scene.scene
        seeing = [rid for rid in (robots or world.robot_ids) if world.scene.perception_of(rid) == "vision"]
        if seeing:
            raise ValueError(f"robots = \"process\" has no camera frames yet (no render workers): "
                             f"{', '.join(seeing)} would run perception \"vision\"; use \"oracle\" or "
                             f"robots = \"inprocess\"")
        self.policy = policy or info.slow_robot
        if self.policy not in ("wait", "skip"):
            raise ValueError(f"slow-robot policy must be wait or skip, got {self.policy!r}")
        self.deadline_s = (deadline_ms if deadline_ms is not None else info.robot_deadline_ms) / 1000.0
        self.hang_timeout_s = hang_timeout_s
        self.groups = groups if groups is not None else info.robot_groups
        if not self.groups:
            self.groups = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        self._workers: list[Worker] = []
        self.start_timeout_s = start_timeout_s
        self.world = world
        self.behaviour_params = dict(behaviour_params or {})
        self.namespace = namespace
        self.network = network
        self.teams = dict(teams) if teams is not None else {"blue": 25, "red": 26}
        self._robots: dict[str, RobotProcess] = {}
        self._taken: set[str] = set()
        self._private_ns = None
        self.walk_params = walk_params
        self.ns = namespace or self._private_namespace()
        from runtime.team.params import load_team_params
        from runtime.world.field_map import FieldMap

        self.field_map = FieldMap.from_config(world.field)
        self.team_params = load_team_params()
        self.team_ports: dict[str, int] = {}
        self._oracles: dict[str, object] = {}
        self.oracle_in = oracle_in or info.oracle_in
        if self.oracle_in not in ("robot", "simulator"):
            raise ValueError(f"oracle_in must be robot or simulator, got {self.oracle_in!r}")
        self._kinematics = None      # dcm.world's writer, when robots compute their own oracle percepts
        self._done_tick = -1
        self._srows = np.zeros((len(world.robot_ids), get_table("dcm.sensor").data_size // 8))
        self._hrow = np.zeros(HOST_HEAD // 8)
        self._order: list[RobotProcess] = []
        self._released: dict = {}
        self._ctx = mp.get_context("spawn")
        self._status = None
        self.closed = False
        if network is not None:
            world.before_tick.append(self._poll_network)
        try:
            if network is not None:
                self._listen_team_ports(robots)
            ids = robots if robots is not None else world.robot_ids
            for rid in ids:
                perception = world.scene.perception_of(rid)
                board = Blackboard(rid, self.ns, HOST_TABLES, reclaim=False)
                p = RobotProcess(rid, world.robot_ids.index(rid), perception, board, None)
                p.controller = self._controller(rid)
                self._robots[rid] = p
                if perception == "oracle" and self.oracle_in == "simulator":
                    self._oracles[rid] = oracle_source(world, rid)
                if network is not None:
                    network.port(rid)
                    p.pending = {port: deque(maxlen=network.inbox_size) for port in network._inboxes[rid]}
                self._write_sensors(p)
                self._write_host(p, None)
            if self.oracle_in == "robot" and any(p.perception == "oracle" for p in self._robots.values()):
                self._kinematics = Blackboard(WORLD_ROBOT, self.ns, ("dcm.world",), reclaim=False)
                self._world_info = self._mirror_info()
                self._write_kinematics()  # what the robots warm their oracles up on
            for group in _groups(list(self._robots.values()), self.groups):
                self._spawn(Worker(group))
            for wk in list(self._workers):
                self._hello(wk)
            for p in self._robots.values():
                world.controllers[p.robot_id] = p.controller
            world.overlap = self
            self._status = StatusWriter(self)   # pcm.procs, for `touchline top`
        except BaseException:
            self.close()
            raise

    # ---- processes ----------------------------------------------------------------------------------

    def _spec(self, p: RobotProcess) -> dict:
        w, rid, hub = self.world, p.robot_id, self.network
        robot = w.robots[rid]
        return {
            "robot_id": rid, "index": p.index, "team": robot.team, "number": robot.number,
            "cameras": {c: robot.info(c) for c in ("top", "bottom")}, "namespace": self.ns,
            "parent_pid": os.getpid(), "tick": w.tick,
            # the in-process twin has a blackboard with a namespace or a cognition loop (sim/software.py)
            "software_board": self.namespace is not None or p.perception != "off",
            "walk_params": self.walk_params, "perception": p.perception, "field": self.field_map,
            "seed": w.scene.scene.seed, "behaviour": w.scene.behaviour_of(rid), "network": hub is not None,
            "ports": list(hub._inboxes[rid]) if hub is not None else [],
            "inbox_size": hub.inbox_size if hub is not None else 64,
            "team_number": self.teams[robot.team], "gc_port": hub.gc_port if hub is not None else None,
            "return_port": getattr(hub, "return_port", None) if hub is not None else None,
            "team_port": self.team_ports.get(robot.team),
            "team_host": None if hub is None or hub.bind_host in ("0.0.0.0", "") else hub.bind_host,
            "team_params": self.team_params, "behaviour_params": self.behaviour_params.get(rid),
            "oracle_in": self.oracle_in,
        }

    def _mirror_info(self) -> dict:
        """What a robot process needs to run OracleSource on its own copy of the model (child.MirrorWorld)."""
        w = self.world
        need = kinematics_doubles(w.model)
        if need > WORLD_DOUBLES:
            raise ValueError(f"oracle_in = \"robot\": the model's kinematics take {need} doubles, dcm.world holds "
                             f"{WORLD_DOUBLES}; use oracle_in = \"simulator\"")
        return {"model": w.model, "field": w.field, "seed": w.scene.scene.seed, "robot_ids": list(w.robot_ids),
                "robot_geom_ids": w.robot_geom_ids, "torso_ids": w.torso_ids, "camera_ids": w.camera_ids,
                "ball_body": w.ball_body,
                "cameras": {rid: {c: w.robots[rid].info(c) for c in ("top", "bottom")} for rid in w.robot_ids}}

    def _write_kinematics(self) -> None:
        """The tick's poses for the robots' own oracles (once a tick, before the first robot that needs them)."""
        w = self.world
        table = self._kinematics["dcm.world"]
        state = table.view("state")
        d, at = w.data, 0
        with table.section():
            for name in KINEMATICS:
                a = getattr(d, name).reshape(-1)
                state[at:at + a.size] = a
                at += a.size
            table.write(tick=float(w.tick), doubles=float(at))

    def _spawn(self, wk: Worker) -> None:
        parent, child = self._ctx.Pipe(duplex=True)
        for k, p in enumerate(wk.robots):
            p.worker, p.slot, p.fault, p.fresh = wk, k, None, False
        names = "+".join(p.robot_id for p in wk.robots)
        world = self._world_info if self._kinematics is not None else None
        proc = self._ctx.Process(target=robot_main, args=([self._spec(p) for p in wk.robots], child, world),
                                 name=f"robot-{names}", daemon=True)
        proc.start()
        child.close()
        wk.proc, wk.conn = proc, parent
        self._workers.append(wk)

    def _hello(self, wk: Worker) -> None:
        first = wk.robots[0].robot_id
        if not wk.conn.poll(self.start_timeout_s):
            self._kill(wk)
            raise RobotProcessFault(f"{first}'s process did not start within {self.start_timeout_s} s")
        try:
            msg = wk.conn.recv_bytes()
        except (EOFError, OSError):
            wk.proc.join(5)
            raise RobotProcessFault(f"{first}'s process exited while starting (exit code "
                                    f"{wk.proc.exitcode})") from None
        if msg[:1] != b"H":
            tick, err, tb, rid = pickle.loads(msg[1:]) if msg[:1] == b"E" else (0, repr(msg[:20]), "", first)
            raise RobotProcessFault(f"{rid}'s process failed to start: {err}\n{tb}")
        hello = pickle.loads(msg[1:])
        wk.pid = hello["pid"]
        for p, h in zip(wk.robots, hello["robots"]):
            p.period, p.oracle, p.next_camera = h["period"], h["oracle"], h["next_camera"]
            p.readers = {t: attach(p.robot_id, t, self.ns) for t in ("dcm.actuator", "dcm.reply")}

    def _kill(self, wk: Worker) -> None:
        if wk.proc is not None and wk.proc.is_alive():
            wk.proc.kill()
        if wk.proc is not None:
            wk.proc.join(5)
        self._drop_link(wk)

    def _drop_link(self, wk: Worker) -> None:
        for p in wk.robots:
            if p.worker is wk:
                self._close_readers(p)
        if wk.conn is not None:
            wk.conn.close()
            wk.conn = None
        if wk in self._workers:
            self._workers.remove(wk)
        try:
            reclaim_stale(self.ns)  # the dead process's segments
        except OSError:
            pass

    @staticmethod
    def _close_readers(p: RobotProcess) -> None:
        for r in p.readers.values():
            r.close()
        p.readers = {}

    def _failed(self, wk: Worker, why: str) -> None:
        """The process is gone or hung: every robot it still ran has the fault `why` ({rid}: the robot's id)."""
        for p in wk.live:
            p.fault = why.format(rid=p.robot_id)
            p.fresh = False
        wk.busy = None
        self._kill(wk)

    def _robot_failed(self, p: RobotProcess, why: str, tb: str = "") -> None:
        """One robot's software raised (its process dropped it) or it broke the lockstep; the
        process's other robots play on; a process left with none is ended."""
        p.fault, p.traceback, p.fresh = why, tb or why, False
        self._close_readers(p)
        wk = p.worker
        if wk is not None and not wk.live:
            self._stop(wk)

    # ---- the tick -------------------------------------------------------------------------------------

    def _controller(self, rid: str):
        def controller() -> None:
            if self._done_tick != self.world.tick:
                self._release()
                if self.world.overlap is not self or self.world.servo.delay_ticks < 1:
                    self._wait()
            if self.world.overlap is not self or self.world.servo.delay_ticks < 1:
                self._apply(self._robots[rid])
        controller.robot_process = rid
        return controller

    def collect(self, world: World) -> list[tuple[str, str, str]]:
        """World.overlap: after this tick's physics, wait for the released robots and apply their
        answers in controller order; [(robot, error, traceback)] of those that failed."""
        self._wait()
        failed = []
        for p in self._order:
            if p.fault is not None:
                failed.append((p.robot_id, p.fault, p.traceback or p.fault))
            else:
                self._apply(p)
        self._order = []
        return failed

    def _sensor_rows(self) -> np.ndarray:
        """Every robot's dcm.sensor block of this tick (float64 rows, SENSOR_F8 says where), as
        sim/publish.py fills it, vectorised over the robots; the fields nobody writes keep their zeros."""
        w, at = self.world, SENSOR_F8
        sensed = w.sensors
        rows = self._srows
        applied_q, applied_s = w.servo.applied()
        rows[:, at["time"]] = sensed.time_s
        rows[:, at["count"]] = sensed.tick
        rows[:, at["position"]] = sensed.q
        rows[:, at["command"]] = applied_q
        rows[:, at["imuAngle"]] = sensed.angle
        rows[:, at["imuAcc"]] = sensed.acc
        rows[:, at["imuGyr"]] = sensed.gyro
        rows[:, at["hardness"]] = applied_s
        rows[:, at["current"]] = motor_current_a(sensed.torque)
        rows[:, at["fsrLeft"]] = sensed.fsr[:, 0]
        rows[:, at["fsrRight"]] = sensed.fsr[:, 1]
        rows[:, at["usLeft"]] = rows[:, at["usRight"]] = w.robot_config.sonar.max_range_m
        rows[:, at["usLeft"].start] = sensed.sonar[:, 0]
        rows[:, at["usRight"].start] = sensed.sonar[:, 1]
        for k, rid in enumerate(w.robot_ids):
            robot = w.robots[rid]
            left_bumper, right_bumper = robot.bumpers()
            charge, battery_current = robot.battery()
            rows[k, at["button"]] = float(robot.chest_button())
            rows[k, at["bumperLeft"]] = left_bumper.astype(float)
            rows[k, at["bumperRight"]] = right_bumper.astype(float)
            rows[k, at["batteryCharge"]] = charge
            rows[k, at["batteryCurrent"]] = -battery_current
        return rows

    def _write_sensors(self, p: RobotProcess, rows: np.ndarray | None = None) -> None:
        """The robot's dcm.sensor: one block copy of its row."""
        row = (self._sensor_rows() if rows is None else rows)[p.index]
        table = p.board["dcm.sensor"]
        doubles = np.asarray(table.float64_block()[0])
        with table.section():
            doubles[:len(row)] = row

    def _write_host(self, p: RobotProcess, payload) -> None:
        w, k, at = self.world, p.index, HOST_F8
        row = self._hrow
        row[at["tick"]] = float(w.tick)
        row[at["command"]] = w.servo.command[k]
        row[at["stiffness"]] = w.servo.stiffness[k]
        row[at["velocity"]] = w.sensors.dq[k]
        row[at["torque"]] = w.sensors.torque[k]
        write_block(p.board["dcm.host"], row, payload, HOST_PAYLOAD_BYTES, f"{p.robot_id}'s tick block")

    def _gather(self, p: RobotProcess) -> None:
        """What the hub delivered to the robot since the last tick, kept until the robot takes a tick."""
        for port, box in p.pending.items():
            box.extend(self.network._take(p.robot_id, port))

    def _release(self) -> None:
        """Start this tick in every running robot process (the simulator's per-tick blocks first),
        process by process in the order of their first robot among the world's controllers."""
        w = self.world
        tick = w.tick
        self._done_tick = tick
        if self._status is not None:
            self._status.update()
        self._order = order = [self._robots[rid] for rid, c in w.controllers.items()
                               if rid in self._robots and c is self._robots[rid].controller]
        if self.network is not None:
            for p in order:
                self._gather(p)
        released = self._released = {}
        now = time.monotonic()
        batches: dict[Worker, list[RobotProcess]] = {}
        poses_out = False
        rows = None
        for p in order:
            if p.fault is None and p.worker is not None:
                batches.setdefault(p.worker, []).append(p)
        for wk, robots in batches.items():
            if wk.busy is not None:
                self._collect(wk, block=False)
            if wk.busy is not None:
                for p in robots:
                    p.misses += 1
                if now - wk.released_at > self.hang_timeout_s:
                    self._failed(wk, f"RobotProcessFault: {{rid}}'s process hung: no answer to tick {wk.busy} "
                                     f"within {self.hang_timeout_s:g} s ({robots[0].misses} missed ticks)")
                continue
            slots = bytearray()
            run = []
            for p in robots:
                if p.fault is not None:
                    continue
                payload = {}
                if self.network is not None and any(p.pending.values()):
                    payload["inbox"] = [(port, data, addr) for port, box in p.pending.items() for data, addr in box]
                    for box in p.pending.values():
                        box.clear()
                if p.oracle and p.period and tick % p.period == 0 and self._kinematics is not None:
                    if not poses_out:  # the robot computes its percepts itself
                        self._write_kinematics()
                        poses_out = True
                elif p.oracle and p.period and tick % p.period == 0:
                    if p.next_camera not in (0, 1):
                        self._robot_failed(p, f"RobotProcessFault: {p.robot_id} announced no camera for its "
                                              f"frame at tick {tick}")
                        continue
                    cam = CAMERAS[p.next_camera]
                    payload["percepts"] = (cam, self._oracles[p.robot_id](cam))
                if rows is None:
                    rows = self._sensor_rows()
                self._write_sensors(p, rows)
                self._write_host(p, payload or None)
                slots.append(p.slot)
                run.append(p)
                if p.period and tick % p.period == 0:
                    p.frames += 1
            if not run or wk.conn is None:
                continue
            try:
                wk.conn.send_bytes(TICK.pack(b"T", tick) + bytes(slots))
            except OSError:
                self._failed(wk, self._death(wk))
                continue
            wk.busy = tick
            wk.released = run
            wk.released_at = time.monotonic()
            released[wk.conn] = wk

    def _wait(self) -> None:
        """Wait for the released processes' answers: all of them ("wait", up to the hang timeout), or
        until the deadline ("skip": the late ones answer in a later tick)."""
        released = self._released
        start = time.monotonic()
        while released:
            if self.policy == "skip":
                left = start + self.deadline_s - time.monotonic()
            else:
                left = min(wk.released_at for wk in released.values()) + self.hang_timeout_s - time.monotonic()
            ready = wait(list(released), timeout=max(0.0, left)) if left > 0 else []
            for conn in ready:
                self._collect(released.pop(conn), block=True)
            if not ready and left <= 0:
                for wk in list(released.values()):
                    if self.policy != "skip":  # skip: it answers later (applied then); ticks it misses count
                        self._failed(wk, f"RobotProcessFault: {{rid}}'s process hung: no answer to tick "
                                         f"{wk.busy} within {self.hang_timeout_s:g} s")
                released.clear()

    def _death(self, wk: Worker) -> str:
        if wk.proc is not None:
            wk.proc.join(1.0)
        code = wk.proc.exitcode if wk.proc is not None else None
        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        return f"RobotProcessFault: {{rid}}'s process died ({how})"

    def _collect(self, wk: Worker, block: bool) -> None:
        """Read the process's answer if there is one (or, blocking, the one that is ready)."""
        if wk.conn is None:
            return
        try:
            if not block and not wk.conn.poll(0):
                return
            msg = wk.conn.recv_bytes()
        except (EOFError, OSError):
            self._failed(wk, self._death(wk))
            return
        kind = msg[:1]
        if kind == b"D":
            wk.busy = None
            failures = {slot: (err, tb) for slot, err, tb in pickle.loads(msg[TICK.size:])} if len(msg) > TICK.size else {}
            _, tick = TICK.unpack_from(msg)
            lag = time.monotonic() - wk.released_at
            for p in wk.released:
                if p.fault is not None or p.worker is not wk:
                    continue
                if p.slot in failures:
                    err, tb = failures[p.slot]
                    self._robot_failed(p, f"{err} (in {p.robot_id}'s process, tick {tick})", tb)
                    continue
                # read its answer now: under "skip" it may be released for a new tick before it is applied
                act = read_numbers(p.readers["dcm.actuator"])
                p.next_camera, out = read_reply(p.readers["dcm.reply"])
                p.result = (act, out)
                p.fresh = True
                p.ticks += 1
                p.lag = lag
            wk.released = []
        elif kind == b"E":
            tick, err, tb, rid = pickle.loads(msg[1:])
            for p in wk.live:
                p.traceback = tb
            self._failed(wk, f"{err} (in {rid}'s process, tick {tick})")
        else:
            self._failed(wk, f"RobotProcessFault: {{rid}}'s process sent {msg[:16]!r}")

    def _apply(self, p: RobotProcess) -> None:
        if p.fault is not None:
            raise RobotProcessFault(p.fault)
        if not p.fresh:
            return
        p.fresh = False
        w, k = self.world, p.index
        act, out = p.result
        at = ACTUATOR_F8
        w.servo.command[k] = act[at["command"]]
        w.servo.stiffness[k] = act[at["hardness"]]
        leds = w.robots[p.robot_id].leds
        for name, fld in LED_FIELDS.items():
            leds[name] = act[at[fld]].copy()
        if out and self.network is not None:
            for data, addr in out:
                self.network.send(data, addr)

    # ---- the InstalledSoftware interface ----------------------------------------------------------

    def running(self, rid: str) -> bool:
        return rid in self._robots and self.world.controllers.get(rid) == self._robots[rid].controller

    def restart(self, rid: str, walk_params=None) -> RobotProcess:
        """A new process for the robot alone (its software starts fresh), as its controller again;
        the other robots of its old process play on there."""
        p = self._robots[rid]
        old = p.worker
        if old is not None and old.conn is not None:
            self._drop(old, p)  # or the whole process, when it runs no other robot
        if walk_params is not None:
            self.walk_params = walk_params
        if self.network is not None:
            for box in p.pending.values():
                box.clear()
        self._write_sensors(p)
        self._write_host(p, None)
        wk = Worker([p])
        self._spawn(wk)
        self._hello(wk)
        self._taken.discard(rid)
        self.world.controllers[rid] = p.controller
        return p

    def _drop(self, wk: Worker, p: RobotProcess) -> None:
        """Take `p` out of a process that goes on running others (its segments go with it)."""
        if wk.busy is not None:
            self._wait_idle(wk)
        others = [q for q in wk.live if q is not p]
        if wk.conn is None or not others:
            self._stop(wk)
            return
        try:
            wk.conn.send_bytes(DROP + bytes([p.slot]))
            if not wk.conn.poll(self.hang_timeout_s) or wk.conn.recv_bytes() != DROPPED:
                raise OSError("no answer")
        except (EOFError, OSError):
            self._failed(wk, self._death(wk))
            return
        self._close_readers(p)
        p.worker = None

    def _wait_idle(self, wk: Worker) -> None:
        if wk.conn is not None and wk.conn.poll(self.hang_timeout_s):
            self._collect(wk, block=True)
        if wk.busy is not None:
            self._failed(wk, f"RobotProcessFault: {{rid}}'s process hung: no answer to tick {wk.busy} "
                             f"within {self.hang_timeout_s:g} s")

    def stats(self) -> dict[str, dict]:
        """Per robot: pid, alive, ticks answered, ticks missed, fault (None while healthy)."""
        return {rid: {"pid": p.pid, "alive": p.alive and p.fault is None, "ticks": p.ticks, "misses": p.misses,
                      "fault": p.fault} for rid, p in self._robots.items()}

    def _stop(self, wk: Worker) -> None:
        if wk.conn is not None and wk.alive:
            try:
                wk.conn.send_bytes(QUIT)
            except OSError:
                pass
            wk.proc.join(2.0)
        self._kill(wk)

    def close(self) -> None:
        if getattr(self, "closed", True) and not self._robots:
            return
        self.closed = True
        if self.world.overlap is self:
            self.world.overlap = None
        if self._poll_network in self.world.before_tick:
            self.world.before_tick.remove(self._poll_network)
        for wk in self._workers:   # ask all at once, then wait: they quit in parallel
            if wk.conn is not None and wk.alive:
                try:
                    wk.conn.send_bytes(QUIT)
                except OSError:
                    pass
        deadline = time.monotonic() + 3.0
        for wk in self._workers:
            if wk.proc is not None:
                wk.proc.join(max(0.0, deadline - time.monotonic()))
        for wk in list(self._workers):
            self._kill(wk)
        for rid, p in self._robots.items():
            if self.world.controllers.get(rid) == p.controller:
                del self.world.controllers[rid]
            p.board.close()
            p.blackboard.close()
        self._robots.clear()
        if self._kinematics is not None:
            self._kinematics.close()
        if self._status is not None:
            self._status.close()
            self._status = None
        try:
            reclaim_stale(self.ns)
        except OSError:
            pass


def _groups(robots: list, n: int) -> list[list]:
    """`robots` in `n` processes (at most one per robot), contiguous runs of nearly equal size."""
    n = max(1, min(n, len(robots)))
    size, extra = divmod(len(robots), n)
    out, at = [], 0
    for k in range(n):
        m = size + (k < extra)
        out.append(robots[at:at + m])
        at += m
    return out


def cpu_times(software: ProcessSoftware) -> dict[str, float]:
    """CPU seconds (user + system) each robot process has used so far (Linux /proc), under the id of
    its first robot."""
    out: dict[str, float] = {}
    seen = set()
    for rid, p in software._robots.items():   # a process with several robots is counted once, by its first
        if p.pid not in seen:
            seen.add(p.pid)
            out[rid] = cpu_seconds(p.pid)
    return out
