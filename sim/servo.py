"""NAO joint servos for all robots of a world, vectorised: delay, velocity limit, stiffness.

The runtime sets 22 position commands and stiffnesses per tick. Per robot and joint:
- the command is clamped to the joint limits and slew-limited to the joint's velocity limit
  (the DCM's per-cycle step limit),
- it reaches the motor `delay` later (a ring buffer of ticks; a delay that is not a whole
  number of ticks switches mid-tick, at a physics substep),
- the MuJoCo position actuator's gain is kp·stiffness, so stiffness 0 leaves the joint limp,
- torque is clamped by the actuator's forcerange, which sim.world sets every tick from the
  motor's torque-speed line (configs/robot/nao.toml `torque_limit`).
LHipYawPitch drives the shared hip motor; the RHipYawPitch command is ignored, as on the robot.
"""
from __future__ import annotations

import numpy as np

from runtime.nao import JOINT_INDEX, JOINT_MAX_RAD, JOINT_MIN_RAD, JOINTS, NUM_JOINTS

ACTUATED = np.array([i for i, j in enumerate(JOINTS) if j.name != "RHipYawPitch"])
VELOCITY_RAD_S = np.array([j.velocity_rad_s for j in JOINTS])


class ServoBank:
    def __init__(self, n_robots: int, kp_per_joint: np.ndarray, kv: float, velocity_scale: float,
                 tick_s: float, substeps: int, delay_s: float, initial_q: np.ndarray):
        self.n = n_robots
        self.kp = np.asarray(kp_per_joint, dtype=float)[ACTUATED]  # (21,)
        self.kv = kv
        self.max_step = VELOCITY_RAD_S * velocity_scale * tick_s  # rad per tick, (22,)
        delay_substeps = int(round(delay_s / (tick_s / substeps)))
        self.delay_ticks, self.switch_substep = divmod(delay_substeps, substeps)
        self.substeps = substeps
        # buffer[k] holds the slewed command issued k ticks ago (k = 0: this tick)
        depth = self.delay_ticks + 3
        self.tick_s = tick_s
        self.q_buffer = np.broadcast_to(np.asarray(initial_q, float), (depth, n_robots, NUM_JOINTS)).copy()
        self.s_buffer = np.zeros((depth, n_robots, NUM_JOINTS))
        self.command = self.q_buffer[0].copy()  # what the runtime asked for (before slew), (R, 22)
        self.stiffness = np.zeros((n_robots, NUM_JOINTS))

    def reset(self, robot: int, q: np.ndarray, stiffness: float | np.ndarray) -> None:
        """Forget pending commands of one robot: it holds `q` at `stiffness` from now on."""
        self.q_buffer[:, robot] = q
        self.s_buffer[:, robot] = stiffness
        self.command[robot] = q
        self.stiffness[robot] = stiffness

    # every robot sets commands and stiffness each tick: copyto(where=mask) and minimum/maximum do what
    # boolean indexing and np.clip do at half their cost (same values; NaN stays NaN)
    def set_command(self, robot: int, q: np.ndarray, mask: np.ndarray | None = None) -> None:
        if mask is None:
            self.command[robot] = q
        else:
            np.copyto(self.command[robot], q, where=mask)

    def set_stiffness(self, robot: int, s: np.ndarray | float, mask: np.ndarray | None = None) -> None:
        s = np.minimum(np.maximum(s, 0.0), 1.0)
        if mask is None:
            self.stiffness[robot] = s
        else:
            np.copyto(self.stiffness[robot], s, where=mask)

    def applied(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, 22) positions and stiffnesses the motors apply now (the end of the delay line)."""
        return self.q_buffer[self.delay_ticks], self.s_buffer[self.delay_ticks]

    _STATE = ("q_buffer", "s_buffer", "command", "stiffness")

    def state(self) -> dict[str, np.ndarray]:
        """Copies of everything that changes while running (delay lines, commands): picklable."""
        return {k: getattr(self, k).copy() for k in self._STATE}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        for k in self._STATE:
            getattr(self, k)[...] = state[k]

    def advance(self) -> None:
        """Start a tick: push this tick's (clamped, slew-limited) commands into the delay line."""
        target = np.clip(self.command, JOINT_MIN_RAD, JOINT_MAX_RAD)
        target[:, JOINT_INDEX["RHipYawPitch"]] = target[:, JOINT_INDEX["LHipYawPitch"]]
        previous = self.q_buffer[0]
        slewed = previous + np.clip(target - previous, -self.max_step, self.max_step)
        self.q_buffer[1:] = self.q_buffer[:-1].copy()
        self.s_buffer[1:] = self.s_buffer[:-1].copy()
        self.q_buffer[0] = slewed
        self.s_buffer[0] = self.stiffness

    # Process mode (sim/procs) splits `advance` so that physics can run while the robots compute this
    # tick's commands: with a delay of at least one tick, this tick's physics never reads buffer[0].
    # shift() then push() gives the same buffers as advance().
    def shift(self) -> None:
        """The first half of `advance`: age the delay lines (buffer[0] is stale until `push`)."""
        self.q_buffer[1:] = self.q_buffer[:-1].copy()
        self.s_buffer[1:] = self.s_buffer[:-1].copy()

    def push(self) -> None:
        """The second half of `advance`: this tick's (clamped, slew-limited) commands into buffer[0]."""
        target = np.clip(self.command, JOINT_MIN_RAD, JOINT_MAX_RAD)
        target[:, JOINT_INDEX["RHipYawPitch"]] = target[:, JOINT_INDEX["LHipYawPitch"]]
        previous = self.q_buffer[1]
        self.q_buffer[0] = previous + np.clip(target - previous, -self.max_step, self.max_step)
        self.s_buffer[0] = self.stiffness

    def phases(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """[(substeps, q, stiffness, target velocity)] to apply in order during this tick."""

        def phase(k: int):
            return self.q_buffer[k], self.s_buffer[k], (self.q_buffer[k] - self.q_buffer[k + 1]) / self.tick_s

        late = phase(self.delay_ticks)
        if self.switch_substep == 0:
            return [(self.substeps, *late)]
        return [(self.switch_substep, *phase(self.delay_ticks + 1)), (self.substeps - self.switch_substep, *late)]

    def actuator_arrays(self, q: np.ndarray, s: np.ndarray, dq: np.ndarray):
        """(ctrl, kp·s, kv·s) flattened over robots in actuator order.

        The damping acts on the velocity error: MuJoCo's position actuator damps the joint
        velocity only (force = kp·(ctrl − q) − kv·q̇), so the target velocity `dq` is fed forward
        through ctrl (ctrl = q + kv/kp·dq). Without it a slewing joint could never reach its
        velocity limit.
        """
        s_act = s[:, ACTUATED]
        kp, kv = self.kp * s_act, self.kv * s_act
        ctrl = q[:, ACTUATED] + np.divide(kv, kp, out=np.zeros_like(kp), where=kp > 0) * dq[:, ACTUATED]
        return ctrl.ravel(), kp.ravel(), kv.ravel()
