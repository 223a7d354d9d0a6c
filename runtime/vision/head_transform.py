"""HeadTransform: where one camera image looks, from what the robot measured when it was taken.

Reads (per image): the 22 measured joint angles (head yaw/pitch and both legs), the IMU's fused
torso angle (roll, pitch) and the camera's `CameraInfo`. Gives: the camera pose in the robot's
ground frame, pixel -> ground (or any horizontal plane) and point -> pixel projections, the
horizon line, and the field of view on the ground (UPenn's `vcm.image.fovTL/TR/BL/BR/C`).

Ground frame (x forward, y left, z up, metres): origin on the ground plane straight below the
torso origin, z along gravity, x along the torso's heading (the torso's yaw is 0 in it).

Body tilt and height. UPenn's chain starts from the walk's commanded `bodyTilt` and `bodyHeight`
(upenn-runtime.md §9); we use measurements instead:
- tilt = the IMU angle: torso rotation Ry(pitch)·Rx(roll) in the ground frame (the IMU's roll
  and pitch are the x-y-z Euler angles of the torso with yaw removed). This stays right when a
  foot is on its edge or the robot is being pushed, where "the support sole is flat" is not.
  `tilt="legs"` takes it from the lower foot's sole assumed flat on the ground instead (no IMU;
  for comparison, or for an IMU that drifts).
- height = from leg forward kinematics: both soles' corners are put into the tilted torso frame
  and the lowest one is on the ground. So a swing foot, a heel or toe contact all give the
  right height as long as one foot touches the ground.
The head chain is then trans(0, 0, NeckOffsetZ) · Rz(HeadYaw) · Ry(HeadPitch + pitch bias) ·
`CameraInfo.pose_in_head` (UPenn's trans(cameraPos) · rotY(cameraAngle)).

Pixel convention: (px, py) = (image column, image row), origin at the top-left pixel, pixel
(i, j) is centred on integer coordinates (i, j) (so the image spans -0.5 .. width - 0.5), and
the optical axis goes through ((width - 1) / 2, (height - 1) / 2), as UPenn's x0A/y0A. Every
pixel method takes `scale`: the image the coordinates belong to is `scale` times smaller than
the camera image (1 the camera image, 2 label A, 8 label B); its pixel (i, j) covers camera
pixels s·i .. s·i + s − 1, i.e. camera coordinates s·i + (s − 1)/2. Pixel inputs are any
array-likes of one shape (broadcast), outputs arrays of that shape; NaN where the answer does
not exist (a ray above the horizon, a point behind the camera).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from runtime.motion import kinematics as K
from runtime.nao import JOINT_INDEX
from runtime.ports import Body, Camera, CameraInfo

LEG_JOINTS = {side: [JOINT_INDEX[f"{side}{j}"] for j in
                     ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")]
              for side in "LR"}
HEAD_YAW, HEAD_PITCH = JOINT_INDEX["HeadYaw"], JOINT_INDEX["HeadPitch"]
FOV_RANGE_M = 10.0  # field-of-view corners above the horizon or farther away are put this far


def _sole_in_torso(joints_rad: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(foot pose (4, 4), sole corners (4, 3)) of one leg in the torso frame."""
    foot = K.forward_leg(side, joints_rad[LEG_JOINTS[side]])
    return foot, K.sole_corners(side) @ foot[:3, :3].T + foot[:3, 3]


# the sole corners (foot frame) per leg as plain floats, for _lowest_sole
_SOLE = {side: [tuple(c) for c in K.sole_corners(side).tolist()] for side in "LR"}


def _lowest_sole(q, side: str, up: tuple[float, float, float]) -> float:
    """Height along `up` (the ground's up direction in the torso frame) of one sole's lowest corner,
    in the torso frame: K.forward_leg's chain on plain floats, carried as the row vector up · R
    (per frame, the 3x3 products of the chain cost more than the few numbers wanted)."""
    q0, q1, q2, q3, q4, q5 = (q[j] for j in LEG_JOINTS[side])
    w0, w1, w2 = up
    z = (K.HIP_OFFSET_Y_M if side == "L" else -K.HIP_OFFSET_Y_M) * w1 - K.HIP_OFFSET_Z_M * w2
    t = K._HYP_TILT_RAD[side]
    for axis, a in (("x", t), ("z", K._HYP_SIGN[side] * q0), ("x", -t), ("x", q1), ("y", q2),
                    ("thigh", 0.0), ("y", q3), ("tibia", 0.0), ("y", q4), ("x", q5), ("foot", 0.0)):
        if axis == "x":  # w · Rx(a)
            c, s = math.cos(a), math.sin(a)
            w1, w2 = w1 * c + w2 * s, -w1 * s + w2 * c
        elif axis == "y":  # w · Ry(a)
            c, s = math.cos(a), math.sin(a)
            w0, w2 = w0 * c - w2 * s, w0 * s + w2 * c
        elif axis == "z":  # w · Rz(a)
            c, s = math.cos(a), math.sin(a)
            w0, w1 = w0 * c + w1 * s, -w0 * s + w1 * c
        else:  # a link along the current frame's -z
            z -= {"thigh": K.THIGH_LENGTH_M, "tibia": K.TIBIA_LENGTH_M, "foot": K.FOOT_HEIGHT_M}[axis] * w2
    return z + min(w0 * x + w1 * y + w2 * zc for x, y, zc in _SOLE[side])


def _yaw_removed(rot: np.ndarray) -> np.ndarray:
    """Ry(pitch)·Rx(roll) of a rotation R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    roll = np.arctan2(rot[2, 1], rot[2, 2])
    pitch = np.arctan2(-rot[2, 0], np.hypot(rot[2, 1], rot[2, 2]))
    return K.rot_y(pitch) @ K.rot_x(roll)


@dataclass(frozen=True)
class HeadTransform:
    """Camera geometry of one image. Build it with `from_measurements` or `measure`."""

    camera: CameraInfo
    torso_in_ground: np.ndarray  # (4, 4)
    camera_in_ground: np.ndarray  # (4, 4) camera body frame: x along the optical axis, y left, z up
    support: str  # "L" or "R": the foot whose sole is lowest (the one on the ground)

    # ------------------------------------------------------------ construction
    @classmethod
    def from_measurements(cls, camera: CameraInfo, joints_rad, imu_angle_rad=None, *,
                          head_angles_rad=None, head_pitch_bias_rad: float = 0.0,
                          tilt: Literal["imu", "legs"] = "imu") -> "HeadTransform":
        """`joints_rad`: the 22 measured joint angles; `imu_angle_rad`: (roll, pitch) of the IMU
        (needed for tilt="imu"); `head_angles_rad`: (yaw, pitch) at capture if not the joints'."""
        q = np.asarray(joints_rad, dtype=float)
        if q.shape != (22,):
            raise ValueError(f"HeadTransform needs the 22 joint angles, got shape {q.shape}")
        yaw, pitch = (q[HEAD_YAW], q[HEAD_PITCH]) if head_angles_rad is None else map(float, head_angles_rad)
        if tilt == "imu" and imu_angle_rad is not None:  # the cognition loop's case, on plain floats
            roll, body_pitch = (float(a) for a in imu_angle_rad)
            rot = K.rot_y(body_pitch) @ K.rot_x(roll)
            cp = math.cos(body_pitch)
            up = (-math.sin(body_pitch), cp * math.sin(roll), cp * math.cos(roll))  # rot's last row
            ql = q.tolist()
            lowest = {side: _lowest_sole(ql, side, up) for side in "LR"}
            support = min(lowest, key=lowest.get)
            torso = K.transform(rot, (0.0, 0.0, -lowest[support]))
            cam = torso @ K.head_in_torso(yaw, pitch + head_pitch_bias_rad) @ np.asarray(camera.pose_in_head, float)
            return cls(camera, torso, cam, support)
        feet = {side: _sole_in_torso(q, side) for side in "LR"}
        if tilt == "imu":
            if imu_angle_rad is None:
                raise ValueError("tilt='imu' needs imu_angle_rad (roll, pitch)")
            roll, body_pitch = (float(a) for a in imu_angle_rad)
            rot = K.rot_y(body_pitch) @ K.rot_x(roll)
        elif tilt == "legs":
            # the foot lower along the torso's z stands on the ground with its sole flat
            side = min("LR", key=lambda s: feet[s][0][2, 3])
            rot = _yaw_removed(feet[side][0][:3, :3].T)
        else:
            raise ValueError(f"tilt must be 'imu' or 'legs', got {tilt!r}")
        lowest = {side: float((corners @ rot.T)[:, 2].min()) for side, (_, corners) in feet.items()}
        support = min(lowest, key=lowest.get)
        torso = K.transform(rot, (0.0, 0.0, -lowest[support]))
        cam = torso @ K.head_in_torso(yaw, pitch + head_pitch_bias_rad) @ np.asarray(camera.pose_in_head, float)
        return cls(camera, torso, cam, support)

    @classmethod
    def measure(cls, body: Body, camera: Camera, name: str, **kw) -> "HeadTransform":
        """From the ports right now (the cognition loop uses the values stored with the image)."""
        return cls.from_measurements(camera.info(name), body.joint_positions_rad(), body.imu().angle_rad, **kw)

    # ------------------------------------------------------------ pose
    @property
    def position_m(self) -> np.ndarray:
        """Camera centre in the ground frame."""
        return self.camera_in_ground[:3, 3].copy()

    @property
    def rotation(self) -> np.ndarray:
        return self.camera_in_ground[:3, :3].copy()

    @property
    def torso_height_m(self) -> float:
        return float(self.torso_in_ground[2, 3])

    @property
    def optical_axis_pitch_rad(self) -> float:
        """Angle of the optical axis below the horizontal (positive looking down)."""
        return float(np.arcsin(np.clip(-self.camera_in_ground[2, 0], -1.0, 1.0)))

    def focal_px(self, scale: float = 1.0) -> float:
        return self.camera.focal_px / scale

    def centre_px(self, scale: float = 1.0) -> tuple[float, float]:
        """The optical axis' pixel in an image `scale` times smaller than the camera's."""
        return (self.camera.width / scale - 1) / 2, (self.camera.height / scale - 1) / 2

    def size_px(self, scale: float = 1.0) -> tuple[float, float]:
        return self.camera.width / scale, self.camera.height / scale

    # ------------------------------------------------------------ projections
    def rays(self, px, py, scale: float = 1.0) -> np.ndarray:
        """(..., 3) unit directions in the ground frame of the rays through the pixels."""
        px, py = np.broadcast_arrays(np.asarray(px, float), np.asarray(py, float))
        cx, cy = self.centre_px(scale)
        d = np.stack([np.full(px.shape, self.focal_px(scale)), cx - px, cy - py], axis=-1)
        d = d @ self.camera_in_ground[:3, :3].T
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def project(self, px, py, z: float = 0.0, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Ground-frame (x, y) where the pixels' rays meet the horizontal plane at height `z`
        (0 the ground; the ball radius for the ball's centre). NaN where a ray does not reach
        the plane in front of the camera."""
        d = self.rays(px, py, scale)
        c = self.camera_in_ground[:3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (z - c[2]) / d[..., 2]
        t = np.where(t > 0, t, np.nan)
        return c[0] + t * d[..., 0], c[1] + t * d[..., 1]

    def pixel_of(self, x, y, z=0.0, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(px, py) of ground-frame points; NaN for points behind the camera (may be outside the image)."""
        m = self.camera_in_ground
        dx = np.asarray(x, float) - m[0, 3]
        dy = np.asarray(y, float) - m[1, 3]
        dz = np.asarray(z, float) - m[2, 3]
        # (p - c) @ R, the point in the camera frame, written out: no stacking of tiny arrays
        forward = dx * m[0, 0] + dy * m[1, 0] + dz * m[2, 0]
        left = dx * m[0, 1] + dy * m[1, 1] + dz * m[2, 1]
        up = dx * m[0, 2] + dy * m[1, 2] + dz * m[2, 2]
        depth = np.where(forward > 1e-9, forward, np.nan)
        f = self.focal_px(scale)
        cx, cy = self.centre_px(scale)
        return cx - f * left / depth, cy - f * up / depth

    def in_image(self, px, py, scale: float = 1.0) -> np.ndarray:
        w, h = self.size_px(scale)
        px, py = np.asarray(px, float), np.asarray(py, float)
        return (px >= -0.5) & (px <= w - 0.5) & (py >= -0.5) & (py <= h - 0.5)

    # ------------------------------------------------------------ horizon and field of view
    def horizon_row(self, px, scale: float = 1.0) -> np.ndarray:
        """Image row of the horizon (the ground plane's vanishing line) at columns `px`. Rows
        below it see the ground. ±inf where the horizon is vertical (the camera rolled 90°)."""
        n = self.camera_in_ground[2, :3]  # the ground's up direction in the camera frame
        f = self.focal_px(scale)
        cx, cy = self.centre_px(scale)
        with np.errstate(divide="ignore", invalid="ignore"):
            return cy + (n[0] * f + n[1] * (cx - np.asarray(px, float))) / n[2]

    def horizon_points(self, scale: float = 1.0) -> np.ndarray:
        """(2, 2) the horizon at the image's left and right edge: [[px0, py0], [px1, py1]]."""
        w, _ = self.size_px(scale)
        cols = np.array([-0.5, w - 0.5])
        return np.stack([cols, self.horizon_row(cols, scale)], axis=1)

    def fov_on_ground(self, max_range_m: float = FOV_RANGE_M, scale: float = 1.0) -> dict[str, np.ndarray]:
        """The image's corners and centre on the ground, (x, y) each: keys TL, TR, BL, BR, C
        (UPenn's vcm.image.fovTL ... fovC). A ray that misses the ground or meets it farther
        than `max_range_m` from the camera's foot point is cut at that horizontal distance."""
        w, h = self.size_px(scale)
        cx, cy = self.centre_px(scale)
        f = self.focal_px(scale)
        m = self.camera_in_ground
        (r00, r01, r02, c0), (r10, r11, r12, c1), (r20, r21, r22, c2) = m[:3].tolist()
        out = {}
        # five rays once per frame: plain floats (numpy on 5-element arrays costs more than the arithmetic)
        for name, px, py in (("TL", -0.5, -0.5), ("TR", w - 0.5, -0.5), ("BL", -0.5, h - 0.5),
                             ("BR", w - 0.5, h - 0.5), ("C", cx, cy)):
            u, v = cx - px, cy - py
            d0, d1, d2 = r00 * f + r01 * u + r02 * v, r10 * f + r11 * u + r12 * v, r20 * f + r21 * u + r22 * v
            norm = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            d0, d1, d2 = d0 / norm, d1 / norm, d2 / norm
            t = -c2 / d2 if d2 != 0.0 else math.nan
            if t > 0:  # the ray meets the ground in front of the camera
                gx, gy = c0 + t * d0, c1 + t * d1
                far = not math.isfinite(gx) or math.hypot(gx - c0, gy - c1) > max_range_m
            else:
                far = True
            if far:  # cut at max_range_m horizontally
                horizontal = math.hypot(d0, d1)
                k = max_range_m / horizontal if horizontal > 0.0 else math.inf
                gx, gy = c0 + k * d0, c1 + k * d1
            out[name] = np.array([gx, gy])
        return out
