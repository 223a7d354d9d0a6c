"""What the simulator and a robot process exchange each tick, besides dcm.sensor and dcm.actuator.

Tables (registered here, so both sides know them):
- `dcm.host` (written by the simulator, read by the robot): the servo state at the start of the
  tick (the commands and stiffnesses a placement or reset may have changed), joint velocities and
  torques, and a payload: the datagrams the simulated network delivered since the robot's last
  tick and, on its cognition ticks, the oracle percepts of the camera the robot asked for.
- `dcm.world` (written by the simulator, one for all its robots, under the robot name "world"):
  with `oracle_in = "robot"`, on cognition ticks, the kinematics of the tick (body, geom and camera
  poses) that the robots' own oracles copy into their model copies and ray-cast in.
- `dcm.reply` (written by the robot, read by the simulator): the tick it answered, the camera of
  its next cognition frame and a payload with the datagrams it sent (the simulator puts them on
  the real UDP hub in robot order, so the hub sees the same datagrams in the same order as in
  process mode's in-process twin).

The handshake (one `multiprocessing` pipe per robot process) carries only short control messages:
host -> process `T<tick><slots>` (run this tick: the robots at these positions of the process's
list, one byte each, in that order), `X<slot>` (drop that robot: it restarts in a process of its
own; answered `K`) and `Q` (quit); process -> host `H<pickle>` (hello: ready), `D<tick>[pickle]`
(done: the robots' dcm.actuator and dcm.reply are written; a pickled [(slot, error, traceback)]
follows when a robot's software raised) and `E<pickle>` (a robot could not start).
A payload is pickled plain data (bytes, floats, numpy arrays): copied bit for bit.
"""
from __future__ import annotations

import pickle
import struct

import numpy as np

from runtime.nao import JOINT_NAMES, NUM_JOINTS
from runtime.shm import TableSchema, array, buffer, register, scalar

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()  # the schemas only; sim/procs/host.py and child.py say who writes what

HOST_PAYLOAD_BYTES = 1 << 16
REPLY_PAYLOAD_BYTES = 1 << 15
J = NUM_JOINTS
JL = tuple(JOINT_NAMES)


DCM_HOST = register(TableSchema("dcm", "host", (
    scalar("tick", "", "the tick this block is for"),
    array("command", J, "rad", "servo commands at the start of the tick (what joint_commands_rad reads)", labels=JL),
    array("stiffness", J, "0..1", "servo stiffnesses at the start of the tick", labels=JL),
    array("velocity", J, "rad/s", "measured joint velocities", labels=JL),
    array("torque", J, "N*m", "measured joint torques", labels=JL),
    scalar("payloadBytes", "bytes", "length of the pickled payload (0: none)"),
    buffer("payload", HOST_PAYLOAD_BYTES, "pickled {inbox: [(port, data, addr)], percepts: (camera, tables)}"),
), "process mode: the simulator's per-tick block for a robot process beside dcm.sensor (sim/procs)"))

DCM_REPLY = register(TableSchema("dcm", "reply", (
    scalar("tick", "", "the tick the robot answered"),
    scalar("nextCamera", "", "camera of the robot's next cognition frame (0 top, 1 bottom, -1 none)"),
    scalar("payloadBytes", "bytes", "length of the pickled outbox (0: nothing sent)"),
    buffer("payload", REPLY_PAYLOAD_BYTES, "pickled [(data, (host, port))] the robot sent in the tick"),
), "process mode: a robot process's answer to a tick beside dcm.actuator (sim/procs)"))

WORLD_ROBOT = "world"  # the segment's robot part: one dcm.world per simulator, not per robot
# what OracleSource and its ray casts read of MjData (mj_ray/mj_multiRay also cull by the bodies' inertial
# frames, xipos and ximat: without either a robot's own oracle saw lines the simulator's did not; without
# ximat blue1's top camera at tick 1911 of the 10-robot bench game, and the games parted)
KINEMATICS = ("xpos", "xmat", "xipos", "ximat", "geom_xpos", "geom_xmat", "cam_xpos", "cam_xmat")
WORLD_DOUBLES = 1 << 14

DCM_WORLD = register(TableSchema("dcm", "world", (
    scalar("tick", "", "the tick whose kinematics these are (the world as sensed at the end of the tick before)"),
    scalar("doubles", "", "how many doubles of `state` are used"),
    array("state", WORLD_DOUBLES, "m | 1", "MjData " + ", ".join(KINEMATICS) + " one after another, flattened"),
), "process mode, oracle_in = \"robot\": the simulator's kinematics for the robots' own oracles (sim/procs)"))


def kinematics_doubles(model) -> int:
    """How many doubles KINEMATICS take for `model` (bodies, geoms, cameras)."""
    return 24 * model.nbody + 12 * (model.ngeom + model.ncam)


TICK = struct.Struct("<cq")
QUIT = b"Q"
DROP = b"X"
DROPPED = b"K"


def f8_layout(schema) -> dict[str, int | slice]:
    """Where each float64 field of a table lies in its data block seen as float64s: an index for a
    scalar, a slice for an array (the hot paths copy a table's numbers as one block)."""
    out = {}
    for f in schema.fields:
        if f.dtype == "<f8":
            i = schema.offsets[f.name] // 8
            out[f.name] = slice(i, i + f.count) if f.shape else i
    return out


HOST_F8 = f8_layout(DCM_HOST)
HOST_HEAD = DCM_HOST.offsets["payload"]   # bytes before the payload: the numbers
REPLY_HEAD = DCM_REPLY.offsets["payload"]
_PB_HOST, _PB_REPLY = DCM_HOST.offsets["payloadBytes"], DCM_REPLY.offsets["payloadBytes"]


def _head_and_payload(head: int, at: int):
    def copy(block):
        numbers = bytearray(block[:head])  # writable copies, as a table read gives
        n = int(struct.unpack_from("<d", numbers, at)[0])
        return numbers, bytes(block[head:head + n]) if n else b""
    return copy


_COPY_HOST, _COPY_REPLY = _head_and_payload(HOST_HEAD, _PB_HOST), _head_and_payload(REPLY_HEAD, _PB_REPLY)


def read_host(reader) -> tuple[np.ndarray, object]:
    """The numbers of a dcm.host block (float64s, HOST_F8 says where) and its unpickled payload (or None), copying
    only the payload's bytes, not the whole 64 KB buffer."""
    numbers, data = reader.read_with(_COPY_HOST)
    return np.frombuffer(numbers, np.float64), (pickle.loads(data) if data else None)


def read_numbers(reader) -> np.ndarray:
    """A small all-float64 table (dcm.sensor, dcm.actuator) as one consistent block of float64s."""
    return np.frombuffer(reader.read_with(bytearray), np.float64)


def read_reply(reader) -> tuple[int, object]:
    """The next camera and the unpickled outbox of a dcm.reply block (or None), copying only the outbox's bytes."""
    numbers, data = reader.read_with(_COPY_REPLY)
    next_cam = struct.unpack_from("<d", numbers, DCM_REPLY.offsets["nextCamera"])[0]
    return int(next_cam), (pickle.loads(data) if data else None)


def write_block(writer, numbers: np.ndarray, obj, limit: int, what: str) -> None:
    """A table's leading float64s (`numbers`, its payloadBytes included) and its payload (`obj`
    pickled, or none) in one seqlock section: one block copy instead of a write per field."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL) if obj is not None else b""
    if len(data) > limit:
        raise ValueError(f"{what}: {len(data)} bytes do not fit the {limit}-byte payload of {writer.schema.key}")
    doubles = np.asarray(writer.float64_block()[0])
    numbers[int(writer.schema.offsets["payloadBytes"]) // 8] = float(len(data))
    with writer.section():
        doubles[:len(numbers)] = numbers
        if data:
            writer.view("payload")[:len(data)] = memoryview(data)


def echo(conn) -> None:
    """A process that answers every message with itself until `Q`: the handshake alone, for
    timing it (tests/bench/bench_procs.py)."""
    while True:
        try:
            msg = conn.recv_bytes()
        except EOFError:
            return
        if msg == QUIT:
            return
        conn.send_bytes(msg)
