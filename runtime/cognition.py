"""A robot's cognition loop, as UPenn's run_cognition.lua (reference §1.3, the paper's Fig. 1):
at each camera frame, camera -> vision -> world model.

    cognition = Cognition("blue1", body, camera, blackboard)   # Vision from configs/vision/vision.toml
    cognition.update()          # one frame: choose the camera, capture, label, detect, write vcm;
                                # then the world model (runtime/world), if given, writes wcm,
                                # then team play (runtime/team), if given: team messages, roles

It talks to the main loop only through the blackboard: it reads `vcm.camera.command` (set by
behaviour or the dashboard) and writes vcm (camera, image, ball, goal, line, corner, spot,
status). It holds the robot's `Body` and `Camera` ports for capture only (the image, and the
joints and IMU at capture for the HeadTransform); it never holds the main loop's modules
(Motion, Walk, ...), so nothing it computes reaches motion or behaviour except through shm
(tests/runtime/test_cognition.py checks its attributes).

Camera choice (UPenn Vision.lua, reference §9): `vcm.camera.command` -1 = automatic: the camera
alternates every `switchFreq` processed frames (2013: 2, so top, top, bottom, bottom, ...);
0 / 1 = top / bottom only. `vcm.camera.select` and `vcm.image.select` say which camera the frame
came from. With each image go the head angles and the Body time at capture
(`vcm.image.headAngles`, `time`), its count, size, the horizon and the field of view on the
ground from its HeadTransform.

Rate: the platform calls `update()` once per frame. UPenn runs cognition as fast as it can up
to `maxFPS` = 30; on the simulator's 10 ms tick grid that is every `period_ticks` =
round(100 / maxFPS) = 3 ticks (33.3 Hz), interleaved deterministically with the main loop
(sim/software.py schedules it).

Two percept sources with one output (DESIGN.md): without `percepts`, vision runs on the camera
image; with `percepts` (a callable camera name -> {table: fields}, e.g. the simulator's ground
truth oracle) no image is captured and the same vcm percept tables are filled from it;
`vcm.status.oracle` (1) and `source` are the only difference a reader can see. The runtime
never imports the simulator: whoever builds the loop passes the callable in.

State (picklable attributes): the camera selection and its frame count, the image count, the
last capture time, and the Vision module's table and counters.
"""
from __future__ import annotations

import logging
from typing import Any, Callable, Mapping

from runtime.ports import Body, Camera
from runtime.vision.frame import SCALE_A, SCALE_B
from runtime.vision.head_transform import HEAD_PITCH, HEAD_YAW, HeadTransform
from runtime.vision.vision import PERCEPT_TABLES, Vision, VisionParams, cleared, load_vision_params
from runtime.world.world_model import WorldModel

log = logging.getLogger(__name__)

READS = ("vcm.camera",)
WRITES = ("vcm.camera", "vcm.image", "vcm.status") + PERCEPT_TABLES
TABLES = tuple(dict.fromkeys(READS + WRITES))  # what a cognition loop needs on its blackboard
# with a world model the loop also runs it, which declares its own tables (runtime/world/world_model.py),
# and so does team play (runtime/team/team.py)

CAMERAS = ("top", "bottom")  # vcm.camera.select 0, 1
_CLEARED: dict[str, dict[str, Any]] = {}  # table -> its fields at 0 (read only: write_many copies them into shm)
PerceptSource = Callable[[str], Mapping[str, Mapping[str, Any]]]


class Cognition:
    def __init__(self, robot_id: str, body: Body, camera: Camera, blackboard, *,
                 params: VisionParams | None = None, vision: Vision | None = None,
                 percepts: PerceptSource | None = None,
                 world: WorldModel | None = None, team=None):
        if blackboard is None:
            raise ValueError("the cognition loop writes only to shared memory: it needs a blackboard")
        self.robot_id = robot_id
        self.body = body
        self.camera = camera
        self.blackboard = blackboard
        self.params = params or (vision.params if vision is not None else load_vision_params())
        self.percepts = percepts
        self.vision = None if percepts is not None else (vision or Vision(self.params))
        self.source = "oracle" if percepts is not None else "vision"
        self.select = 0            # camera of the last frame (0 top, 1 bottom)
        self.frames_on_camera = 0  # processed frames on `select` since the last switch
        self.count = 0             # frames processed since start (vcm.image.count)
        self.last_time: float | None = None
        fresh = "vcm.camera" not in blackboard
        for table in TABLES:
            if table not in blackboard:
                blackboard.create(table)
        if fresh:  # a restarted loop on the same blackboard keeps what behaviour asked for
            blackboard["vcm.camera"].write(command=self.params.cameraCommand, select=0, ncamera=len(CAMERAS),
                                           yuyvType=1)
        status = self.vision.status() if self.vision is not None else {}
        blackboard["vcm.status"].write_many(dict(status, oracle=float(self.source == "oracle"), source=self.source))
        self.world = world  # runs after perception on every processed frame, on the same blackboard
        self.team = team    # runtime.team.team.Team: after the world model (UPenn's Team.update)

    @property
    def period_ticks(self) -> int:
        """10 ms ticks between two frames (maxFPS 30 -> 3)."""
        return self.params.period_ticks

    def _choose_camera(self, command: int) -> int:
        if command in (0, 1):
            if command != self.select:
                self.frames_on_camera = 0
            return command
        if self.frames_on_camera >= self.params.switchFreq:
            self.frames_on_camera = 0
            return 1 - self.select
        return self.select

    def update(self) -> None:
        """One cognition frame."""
        bb = self.blackboard
        command = int(bb["vcm.camera"].read()["command"])
        select = self._choose_camera(command)
        name = CAMERAS[select]
        t = self.body.time_s()
        info = self.camera.info(name)
        joints = self.body.joint_positions_rad()
        imu = self.body.imu().angle_rad
        transform = HeadTransform.from_measurements(info, joints, imu)
        fov = transform.fov_on_ground()
        cx_a = transform.centre_px(SCALE_A)[0]
        horizon = transform.horizon_points(SCALE_A)
        meta = {
            "select": select, "count": self.count + 1, "time": t,
            "headAngles": (joints[HEAD_YAW], joints[HEAD_PITCH]),
            "fps": 0.0 if self.last_time is None or t <= self.last_time else 1.0 / (t - self.last_time),
            "horizonA": float(transform.horizon_row(cx_a, SCALE_A)),
            "horizonB": float(transform.horizon_row(transform.centre_px(SCALE_A * SCALE_B)[0], SCALE_A * SCALE_B)),
            "horizonDir": horizon.reshape(-1), "learn_lut": 0.0,
            **{f"fov{k}": v for k, v in fov.items()},
        }
        if self.vision is not None:
            result = self.vision.process(info, t, self.camera.image_yuyv(name), transform)
            self.vision.publish(bb, result, **meta)
            processed = result is not None
        else:
            self._publish_percepts(self.percepts(name), meta)
            processed = True
        if processed:
            self.select = select
            self.frames_on_camera += 1
            self.count += 1
            self.last_time = t
            bb["vcm.camera"].write(select=select, ncamera=len(CAMERAS), yuyvType=1,
                                   height=float(transform.position_m[2]), bodyHeight=transform.torso_height_m,
                                   rollAngle=float(imu[0]), bodyTilt=float(imu[1]))
            if self.world is not None:
                self.world.update()
            if self.team is not None:
                self.team.update()

    def _publish_percepts(self, given: Mapping[str, Mapping[str, Any]], meta: dict[str, Any]) -> None:
        """Oracle mode: the percept tables from `given` (all fields else 0); vcm.image without an
        image (width = height = 0: no buffers were captured)."""
        bb = self.blackboard
        unknown = [t for t in given if t not in PERCEPT_TABLES]
        if unknown:
            raise KeyError(f"percept source gave {', '.join(unknown)}; percept tables: {', '.join(PERCEPT_TABLES)}")
        for table in PERCEPT_TABLES:
            fields = given.get(table, {})
            base = _CLEARED.get(table)
            if base is None:
                base = _CLEARED[table] = cleared(table)
            # a source that gives every field (the oracle does) needs no zeros under it
            bb[table].write_many(fields if len(fields) == len(base) and fields.keys() == base.keys()
                                 else dict(base, **fields))
        bb["vcm.image"].write_many(dict(meta, width=0, height=0, scaleB=SCALE_B))
        bb["vcm.status"].write(oracle=1, source="oracle", time=meta["time"], frames=meta["count"])

