"""A robot process: one or several robots' software (both loops each) on their blackboards.

One robot per process is the NAO's layout; several (`robot_groups`) tick their robots one after
another each tick, each robot on its own tables and its own software objects, as in-process mode
ticks them: fewer processes to wake up and warmer caches on a machine with few cores.

Started by sim/procs/host.py with multiprocessing's spawn (never fork: a fork after the parent
made a renderer hangs). A robot reaches the simulated hardware only through shared memory: it reads
`dcm.sensor` and `dcm.host` (written by the simulator, attached read-only) and writes
`dcm.actuator` and `dcm.reply` (its own segments, beside its mcm/gcm/vcm/wcm tables). The
simulator tells the process when a tick starts (and which of its robots take it) and it says when
they are done (link.py). A robot whose software raises is reported in the `D` answer and its
segments go; the process's other robots play on.

The robot's Body/Camera ports are `DcmRobot`, a SimRobot whose sensor rows and servo commands
are loaded from those tables at the start of each tick, so the runtime sees the same numbers,
bit for bit, as when the simulator's process ticks it.

Exit paths: a `Q` from the simulator, the pipe closing (the simulator died or closed it),
SIGTERM (the blackboard's handler unlinks our segments), or the parent-death watch: a thread
polling os.getppid() every 0.1 s that unlinks our segments and the dead simulator's stale ones
and ends the process (it works also when the robot's software is stuck in a loop).
SIGINT is ignored: Ctrl-C goes to the whole process group, and the simulator closes its robots.
"""
from __future__ import annotations

import os
import pickle
import signal
import threading
import time
import traceback
from collections import deque
from types import SimpleNamespace

import numpy as np

from runtime.ports import Network
from runtime.shm import Blackboard, attach, get_table, reclaim_stale
from sim.procs.link import (DROP, DROPPED, HOST_F8, KINEMATICS, QUIT, REPLY_PAYLOAD_BYTES, TICK, WORLD_ROBOT, f8_layout,
                             read_host, read_numbers, write_block)
from sim.robot import SimRobot

READS = ("dcm.sensor", "dcm.host", "dcm.world", "vcm.camera")  # vcm.camera: the camera the cognition loop asks for next
WRITES = ("dcm.actuator", "dcm.reply")  # and the software's own tables (sim/software.py SOFTWARE_TABLES, ...)
LINK_TABLES = ("dcm.actuator", "dcm.reply")
SENSOR_F8 = f8_layout(get_table("dcm.sensor"))
LED_FIELDS = {"chest": "ledChest", "foot_left": "ledFootLeft", "foot_right": "ledFootRight",
              "face_left": "ledFaceLeft", "face_right": "ledFaceRight",
              "ears_left": "ledEarsLeft", "ears_right": "ledEarsRight"}


class _Servos:
    """The robot's own row of the servo bank: the same clamping and masking as sim.servo.ServoBank."""

    def __init__(self, index: int):
        self.index = index
        self.command = {index: np.zeros(22)}
        self.stiffness = {index: np.zeros(22)}

    def set_command(self, robot: int, q, mask=None) -> None:
        if mask is None:
            self.command[robot][...] = q
        else:
            np.copyto(self.command[robot], q, where=mask)

    def set_stiffness(self, robot: int, s, mask=None) -> None:
        s = np.minimum(np.maximum(s, 0.0), 1.0)
        if mask is None:
            self.stiffness[robot][...] = s
        else:
            np.copyto(self.stiffness[robot], s, where=mask)


class DcmRobot(SimRobot):
    """Body and Camera ports on the DCM tables (the simulator's SimRobot reads the world's arrays)."""

    def __init__(self, spec: dict):
        k = spec["index"]
        self._rows = SimpleNamespace(time_s=0.0, tick=0)
        self._servos_own = _Servos(k)
        super().__init__(k, spec["robot_id"], spec["team"], spec["number"], sensors=lambda: self._rows,
                         servos=self._servos_own, cameras=spec["cameras"], capture=self._no_frames, battery=None)

    def _no_frames(self, camera: str) -> np.ndarray:
        raise RuntimeError("process mode delivers no camera frames yet (perception \"vision\" runs in-process)")

    def load(self, s: dict, h: dict) -> None:
        """This tick's readings from dcm.sensor (`s`) and dcm.host (`h`) blocks."""
        k = self.index
        r = self._rows
        r.time_s = float(s["time"])
        r.tick = int(s["count"])
        r.q = {k: s["position"]}
        r.dq = {k: h["velocity"]}
        r.torque = {k: h["torque"]}
        r.gyro = {k: s["imuGyr"]}
        r.acc = {k: s["imuAcc"]}
        r.angle = {k: s["imuAngle"]}
        r.sonar = {k: np.array((s["usLeft"][0], s["usRight"][0]))}
        r.fsr = {k: np.stack((s["fsrLeft"], s["fsrRight"]))}
        self._servos_own.command[k][...] = h["command"]
        self._servos_own.stiffness[k][...] = h["stiffness"]
        self._chest_button = bool(s["button"] != 0.0)
        self._bumpers = (s["bumperLeft"] != 0.0, s["bumperRight"] != 0.0)
        self.battery_charge = float(s["batteryCharge"])
        self.battery_current_a = -float(s["batteryCurrent"])

    def actuator_block(self, tick: int) -> dict:
        k = self.index
        out = {"time": self._rows.time_s, "count": float(tick), "command": self._servos_own.command[k],
               "hardness": self._servos_own.stiffness[k]}
        for name, fld in LED_FIELDS.items():
            out[fld] = self.leds[name]
        return out


class ChildNetwork(Network):
    """The robot's network in its own process: what the simulator's hub delivered (dcm.host payload),
    in bounded inboxes like the hub's; what it sends goes back in dcm.reply for the hub to send."""

    def __init__(self, ports: list[int], inbox_size: int, gc_port: int):
        self.boxes = {p: deque(maxlen=inbox_size) for p in ports}
        self.gc_port = gc_port
        self.outbox: list[tuple[bytes, tuple]] = []
        self.dropped = 0

    def deliver(self, items) -> None:
        for port, data, addr in items:
            box = self.boxes.get(port)
            if box is None:
                continue
            if len(box) == box.maxlen:
                self.dropped += 1
            box.append((data, addr))

    def receive(self, port: int):
        box = self.boxes.get(port)
        if box is None:
            raise ValueError(f"no UDP port {port} on this hub for this robot: robots receive on "
                             f"{', '.join(map(str, self.boxes)) or '(none)'} (the GameController port is {self.gc_port})")
        items = list(box)
        box.clear()
        return items

    def send(self, data: bytes, address) -> None:
        self.outbox.append((bytes(data), tuple(address)))


class ChildPercepts:
    """The oracle percepts the simulator computed for this tick's frame (dcm.host payload)."""

    def __init__(self):
        self.given: tuple[str, dict] | None = None

    def __call__(self, camera: str):
        if self.given is None or self.given[0] != camera:
            raise RuntimeError(f"percepts for the {camera} camera were not delivered "
                               f"(got {self.given[0] if self.given else 'none'}): the lockstep lost a frame")
        tables, self.given = self.given[1], None
        return tables


class MirrorWorld:
    """What sim.oracle.OracleSource reads of a World, in a robot process: a copy of the simulator's
    model and an MjData whose kinematics (link.KINEMATICS) are the simulator's, bit for bit, copied
    from dcm.world at the first oracle call of a tick (once for all robots of the process)."""

    def __init__(self, info: dict, namespace: str):
        import mujoco

        self.model = info["model"]
        self.data = mujoco.MjData(self.model)
        self.field = info["field"]
        self.scene = SimpleNamespace(scene=SimpleNamespace(seed=info["seed"]))
        self.robot_ids = info["robot_ids"]
        self.robot_geom_ids = info["robot_geom_ids"]
        self.torso_ids = info["torso_ids"]
        self.camera_ids = info["camera_ids"]
        self.ball_body = info["ball_body"]
        self.robots = {rid: SimpleNamespace(info=cams.__getitem__) for rid, cams in info["cameras"].items()}
        self.namespace = namespace
        self._reader = None
        self.tick = -1
        self._arrays = [getattr(self.data, name) for name in KINEMATICS]

    def _robot_index(self, robot_id: str) -> int:
        return self.robot_ids.index(robot_id)

    def sync(self, tick: int | None) -> None:
        """The kinematics of `tick` (the simulator wrote them before it released the tick; None:
        whatever dcm.world holds now)."""
        if self.tick == tick:
            return
        if self._reader is None:
            self._reader = attach(WORLD_ROBOT, "dcm.world", self.namespace)
        block = self._reader.read()
        have = int(block["tick"])
        if tick is None:
            tick = have
        elif have < tick:
            raise RuntimeError(f"dcm.world holds tick {have}, not tick {tick}: the lockstep lost a frame")
        state, at = block["state"], 0
        for a in self._arrays:
            n = a.size
            a.reshape(-1)[...] = state[at:at + n]
            at += n
        self.tick = tick  # under slow_robot "skip" a late robot may get a later tick's kinematics

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None


class OwnPercepts:
    """The robot's oracle computed in its own process (oracle_in = "robot"), on the MirrorWorld."""

    def __init__(self, mirror: MirrorWorld, robot_id: str, clock):
        from sim.oracle import OracleSource  # ray casts and ground truth: only robots on oracle percepts

        self.mirror, self.clock = mirror, clock
        self.source = OracleSource(mirror, robot_id)

    def __call__(self, camera: str):
        self.mirror.sync(self.clock.tick)
        return self.source.percepts(camera)

    def warm_up(self) -> None:
        """Both cameras' percepts once, from a throw-away source (its own RNG: the robot's draws stay
        untouched), so the first frame of the game costs what the others cost (it is ~10 ms more
        when cold, which a slow_robot = "skip" deadline would count as missed ticks)."""
        from sim.oracle import OracleSource

        self.mirror.sync(None)
        spare = OracleSource(self.mirror, self.source.robot_id, self.source.params, np.random.default_rng(0))
        for camera in ("top", "bottom"):
            spare.percepts(camera)
        self.mirror.tick = -1


class _Recorded:
    """Debug hook (TOUCHLINE_PROCS_PERCEPTS=<dir>): every frame's percepts, pickled (tick, camera,
    tables) one after another into <dir>/<robot>, to find where oracle_in = "robot" and "simulator" part."""

    def __init__(self, percepts, clock, path: str):
        self.percepts, self.clock, self.file = percepts, clock, open(path, "ab")

    def __call__(self, camera: str):
        tables = self.percepts(camera)
        pickle.dump((self.clock.tick, camera, tables), self.file)
        self.file.flush()
        return tables


def next_camera(cognition, board) -> int:
    """The camera Cognition._choose_camera will pick at the next frame (without its side effects)."""
    if cognition is None or cognition.percepts is None:
        return -1
    command = int(board["vcm.camera"].view("command", writes=False))  # our own table: no copy needed
    if command in (0, 1):
        return command
    if cognition.frames_on_camera >= cognition.params.switchFreq:
        return 1 - cognition.select
    return cognition.select


def _own_paths(boards) -> list[tuple[str, tuple]]:
    return [(w.path, w._ino) for b in boards for w in list(b._writers.values()) if not w.closed]


def _watch_parent(ppid: int, namespace: str, boards) -> None:
    """Parent-death watch: the simulator is gone (its pipe may not close if it was SIGKILLed while
    we compute): remove our segments and its stale ones, and end at once."""
    while True:
        time.sleep(0.1)
        if os.getppid() != ppid:
            for path, ino in _own_paths(boards):
                try:
                    st = os.stat(path)
                    if (st.st_ino, st.st_dev) == ino:
                        os.unlink(path)
                except OSError:
                    pass
            try:
                reclaim_stale(namespace)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
            os._exit(70)


def _after_parent(spec: dict, boards) -> None:
    """The simulator's end of the pipe closed without a Q. A dying process closes its files before
    it is reaped, so wait (at most 1 s) until we are re-parented, then remove our segments and the
    dead simulator's stale ones."""
    deadline = time.monotonic() + 1.0
    while os.getppid() == spec["parent_pid"] and time.monotonic() < deadline:
        time.sleep(0.01)
    if os.getppid() == spec["parent_pid"]:
        return  # it lives and closed the pipe on purpose: our own segments go in robot_main's finally
    for b in boards:
        b.close()
    try:
        reclaim_stale(spec["namespace"])
    except OSError:
        pass


def robot_main(specs: list[dict], conn, world: dict | None = None) -> None:
    """The robot process's entry point (multiprocessing target): the robots of `specs`, one after
    another each tick. With TOUCHLINE_PROCS_PROFILE=<dir> each robot process writes a cProfile of its
    life (CPU time) to <dir>/<first robot>.prof (for finding its overheads)."""
    where = os.environ.get("TOUCHLINE_PROCS_PROFILE")
    if not where:
        return _robot_main(specs, conn, world)
    import cProfile

    prof = cProfile.Profile(time.process_time)  # CPU time: the waits for the next tick cost none
    try:
        prof.runcall(_robot_main, specs, conn, world)
    finally:
        prof.dump_stats(os.path.join(where, f"{specs[0]['robot_id']}.prof"))


def _robot_main(specs: list[dict], conn, world: dict | None = None) -> None:
    from sim import inprocess  # after the spawn: heavy imports

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if specs[0].get("batch", os.environ.get("TOUCHLINE_PROCS_BATCH", "1") == "1") and hasattr(os, "SCHED_BATCH"):
        # no wake-up preemption: the simulator's `T` to robot i must not hand the simulator's core to
        # robot i (it would run the robots one after another); it goes on to robot i+1's oracle instead.
        # Measured: 16.7-17.0 ms/tick wall with it, 19.5-27.6 without (10-robot game, loaded machine).
        # TOUCHLINE_PROCS_BATCH=0 leaves the robots on the normal policy
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except OSError:
            pass
    boards: list[Blackboard] = []
    threading.Thread(target=_watch_parent, args=(specs[0]["parent_pid"], specs[0]["namespace"], boards),
                     daemon=True, name="parent-watch").start()
    try:
        _serve(specs, conn, boards, inprocess, world)
    finally:
        for b in boards:
            b.close()


class _Robot:
    """One robot's software in this process, on its own blackboard, ticked from its DCM tables."""

    def __init__(self, spec: dict, boards: list, inprocess, mirror: MirrorWorld | None):
        self.rid, ns = spec["robot_id"], spec["namespace"]
        tables = (inprocess.SOFTWARE_TABLES if spec["software_board"] else ()) + LINK_TABLES
        self.board = board = Blackboard(self.rid, ns, tables, reclaim=False)
        boards.append(board)
        self.sensor = attach(self.rid, "dcm.sensor", ns)
        self.host = attach(self.rid, "dcm.host", ns)
        self.robot = robot = DcmRobot(spec)
        self.net = net = (ChildNetwork(spec["ports"], spec["inbox_size"], spec["gc_port"] or 0)
                          if spec["network"] else None)
        self.clock = SimpleNamespace(tick=spec["tick"])
        own = spec["perception"] == "oracle" and spec.get("oracle_in") == "robot"
        self.percepts = OwnPercepts(mirror, self.rid, self.clock) if own else ChildPercepts()
        where = os.environ.get("TOUCHLINE_PROCS_PERCEPTS")
        percepts = _Recorded(self.percepts, self.clock, os.path.join(where, self.rid)) if where else self.percepts
        robot.load(self.sensor.read(), self.host.read())
        software = inprocess.build_software(
            robot, board if spec["software_board"] else None, spec["walk_params"], spec["perception"],
            percepts if spec["perception"] == "oracle" else None, field=spec["field"], seed=spec["seed"],
            behaviour=spec["behaviour"], network=net, team_number=spec["team_number"], gc_port=spec["gc_port"],
            return_port=spec["return_port"], team_port=spec["team_port"], team_host=spec["team_host"],
            team_params=spec["team_params"], behaviour_params=spec["behaviour_params"])
        self.controller = software.controller
        if software.cognition is not None or software.gamecontrol is not None:
            self.controller = inprocess.Loops(self.clock, software.runtime.tick, software.cognition,
                                              software.gamecontrol)
        self.cognition = cognition = software.cognition
        if isinstance(self.percepts, OwnPercepts):
            self.percepts.warm_up()
        self.actuator, self.reply = board["dcm.actuator"], board["dcm.reply"]
        self.actuator.write_many(robot.actuator_block(spec["tick"]))
        self.hello = {"period": cognition.period_ticks if cognition is not None else 0,
                      "oracle": cognition is not None and cognition.percepts is not None,
                      "next_camera": next_camera(cognition, board)}

    def tick(self, tick: int) -> None:
        numbers, payload = read_host(self.host)
        sensed = read_numbers(self.sensor)
        self.robot.load({name: sensed[at] for name, at in SENSOR_F8.items()},
                        {name: numbers[at] for name, at in HOST_F8.items()})
        net = self.net
        if payload is not None:
            if net is not None and payload.get("inbox"):
                net.deliver(payload["inbox"])
            if payload.get("percepts") is not None:
                self.percepts.given = payload["percepts"]
        self.clock.tick = tick
        self.controller()
        self.actuator.write_many(self.robot.actuator_block(tick))
        out = None
        if net is not None and net.outbox:
            out, net.outbox = net.outbox, []
        answer = np.array((float(tick), float(next_camera(self.cognition, self.board)), 0.0))  # dcm.reply's numbers
        write_block(self.reply, answer, out, REPLY_PAYLOAD_BYTES, f"{self.rid}'s outbox")

    def close(self, boards: list) -> None:
        """Our segments go now (a robot whose software raised, or one the simulator restarts elsewhere)."""
        self.sensor.close()
        self.host.close()
        self.board.close()
        if self.board in boards:
            boards.remove(self.board)


def _serve(specs: list[dict], conn, boards: list, inprocess, world: dict | None) -> None:
    robots: list[_Robot | None] = []
    mirror = MirrorWorld(world, specs[0]["namespace"]) if world is not None else None
    for spec in specs:
        try:
            robots.append(_Robot(spec, boards, inprocess, mirror))
        except Exception as err:  # noqa: BLE001 - the simulator reports why the robot could not start
            conn.send_bytes(b"E" + pickle.dumps((spec["tick"], f"{type(err).__name__}: {err}",
                                                 traceback.format_exc(), spec["robot_id"])))
            return
    conn.send_bytes(b"H" + pickle.dumps({"pid": os.getpid(), "robots": [r.hello for r in robots]}))
    while any(r is not None for r in robots):
        try:
            msg = conn.recv_bytes()
        except (EOFError, OSError):  # the pipe closed without a Q: the simulator died (or is dying)
            _after_parent(specs[0], boards)
            break
        kind = msg[:1]
        if kind == QUIT:
            break
        if kind == DROP:  # the simulator restarts this robot in a process of its own
            slot = msg[1]
            if robots[slot] is not None:
                robots[slot].close(boards)
                robots[slot] = None
            conn.send_bytes(DROPPED)
            continue
        _, tick = TICK.unpack_from(msg)
        failures = []
        for slot in msg[TICK.size:]:  # the robots released this tick, in the world's controller order
            r = robots[slot]
            if r is None:
                continue
            try:
                r.tick(tick)
            except Exception as err:  # noqa: BLE001 - reported to the simulator as the world's fault
                failures.append((slot, f"{type(err).__name__}: {err}", traceback.format_exc()))
                r.close(boards)  # as if its process had ended: the others in this process play on
                robots[slot] = None
        done = TICK.pack(b"D", tick)
        conn.send_bytes(done + pickle.dumps(failures) if failures else done)
