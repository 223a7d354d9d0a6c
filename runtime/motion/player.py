"""Keyframe player: plays a `KeyframeMotion` on the `Body`, one 10 ms tick at a time.

Reads:  Body.time_s, Body.joint_positions_rad (once, when a motion starts), Body.stiffness.
Writes: Body joint commands and stiffness; `mcm.motion` keyframe/frame/frames/phase/progress/
        playing (through `publish`, if given a table writer).

As in the UPenn player (reference §3.3) the first frame starts from the measured joint positions
and every frame moves from the previous target to its own in its duration; unlike it, a frame
may ease in and out (cosine) and carries its own stiffness.
"""
from __future__ import annotations

import numpy as np

from runtime.motion.keyframes import KeyframeMotion, blend
from runtime.ports import Body

# Blackboard tables (through the writer its owner gives `publish`)
READS: tuple[str, ...] = ()
WRITES = ("mcm.motion",)


class KeyframePlayer:
    def __init__(self, body: Body):
        self.body = body
        self.motion: KeyframeMotion | None = None
        self.frame = 0  # 0-based index of the frame being interpolated
        self.phase = 0.0  # 0..1 within that frame
        self.finished = False
        self._t0 = 0.0
        self._frame_t0 = 0.0

    @property
    def playing(self) -> bool:
        return self.motion is not None and not self.finished

    def play(self, motion: KeyframeMotion) -> None:
        """Start `motion` now, from where the joints are."""
        self.motion = motion
        start_q = self.body.joint_positions_rad()
        self._targets = motion.targets_rad(start_q)
        self._sources = np.vstack([start_q, self._targets[:-1]])
        self._stiffness = motion.stiffness_per_frame()
        self._interp = [f.interpolation for f in motion.frames]
        self._durations = np.array([f.duration_s for f in motion.frames])
        self._t0 = self._frame_t0 = self.body.time_s()
        self.frame, self.phase, self.finished = 0, 0.0, False
        self.body.set_stiffness(self._stiffness[0])

    def stop(self) -> None:
        """Stop where the joints are now (the servos hold the current command)."""
        if self.motion is not None and not self.finished:
            self.finished = True
            self.body.set_joint_commands_rad(self.body.joint_positions_rad())

    def tick(self) -> bool:
        """Advance one tick; returns True while the motion is still playing."""
        if not self.playing:
            return False
        t = self.body.time_s()
        # move on to later frames whose start has passed (a short frame may end within one tick)
        while self.frame < len(self._durations) and t - self._frame_t0 >= self._durations[self.frame]:
            self._frame_t0 += self._durations[self.frame]
            self.frame += 1
            if self.frame < len(self._durations):
                self.body.set_stiffness(self._stiffness[self.frame])
        if self.frame >= len(self._durations):
            self.frame, self.phase, self.finished = len(self._durations) - 1, 1.0, True
            self.body.set_joint_commands_rad(self._targets[-1])
            return False
        self.phase = (t - self._frame_t0) / self._durations[self.frame]
        w = blend(self.phase, self._interp[self.frame])
        q = self._sources[self.frame] + w * (self._targets[self.frame] - self._sources[self.frame])
        self.body.set_joint_commands_rad(q)
        return True

    def progress(self) -> float:
        """0..1 of the motion's total time."""
        if self.motion is None:
            return 0.0
        if self.finished:
            return 1.0
        total = float(self._durations.sum())
        return min(1.0, (self.body.time_s() - self._t0) / total) if total > 0 else 1.0

    def status(self) -> dict:
        """The fields this player owns in `mcm.motion`."""
        return {
            "keyframe": self.motion.name if self.motion else "",
            "frame": float(self.frame + 1 if self.motion else 0),  # 1-based, as the editor numbers frames
            "frames": float(len(self.motion.frames) if self.motion else 0),
            "phase": float(self.phase),
            "progress": float(self.progress()),
            "playing": float(self.playing),
        }
