"""The MuJoCo world: field, ball and 1-10 NAOs, advanced in 10 ms control ticks.

    world = World("default")          # a scene name from configs/scenes, a path, or a SceneConfig
    robot = world.robots["blue2"]     # a SimRobot: the runtime's Body and Camera ports
    robot.set_stiffness(1.0); robot.set_joint_commands_rad(q)
    world.step(100)                   # one second: controllers, servos, physics substeps, sensors

Each tick: every robot's controller (its software) runs, commands enter the servo delay line,
physics runs `substeps` steps (split where a delayed command takes effect), then every robot's
sensors are computed at once (vectorised over robots) into a new `SensorState` (`world.sensors`)
and the observers are told. The world publishes nothing itself: its owner attaches a
`sim.publish.ShmPublisher` for shared memory and installs the robots' software
(`sim.software.install_software`). Robot ids are `<team><number>`, e.g. `blue1`; MuJoCo names are
prefixed `<id>/`.
"""
from __future__ import annotations

import traceback
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from runtime.nao import JOINT_INDEX, JOINT_NAMES, JOINTS, NUM_JOINTS, STALL_TORQUE_NM
from sim.camera import Renderers
from sim.camera_model import CameraModel
from sim.field import add_ball, add_field, load_field, set_render_quality
from runtime.ports import CameraInfo
from sim.robot import SimRobot
from sim.robot_config import load_robot_config
from sim.scene import RobotPlacement, SceneConfig, load_scene
from sim.sensors import SensorState
from sim.servo import ACTUATED, ServoBank

NAO_XML = Path(__file__).resolve().parent / "models" / "nao.xml"
TICK_S = 0.01
TEAM_RGBA = {"blue": (0.15, 0.65, 0.95, 1.0), "red": (0.95, 0.25, 0.65, 1.0)}
WORLD_BIT = 1  # field, goals and ball; robot k owns bit k + 1


class World:
    def __init__(self, scene: SceneConfig | str | Path = "default"):
        self.scene = scene if isinstance(scene, SceneConfig) else load_scene(scene)
        self.field = load_field(self.scene.field_path())
        self.robot_config = load_robot_config(self.scene.robot_path())
        self.placements: list[RobotPlacement] = list(self.scene.robots)
        self.robot_ids = [p.robot_id for p in self.placements]
        self.model = self._build().compile()
        self._apply_lighting()
        self.data = mujoco.MjData(self.model)
        self.substeps = round(TICK_S / self.model.opt.timestep)
        self.tick = 0
        self._index()
        cfg = self.robot_config.servo
        self._init_torque_limits()
        self.servo = ServoBank(len(self.robot_ids), self._kp_per_joint(), cfg.kv_nm_s_per_rad,
                               cfg.velocity_limit_scale, TICK_S, self.substeps, cfg.delay_ms / 1000.0,
                               np.zeros(NUM_JOINTS))
        self.rngs = [np.random.default_rng([self.scene.scene.seed, k]) for k in range(len(self.robot_ids))]
        self.sensors = SensorState.zeros(len(self.robot_ids))
        self.renderers = Renderers(self.model)
        # (robot id, camera) -> the camera between the render and the frame; noise seeded by
        # (scene seed, robot index, camera index, tick), never from `rngs`
        cams = self.robot_config.cameras
        self.camera_models = {(p.robot_id, cam): CameraModel(cams.settings(cam), *cams.size(cam),
                                                             seed=(self.scene.scene.seed, k, c))
                              for k, p in enumerate(self.placements) for c, cam in enumerate(("top", "bottom"))}
        self.robots: dict[str, SimRobot] = {p.robot_id: self._make_robot(k, p) for k, p in enumerate(self.placements)}
        self._push_until_tick = -1
        # the integration state before the last physics substep, valid while `_stepped` (the data
        # was last changed by World.step, not by a placement or mj_forward): see `restore`
        self._last_substep = np.empty(mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        self._stepped = False
        self.tick_listeners: list[Callable[[World], None]] = []  # after each tick (observers)
        # after each tick, reset and restore: whoever mirrors the world's state (shm publishing)
        self.state_listeners: list[Callable[[World], None]] = []
        # robot id -> callable run at the start of every tick, before the servos take the
        # commands: the robot's main loop (e.g. RobotRuntime.tick)
        self.controllers: dict[str, Callable[[], None]] = {}
        # run at the start of every tick, before the controllers: the network's delivery of what
        # arrived (sim/network.py UdpHub.poll), a built-in GameController's packets before that
        self.before_tick: list[Callable[["World"], None]] = []
        self.faults: list[tuple[float, str, str, str]] = []  # (time, robot, error, traceback)
        # process mode (sim/procs/host.py): an object whose `collect(world)` runs after this tick's physics
        # and sensing, waits for the robot processes the controllers released and applies their commands;
        # it returns [(robot, error, traceback)] of those that failed. Used only when the servo delay is >= 1 tick
        # (then this tick's physics does not read this tick's commands: the robots run during physics)
        self.overlap = None
        self.reset()

    # ---------------------------------------------------------------- building
    def _build(self) -> mujoco.MjSpec:
        spec = mujoco.MjSpec()
        spec.modelname = f"touchline_{self.scene.scene.name}"
        spec.option.timestep = self.scene.scene.timestep_s
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.visual.map.znear = 0.002
        cams = self.robot_config.cameras
        spec.visual.global_.offwidth = max(640, cams.top_width, cams.bottom_width)
        spec.visual.global_.offheight = max(480, cams.top_height, cams.bottom_height)
        set_render_quality(spec)
        # the field's own lights do the lighting; a dim headlight keeps colours near their set values
        spec.visual.headlight.ambient = [0.15, 0.15, 0.15]
        spec.visual.headlight.diffuse = [0.4, 0.4, 0.4]
        spec.visual.headlight.specular = [0.0, 0.0, 0.0]
        # pyramidal friction cones (MuJoCo's default): `_fsr_kg` reads normal forces that way
        spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
        # an indoor hall: grey walls fading to a darker ceiling, so the horizon is visible; the
        # walls are lit by the hall's light (the skybox itself is unlit)
        light = self.scene.lighting.scale()
        spec.add_texture(name="hall", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                         builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                         rgb1=np.clip(np.array([0.55, 0.57, 0.6]) * light, 0, 1).tolist(),
                         rgb2=np.clip(np.array([0.25, 0.26, 0.3]) * light, 0, 1).tolist(), width=64, height=64)
        add_field(spec, self.field)
        add_ball(spec, self.field)
        robot_bits = sum(1 << (k + 1) for k in range(len(self.placements)))
        for k, p in enumerate(self.placements):
            nao = mujoco.MjSpec.from_file(str(NAO_XML))
            for key in list(nao.keys):
                nao.delete(key)
            nao.option.timestep = spec.option.timestep  # the world's options win; avoid attach warnings
            own = 1 << (k + 1)
            for g in nao.geoms:
                g.contype = own
                g.conaffinity = WORLD_BIT | (robot_bits & ~own)
                if g.name == "Torso":
                    g.rgba = TEAM_RGBA[p.team]
            for c in nao.cameras:
                c.fovy = cams.fov_y_deg
            frame = spec.worldbody.add_frame()
            spec.attach(nao, prefix=f"{p.robot_id}/", frame=frame)
        return spec

    def _apply_lighting(self) -> None:
        """The scene's `[lighting]`: every light's diffuse and ambient colour and the headlight
        times intensity × tint (the skybox walls are scaled in `_build`)."""
        light = self.scene.lighting.scale()
        m = self.model
        m.light_diffuse[:] *= light
        m.light_ambient[:] *= light
        m.vis.headlight.diffuse[:] = m.vis.headlight.diffuse * light
        m.vis.headlight.ambient[:] = m.vis.headlight.ambient * light

    def _index(self) -> None:
        m = self.model
        self.joint_qadr = np.array([[m.joint(f"{rid}/{n}").qposadr[0] for n in JOINT_NAMES] for rid in self.robot_ids])
        self.joint_dadr = np.array([[m.joint(f"{rid}/{n}").dofadr[0] for n in JOINT_NAMES] for rid in self.robot_ids])
        self.root_qadr = np.array([m.joint(f"{rid}/root").qposadr[0] for rid in self.robot_ids])
        self.root_dadr = np.array([m.joint(f"{rid}/root").dofadr[0] for rid in self.robot_ids])
        self.actuator_ids = np.array([[m.actuator(f"{rid}/{JOINT_NAMES[i]}").id for i in ACTUATED]
                                      for rid in self.robot_ids]).ravel()
        self.actuator_dofs = np.array([[m.joint(f"{rid}/{JOINT_NAMES[i]}").dofadr[0] for i in ACTUATED]
                                       for rid in self.robot_ids]).ravel()
        self.torso_ids = np.array([m.body(f"{rid}/torso").id for rid in self.robot_ids])
        self.imu_site_ids = np.array([m.site(f"{rid}/imu").id for rid in self.robot_ids])

        def sensor_adr(name: str) -> np.ndarray:
            return np.array([m.sensor(f"{rid}/{name}").adr[0] for rid in self.robot_ids])

        self.gyro_adr = sensor_adr("gyro")
        self.acc_adr = sensor_adr("accelerometer")
        fan = len([i for i in range(m.nsensor) if m.sensor(i).name.startswith(f"{self.robot_ids[0]}/SonarLeft")])
        self.sonar_adr = np.stack([np.stack([sensor_adr(f"{side}{i}") for i in range(fan)], axis=1)
                                   for side in ("SonarLeft", "SonarRight")], axis=1)  # (R, 2, fan)
        self.foot_body_ids = np.array([[m.body(f"{rid}/{s}Foot").id for s in "LR"] for rid in self.robot_ids])
        self.sole_geom_ids = np.array([[m.geom(f"{rid}/{s}Sole").id for s in "LR"] for rid in self.robot_ids])
        # geom id -> 2 * robot + foot (0 left, 1 right), or -1
        self.sole_owner = np.full(m.ngeom, -1, dtype=np.int64)
        self.sole_owner[self.sole_geom_ids.ravel()] = np.arange(self.sole_geom_ids.size)
        self.fsr_site_ids = np.array([[[m.site(f"{rid}/{s}Fsr{k}").id for k in ("FL", "RL", "FR", "RR")]
                                       for s in "LR"] for rid in self.robot_ids])
        # per foot (2 * robot + side): the FSR rectangle (x front, x rear, y left, y right) in the foot frame
        local = m.site_pos[self.fsr_site_ids.reshape(-1, 4)][:, :, :2]  # FL, RL, FR, RR
        self.fsr_rect = np.stack([local[:, [0, 2], 0].mean(1), local[:, [1, 3], 0].mean(1),
                                  local[:, [0, 1], 1].mean(1), local[:, [2, 3], 1].mean(1)], axis=1)
        self.robot_body_ids = [np.array([b for b in range(m.nbody) if m.body(b).name.startswith(f"{rid}/")])
                               for rid in self.robot_ids]
        self.robot_geom_ids = [np.array([g for g in range(m.ngeom) if m.geom(g).name.startswith(f"{rid}/")])
                               for rid in self.robot_ids]
        self.camera_ids = {(rid, cam): m.camera(f"{rid}/Camera{cam.capitalize()}").id
                           for rid in self.robot_ids for cam in ("top", "bottom")}
        self.ball_qadr = m.joint("ball").qposadr[0]
        self.ball_dadr = m.joint("ball").dofadr[0]
        self.ball_body = m.body("ball").id

    def _init_torque_limits(self) -> None:
        """Peak torque per actuator (R·21,) and, for the motor model, the no-load speed."""
        cfg = self.robot_config.servo
        names = [JOINT_NAMES[i] for i in ACTUATED]
        if cfg.torque_limit == "motor":
            peak = np.array([STALL_TORQUE_NM[n] * cfg.gear_efficiency for n in names])
        else:
            peak = np.array([JOINTS[JOINT_INDEX[n]].effort_nm for n in names])
        self.torque_peak = np.tile(peak * cfg.torque_limit_scale, len(self.robot_ids))
        self.no_load_speed = np.tile([JOINTS[JOINT_INDEX[n]].velocity_rad_s for n in names], len(self.robot_ids))
        self.model.actuator_forcerange[self.actuator_ids] = np.stack([-self.torque_peak, self.torque_peak], axis=1)

    def _update_torque_limits(self) -> None:
        """DC-motor torque-speed line: driving torque falls linearly from the peak at rest to zero
        at the no-load speed; braking (torque against the motion) keeps the peak."""
        if self.robot_config.servo.torque_limit != "motor":
            return
        dq = self.data.qvel[self.actuator_dofs]
        driving = self.torque_peak * np.clip(1.0 - np.abs(dq) / self.no_load_speed, 0.0, 1.0)
        rng = self.model.actuator_forcerange
        rng[self.actuator_ids, 0] = np.where(dq < 0, -driving, -self.torque_peak)
        rng[self.actuator_ids, 1] = np.where(dq > 0, driving, self.torque_peak)

    def _kp_per_joint(self) -> np.ndarray:
        s = self.robot_config.servo
        kp = np.full(NUM_JOINTS, s.kp_legs_nm_per_rad)
        kp[[JOINT_INDEX["HeadYaw"], JOINT_INDEX["HeadPitch"]]] = s.kp_head_nm_per_rad
        for name in JOINT_NAMES:
            if "Shoulder" in name or "Elbow" in name:
                kp[JOINT_INDEX[name]] = s.kp_arms_nm_per_rad
        return kp

    def _make_robot(self, k: int, p: RobotPlacement) -> SimRobot:
        return SimRobot(k, p.robot_id, p.team, p.number, sensors=lambda: self.sensors, servos=self.servo,
                        cameras={cam: self._camera_info(p.robot_id, cam) for cam in ("top", "bottom")},
                        capture=lambda cam, rid=p.robot_id: self.camera_yuyv(rid, cam),
                        battery=self.robot_config.battery)

    def _camera_info(self, robot_id: str, name: str) -> CameraInfo:
        cams = self.robot_config.cameras
        width, height = (cams.top_width, cams.top_height) if name == "top" else (cams.bottom_width, cams.bottom_height)
        cam_id = self.camera_ids[(robot_id, name)]
        fov_y = np.deg2rad(self.model.cam_fovy[cam_id])
        focal = (height / 2) / np.tan(fov_y / 2)
        fov_x = 2 * np.arctan((width / 2) / focal)
        pose = np.eye(4)
        # camera body frame (x forward, z up) relative to the HeadPitch frame
        mj_rot = np.zeros(9)
        mujoco.mju_quat2Mat(mj_rot, self.model.cam_quat[cam_id])
        r = mj_rot.reshape(3, 3)  # columns: camera x (right), y (up), z (backward) in the head frame
        pose[:3, 0] = -r[:, 2]
        pose[:3, 1] = -r[:, 0]
        pose[:3, 2] = r[:, 1]
        pose[:3, 3] = self.model.cam_pos[cam_id]
        return CameraInfo(name, width, height, float(fov_x), float(fov_y), float(focal), pose)

    # ---------------------------------------------------------------- state
    @property
    def time_s(self) -> float:
        return self.tick * TICK_S

    def reset(self) -> None:
        """Back to the scene's start: every robot standing at its place, the ball at its spot."""
        mujoco.mj_resetData(self.model, self.data)
        self._stepped = False
        self.tick = 0
        self.data.xfrc_applied[:] = 0.0
        self._push_until_tick = -1
        for k, p in enumerate(self.placements):
            self.robots[p.robot_id].reset_devices()
            x, y, yaw = p.pose
            self.place_robot(p.robot_id, x, y, yaw)
        bx, by = self.scene.ball.position_m
        self.move_ball(bx, by)
        mujoco.mj_forward(self.model, self.data)
        self._sense()
        self._notify_state()

    def place_robot(self, robot_id: str, x: float, y: float, yaw_deg: float = 0.0,
                    posture: str = "stand", joints_deg: dict[str, float] | None = None,
                    stiffness: float | None = None) -> None:
        """Put a robot on the field at rest: standing, or lying on its front or back.

        `joints_deg` overrides the stand pose joint by joint; the servos hold the placed pose at
        `stiffness` (default 1 standing, 0 lying).
        """
        k = self._robot_index(robot_id)
        pose = dict(self.robot_config.stand_pose())
        pose.update(joints_deg or {})
        q = np.zeros(NUM_JOINTS)
        for name, deg in pose.items():
            q[JOINT_INDEX[name]] = np.deg2rad(deg)
        q[JOINT_INDEX["RHipYawPitch"]] = q[JOINT_INDEX["LHipYawPitch"]]
        tilt = {"stand": 0.0, "front": np.pi / 2, "back": -np.pi / 2}
        if posture not in tilt:
            raise ValueError(f"posture must be one of {', '.join(tilt)}, got {posture!r}")
        d = self.data
        d.qpos[self.joint_qadr[k]] = q
        a = self.root_qadr[k]
        d.qpos[a:a + 3] = (x, y, 1.0)
        d.qpos[a + 3:a + 7] = _yaw_then_pitch(np.deg2rad(yaw_deg), tilt[posture])
        d.qvel[self.joint_dadr[k]] = 0.0
        b = self.root_dadr[k]
        d.qvel[b:b + 6] = 0.0
        mujoco.mj_kinematics(self.model, d)
        d.qpos[a + 2] += -self._lowest_point(k) + 0.0005
        mujoco.mj_forward(self.model, d)
        self._stepped = False
        if stiffness is None:
            stiffness = 1.0 if posture == "stand" else 0.0
        self.servo.reset(k, q, stiffness)
        self._sense()  # the sensors see the new pose at once (a motion started now starts from it)

    def _lowest_point(self, k: int) -> float:
        """Lowest z of robot k's collision geoms (boxes, capsules, spheres) after mj_kinematics."""
        m, d = self.model, self.data
        lowest = np.inf
        for g in self.robot_geom_ids[k]:
            pos, rot, size = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
            t = m.geom_type[g]
            if t == mujoco.mjtGeom.mjGEOM_BOX:
                corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size
                z = (pos + corners @ rot.T)[:, 2].min()
            elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
                z = pos[2] - abs(rot[2, 2]) * size[1] - size[0]
            else:
                z = pos[2] - size[0]
            lowest = min(lowest, z)
        return float(lowest)

    def move_ball(self, x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> None:
        """Put the ball at (x, y) on the carpet, rolling at (vx, vy) m/s (no slip)."""
        r = self.field.ball.radius_m
        a, b = self.ball_qadr, self.ball_dadr
        self.data.qpos[a:a + 7] = (x, y, r, 1.0, 0.0, 0.0, 0.0)
        self.data.qvel[b:b + 6] = (vx, vy, 0.0, -vy / r, vx / r, 0.0)
        mujoco.mj_forward(self.model, self.data)
        self._stepped = False

    def ball_position(self) -> np.ndarray:
        return self.data.qpos[self.ball_qadr:self.ball_qadr + 3].copy()

    def ball_velocity(self) -> np.ndarray:
        return self.data.qvel[self.ball_dadr:self.ball_dadr + 3].copy()

    def push(self, body: str, impulse_n_s: tuple[float, float, float]) -> None:
        """Apply an impulse (N·s, world frame) at a body's centre of mass, spread over one tick.

        `body` is a MuJoCo body name: `ball`, `blue1/torso`, `red3/LFoot`, ... or a robot id
        (meaning its torso).
        """
        name = f"{body}/torso" if body in self.robots else body
        try:
            bid = self.model.body(name).id
        except KeyError:
            raise KeyError(f"unknown body {body!r}") from None
        self.data.xfrc_applied[bid, :3] += np.asarray(impulse_n_s, float) / TICK_S
        self._push_until_tick = self.tick + 1

    # ---------------------------------------------------------------- snapshots
    def snapshot(self) -> dict:
        """Everything needed to continue exactly from now: MuJoCo integration state, servo delay
        lines, sensor readings, random generators and the simulated devices (picklable)."""
        state = np.empty(mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        servo = self.servo
        m, act = self.model, self.actuator_ids
        replay = None
        if self._stepped:  # the last substep's start and the actuator settings it ran with
            replay = {"state": self._last_substep.copy(), "gain": m.actuator_gainprm[act, 0].copy(),
                      "bias": m.actuator_biasprm[act, 1:3].copy(), "forcerange": m.actuator_forcerange[act].copy()}
        return {
            "tick": self.tick, "physics": state, "push_until_tick": self._push_until_tick, "replay": replay,
            "servo": servo.state(),
            "sensors": self.sensors.copy(),
            "rngs": [rng.bit_generator.state for rng in self.rngs],
            "devices": [robot.device_state() for robot in self.robots.values()],
        }

    def restore(self, snap: dict) -> None:
        """Go back (or forward) to a snapshot of this world; the run continues bit for bit.

        Setting the state alone is not enough for that: after mj_step, MjData's computed fields
        (body positions, contacts, sensor data) belong to the start of the last substep, and the
        robots' software and the oracle read them in the next tick. So a snapshot taken after a
        step replays that substep from its kept start; one taken after a placement runs mj_forward,
        as the placement did."""
        m, d, state = self.model, self.data, mujoco.mjtState.mjSTATE_INTEGRATION
        replay = snap.get("replay")
        if replay is not None:
            act = self.actuator_ids
            m.actuator_gainprm[act, 0] = replay["gain"]
            m.actuator_biasprm[act, 1:3] = replay["bias"]
            m.actuator_forcerange[act] = replay["forcerange"]
            mujoco.mj_setState(m, d, replay["state"], state)
            mujoco.mj_step(m, d)
            self._last_substep[:] = replay["state"]
            self._stepped = True
            now = np.empty_like(snap["physics"])
            mujoco.mj_getState(m, d, now, state)
            if not np.array_equal(now, snap["physics"]):  # cannot happen with a deterministic mj_step
                raise RuntimeError("World.restore: replaying the last substep did not reach the snapshot's state")
        else:
            mujoco.mj_setState(m, d, snap["physics"], state)
            mujoco.mj_forward(m, d)
            self._stepped = False
        self.tick = snap["tick"]
        self._push_until_tick = snap["push_until_tick"]
        self.servo.restore(snap["servo"])
        self.sensors = snap["sensors"].copy()
        for rng, st in zip(self.rngs, snap["rngs"]):
            rng.bit_generator.state = st
        for robot, st in zip(self.robots.values(), snap["devices"]):
            robot.restore_device_state(st)
        self._notify_state()

    def _robot_index(self, robot_id: str) -> int:
        try:
            return self.robot_ids.index(robot_id)
        except ValueError:
            raise KeyError(f"unknown robot {robot_id!r}; robots are {', '.join(self.robot_ids)}") from None

    # ---------------------------------------------------------------- stepping
    def step(self, ticks: int = 1) -> None:
        m, d = self.model, self.data
        act = self.actuator_ids
        for _ in range(ticks):
            for hook in self.before_tick:
                hook(self)
            overlap = self.overlap
            if overlap is not None and self.servo.delay_ticks < 1:
                overlap = None
            started = self.time_s
            self._run_controllers()
            if overlap is None:
                self.servo.advance()
            else:
                self.servo.shift()
            self._update_torque_limits()
            phases = self.servo.phases()
            for k, (nsub, q, s, dq) in enumerate(phases):
                ctrl, kp, kv = self.servo.actuator_arrays(q, s, dq)
                d.ctrl[act] = ctrl
                m.actuator_gainprm[act, 0] = kp
                m.actuator_biasprm[act, 1] = -kp
                m.actuator_biasprm[act, 2] = -kv
                # sensors (100 sonar rays, IMU) are read once per tick, after the last substep: computing
                # them only in that substep gives the same readings at a third less physics time (sensors
                # never feed back into the dynamics)
                last = k == len(phases) - 1
                quiet = nsub - 1 if last else nsub
                if quiet:
                    flags = m.opt.disableflags
                    m.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_SENSOR
                    try:
                        mujoco.mj_step(m, d, nstep=quiet)
                    finally:
                        m.opt.disableflags = flags
                if not last:
                    continue
                # the tick's last substep on its own, its starting state kept: a restore replays it,
                # so everything mj_step leaves in MjData (positions of the step's start, contacts,
                # forces) is as it was, not what an mj_forward of the end state would compute
                mujoco.mj_getState(m, d, self._last_substep, mujoco.mjtState.mjSTATE_INTEGRATION)
                self._stepped = True
                mujoco.mj_step(m, d)
            self.tick += 1
            if self.tick >= self._push_until_tick >= 0:
                d.xfrc_applied[:] = 0.0
                self._push_until_tick = -1
            self._sense()
            if overlap is not None:
                for rid, err, trace in overlap.collect(self):
                    self.controllers.pop(rid, None)
                    self.faults.append((started, rid, err, trace))
                self.servo.push()
            self._notify_state()
            for listener in self.tick_listeners:
                listener(self)

    def _notify_state(self) -> None:
        for listener in self.state_listeners:
            listener(self)

    def _run_controllers(self) -> None:
        """Tick every robot's software; a robot whose software raises is stopped (its servos
        keep their last commands) and reported in `faults`, and the others play on."""
        for rid, controller in list(self.controllers.items()):
            try:
                controller()
            except Exception as err:  # noqa: BLE001 - any bug in one robot must not stop the world
                del self.controllers[rid]
                self.faults.append((self.time_s, rid, f"{type(err).__name__}: {err}",
                                    traceback.format_exc()))

    # ---------------------------------------------------------------- sensing
    def _sense(self) -> None:
        """Compute every robot's sensor readings for this tick (vectorised over robots)."""
        d = self.data
        n = len(self.robot_ids)
        i3 = np.arange(3)
        gyro = d.sensordata[self.gyro_adr[:, None] + i3].copy()
        acc = d.sensordata[self.acc_adr[:, None] + i3].copy()
        noise = self.robot_config.imu
        for k in range(n):
            rng = self.rngs[k]
            gyro[k] += rng.normal(0.0, noise.gyro_noise_rad_s, 3)
            acc[k] += rng.normal(0.0, noise.acc_noise_m_s2, 3)
        rot = d.xmat[self.torso_ids].reshape(n, 3, 3)
        roll = np.arctan2(rot[:, 2, 1], rot[:, 2, 2])
        pitch = np.arctan2(-rot[:, 2, 0], np.hypot(rot[:, 2, 1], rot[:, 2, 2]))
        cfg = self.robot_config.sonar
        rays = d.sensordata[self.sonar_adr]  # -1 where a ray hits nothing
        rays = np.where(rays < 0, np.inf, rays).min(axis=2)
        torque = np.zeros((n, NUM_JOINTS))
        torque[:, ACTUATED] = d.actuator_force[self.actuator_ids].reshape(n, -1)
        self.sensors = SensorState(
            tick=self.tick, time_s=self.time_s, q=d.qpos[self.joint_qadr].copy(), dq=d.qvel[self.joint_dadr].copy(),
            torque=torque, gyro=gyro, acc=acc, angle=np.stack([roll, pitch], axis=1),
            sonar=np.clip(rays, cfg.min_range_m, cfg.max_range_m), fsr=self._fsr_kg())
        for robot in self.robots.values():
            robot.update_battery(TICK_S)

    def _fsr_kg(self) -> np.ndarray:
        """(R, 2, 4) foot force sensors from the sole contacts: each foot's normal force is split
        over its four FSRs by bilinear weights of its centre of pressure, so they sum to it."""
        d = self.data
        n = len(self.robot_ids)
        force = np.zeros(2 * n)
        moment = np.zeros((2 * n, 2))  # force-weighted centre of pressure in the foot frame
        nc = d.ncon
        if nc:
            c = d.contact
            owner = np.maximum(self.sole_owner[c.geom1[:nc]], self.sole_owner[c.geom2[:nc]])
            sel = np.nonzero((owner >= 0) & (c.efc_address[:nc] >= 0))[0]
            if sel.size:
                owner = owner[sel]
                # pyramidal cones: the normal force is the sum of the contact's pyramid-edge forces
                adr = c.efc_address[sel]
                dim = c.dim[sel]
                rows = np.where(dim == 1, 1, 2 * (dim - 1))
                cumulative = np.concatenate(([0.0], np.cumsum(d.efc_force)))
                fn = cumulative[adr + rows] - cumulative[adr]
                feet = self.foot_body_ids.ravel()[owner]
                rot = d.xmat[feet].reshape(-1, 3, 3)
                normal = c.frame[sel, :3]
                fn = fn * np.abs(np.einsum("ki,ki->k", normal, rot[:, :, 2]))
                local = np.einsum("kji,kj->ki", rot, c.pos[sel] - d.xpos[feet])
                np.add.at(force, owner, fn)
                np.add.at(moment, owner, fn[:, None] * local[:, :2])
        loaded = force > 1e-9
        cop = np.zeros((2 * n, 2))
        cop[loaded] = moment[loaded] / force[loaded, None]
        x_front, x_rear, y_left, y_right = self.fsr_rect.T
        wf = np.clip((cop[:, 0] - x_rear) / (x_front - x_rear), 0.0, 1.0)
        wl = np.clip((cop[:, 1] - y_right) / (y_left - y_right), 0.0, 1.0)
        out = (force / 9.81)[:, None] * np.stack([wf * wl, (1 - wf) * wl, wf * (1 - wl), (1 - wf) * (1 - wl)], axis=1)
        return out.reshape(n, 2, 4)

    # ---------------------------------------------------------------- rendering
    def render_camera(self, robot_id: str, camera: str) -> np.ndarray:
        """(H, W, 3) uint8 RGB render of a robot's `top` or `bottom` camera at its configured size,
        before the camera model (`camera_yuyv` is what the camera delivers)."""
        if camera not in ("top", "bottom"):
            raise KeyError(f"unknown camera {camera!r}; cameras are top, bottom")
        cams = self.robot_config.cameras
        w, h = (cams.top_width, cams.top_height) if camera == "top" else (cams.bottom_width, cams.bottom_height)
        self._robot_index(robot_id)
        return self.renderers.render(self.data, self.camera_ids[(robot_id, camera)], w, h)

    def camera_yuyv(self, robot_id: str, camera: str) -> np.ndarray:
        """What a robot's camera delivers now: the render through its camera model (exposure,
        white balance, noise of this tick, ...) as (H, 2W) uint8 YUYV. The same tick gives the
        same frame."""
        rgb = self.render_camera(robot_id, camera)
        return self.camera_models[(robot_id, camera)].capture(rgb, self.tick)

    def close(self) -> None:
        self.renderers.close()

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---------------------------------------------------------------- ground truth
    def torso_pose(self, robot_id: str) -> np.ndarray:
        """(x, y, yaw) of a robot's torso in field coordinates (ground truth)."""
        k = self._robot_index(robot_id)
        rot = self.data.xmat[self.torso_ids[k]].reshape(3, 3)
        x, y, _ = self.data.xpos[self.torso_ids[k]]
        return np.array([x, y, np.arctan2(rot[1, 0], rot[0, 0])])

    def torso_height(self, robot_id: str) -> float:
        return float(self.data.xpos[self.torso_ids[self._robot_index(robot_id)], 2])

    def torso_upright(self, robot_id: str) -> float:
        """Cosine of the torso's tilt from vertical (1 upright, 0 lying)."""
        return float(self.data.xmat[self.torso_ids[self._robot_index(robot_id)]][8])


def _yaw_then_pitch(yaw: float, pitch: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation about world z by yaw, then about the body y by pitch."""
    qz = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    qy = np.array([np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qz, qy)
    return out
