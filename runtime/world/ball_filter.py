"""Ball filter: the ball's position and velocity in the robot's ground frame (x ahead, y left, m).

    f = BallFilter(load_ball_filter_params())
    each frame:  f.predict(t, odom=(dx, dy, da))     # pose delta in the previous robot frame (m, m, rad)
                 f.observe(t, x, y)                  # a detection (vcm.ball v[0], v[1]); True if used
                 f.fields(t)                         # the wcm.ball fields (x, y, t, velx, vely, p, ...)

Model. A constant-velocity Kalman filter over (x, y, vx, vy) with rolling friction: the speed falls
by `decel_m_s2` while above `decel_linear_below_m_s` and exponentially below it (as our simulated
ball does: measured in MuJoCo, configs/world/ball.toml), so a ball left unseen comes to rest, and `v_inf` is
the point where it will stop. Process noise: white acceleration `accel_sd_m_s2`. The covariance is
propagated with the motion's scalar factors (a linearisation; exact for the mean).

Observation (UPenn detectBall / Filter2D, upenn-runtime.md §8): range error dr = `obs_dr_frac`·r and
bearing error da = `obs_da_deg`, i.e. the covariance diag(dr², (r·da)²) rotated from range/bearing
into x/y. UPenn runs two 1-D filters on range and bearing; ours is one filter in x/y, with velocity.

Odometry: the robot moved by (dx, dy, da) in its previous frame; position and velocity are carried
into the new frame (velocity is the ball's over the ground, expressed in the robot's axes: the
robot's own motion is not in it), and the position variance grows by (`odom_var_frac` · the
ball's apparent displacement)² (UPenn: "odometry adds 10 % of the motion to the variance").

Confidence p (UPenn World.lua, γ = `gamma`): one frame = from one `predict` to the next; `predict`
moves p toward 0 (p ← (1 − γ)·p), the frame's first used detection moves it toward 1 instead
(p ← (1 − γ)·p + γ). `locked_on`: the ball was used in at least `lock_min_seen` of the last
`lock_window` frames (4 of 10: the cameras alternate top, top, bottom, bottom, so a ball only one
camera sees is in 4 to 6 of any 10 frames).

Outliers: a detection whose innovation is beyond the gate (Mahalanobis² > `gate_chi2`, with the
detection error taken at the predicted position, so a far-off detection cannot widen its own gate)
is not used and counted (`outliers`); `reinit_after` consecutive outliers that agree with each other
(within `reinit_agree_m`, carried through odometry) mean the ball was moved: the filter restarts at
the last one, at rest (`reinits`; that outlier is counted too). A detection after the ball was unseen for `lost_after_s` also restarts it.

Bad input: a detection with NaN/inf, a range beyond `max_range_m` or nearer than `min_range_m` (inside
the robot's legs) is dropped and counted (`dropped`); bad odometry (NaN/inf, a step above
`max_odom_step_m` or a turn above `max_odom_turn_deg`) likewise (`dropped_odom`). A non-finite time
does not advance the filter (`bad_time`), nor does one earlier than the estimate's. The state is
checked after every step: should it ever be non-finite, the filter resets (`resets`) rather than
reporting NaN.

Hot path: plain floats (33 Hz × 10 robots; numpy costs more than it saves on 2×2 blocks). The state
is plain attributes, so a filter pickles. Covariance as 2×2 blocks: position P (pxx, pxy, pyy),
velocity V (vxx, vxy, vyy) and their cross-covariance C = E[p vᵀ] (cxx, cxy, cyx, cyy).
"""
from __future__ import annotations

import math
from pathlib import Path

from pydantic import Field, model_validator

from runtime.config import Strict, load_config

DEFAULT_PATH = Path(__file__).resolve().parents[2] / "configs" / "world" / "ball.toml"
TINY = 1e-12


def _f(default: float, unit: str, description: str, **bounds):
    return Field(default, description=description, json_schema_extra={"unit": unit}, **bounds)


class BallFilterParams(Strict):
    """configs/world/ball.toml: the ball filter's noise, friction, confidence and gating."""

    # observation (UPenn detectBall: dr = 0.25 r, da = 10°)
    obs_dr_frac: float = _f(0.25, "1", "range error of a detection per metre of range (UPenn dr = 0.25·r)",
                            ge=0.0, le=2.0)
    obs_da_deg: float = _f(10.0, "deg", "bearing error of a detection (UPenn da = 10°)", ge=0.0, le=90.0)
    obs_min_sd_m: float = _f(0.02, "m", "floor of a detection's position error in x and y", gt=0.0, le=1.0)
    # motion
    decel_m_s2: float = _f(0.4, "m/s^2", "rolling friction: the speed falls at this rate while above "
                           "decel_linear_below_m_s", gt=0.0, le=20.0)
    decel_linear_below_m_s: float = _f(0.3, "m/s", "below this speed the friction is proportional to the speed "
                                       "(exponential decay, time constant this / decel_m_s2)", gt=0.0, le=5.0)
    accel_sd_m_s2: float = _f(0.5, "m/s^2", "process noise: white acceleration of the ball", ge=0.0, le=50.0)
    max_speed_m_s: float = _f(6.0, "m/s", "the estimated speed is capped here (a hard kick is about 3 m/s)",
                              gt=0.0, le=50.0)
    init_vel_sd_m_s: float = _f(2.0, "m/s", "velocity uncertainty of a filter (re)started at a detection",
                                gt=0.0, le=20.0)
    max_pos_sd_m: float = _f(10.0, "m", "the position uncertainty grows no further than this", gt=0.0, le=100.0)
    max_dt_s: float = _f(5.0, "s", "longest time step predicted at once (a clock jump is cut to this)",
                         gt=0.0, le=60.0)
    # odometry (UPenn: 10 % of the motion added to the variance)
    odom_var_frac: float = _f(0.10, "1", "position sd added per metre of the ball's apparent motion from odometry "
                              "(UPenn 10 %)", ge=0.0, le=2.0)
    max_odom_step_m: float = _f(1.0, "m", "odometry steps longer than this are dropped as bad input",
                                gt=0.0, le=10.0)
    max_odom_turn_deg: float = _f(180.0, "deg", "odometry turns larger than this are dropped as bad input",
                                  gt=0.0, le=360.0)
    # confidence (UPenn World.lua: ball.p with gamma 0.3)
    gamma: float = _f(0.3, "1", "p moves this share toward 1 in a frame with the ball, toward 0 without",
                      gt=0.0, le=1.0)
    lock_window: int = _f(10, "frames", "frames looked back for locked_on", ge=1, le=60)
    lock_min_seen: int = _f(4, "frames", "locked_on when the ball was used in at least this many of them",
                            ge=1, le=60)
    lost_after_s: float = _f(3.0, "s", "a detection after the ball was unseen this long restarts the filter",
                             gt=0.0, le=600.0)
    # outliers and bad input
    gate_chi2: float = _f(13.8, "1", "a detection whose Mahalanobis distance² to the prediction exceeds this is an "
                          "outlier (13.8: 99.9 % for 2 dof)", gt=0.0, le=1e4)
    reinit_after: int = _f(3, "frames", "this many consecutive agreeing outliers restart the filter at the last one "
                           "(the ball was moved)", ge=1, le=100)
    reinit_agree_m: float = _f(0.5, "m", "consecutive outliers agree when this close to each other", gt=0.0, le=10.0)
    max_range_m: float = _f(15.0, "m", "detections farther than this are dropped as bad input", gt=0.0, le=100.0)
    min_range_m: float = _f(0.05, "m", "detections nearer than this (the ball's centre inside the robot's legs) are "
                            "dropped as bad input", ge=0.0, le=1.0)


    @model_validator(mode="after")
    def _lock_fits_window(self) -> "BallFilterParams":
        if self.lock_min_seen > self.lock_window:
            raise ValueError(f"lock_min_seen ({self.lock_min_seen}) must be at most lock_window ({self.lock_window})")
        return self


def load_ball_filter_params(path: str | Path = DEFAULT_PATH) -> BallFilterParams:
    """configs/world/ball.toml (or another file) validated; raises runtime.config.ConfigError."""
    return load_config(path, BallFilterParams)


def _number(v) -> float:
    """v as a float; NaN for anything that is not a number."""
    try:
        return float(v)
    except (TypeError, ValueError, OverflowError):
        return math.nan


def roll(speed: float, dt: float, decel: float, v_lin: float) -> tuple[float, float]:
    """(speed after dt, distance rolled) of a ball rolling at `speed` under the friction model."""
    tau = v_lin / decel
    dist = 0.0
    if speed > v_lin:
        t1 = (speed - v_lin) / decel  # time until the speed reaches v_lin
        if dt <= t1:
            s2 = speed - decel * dt
            return s2, 0.5 * (speed + s2) * dt
        dist = 0.5 * (speed + v_lin) * t1
        dt -= t1
        speed = v_lin
    e = math.exp(-dt / tau)
    return speed * e, dist + speed * tau * (1.0 - e)


def rest_distance(speed: float, decel: float, v_lin: float) -> float:
    """How far a ball rolling at `speed` rolls before it stops."""
    tau = v_lin / decel
    if speed > v_lin:
        return (speed * speed - v_lin * v_lin) / (2.0 * decel) + v_lin * tau
    return speed * tau


def ball_in_field(pose: tuple[float, float, float], x: float, y: float, vx: float, vy: float
                  ) -> tuple[float, float, float, float]:
    """A robot-frame ball position and velocity in the field frame, for a robot at pose (x, y, heading)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose[0] + c * x - s * y, pose[1] + s * x + c * y, c * vx - s * vy, s * vx + c * vy


class BallFilter:
    """The ball's position and velocity in the robot frame (see the module docstring)."""

    def __init__(self, params: BallFilterParams | None = None):
        self.params = params if params is not None else BallFilterParams()
        # bad-input and event counters (kept over reset())
        self.dropped = 0        # detections dropped as bad input
        self.dropped_odom = 0   # odometry steps dropped as bad input
        self.outliers = 0       # detections outside the gate (not used)
        self.reinits = 0        # restarts: agreeing outliers, or a detection after the ball was lost
        self.bad_time = 0       # predict/observe times that were not finite (the filter did not advance)
        self.resets = 0         # numerical resets (never expected)
        self.updates = 0        # detections used
        self.reset()

    # ------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the ball: no estimate, p = 0 (the counters are kept)."""
        self.initialised = False  # a detection has been used since the last reset
        self.time = None          # time the estimate is for (s); None until the first call
        self.t_seen = 0.0         # time of the last used detection (UPenn: 0 before the first)
        self.x = self.y = self.vx = self.vy = 0.0
        big = self.params.max_pos_sd_m ** 2
        self.pxx, self.pxy, self.pyy = big, 0.0, big
        self.vxx, self.vxy, self.vyy = self.params.init_vel_sd_m_s ** 2, 0.0, self.params.init_vel_sd_m_s ** 2
        self.cxx = self.cxy = self.cyx = self.cyy = 0.0
        self.p = 0.0
        self.history = 0          # bit i set: the ball was used i frames ago (bit 0: this frame)
        self.seen_frame = False   # a detection was used in the current frame
        self.streak = 0           # consecutive agreeing outliers
        self.ox = self.oy = 0.0   # the last outlier (robot frame, carried through odometry)

    def _start(self, t: float, x: float, y: float, rxx: float, rxy: float, ryy: float) -> None:
        """(Re)start the estimate at a detection: its position and covariance, velocity 0."""
        self.x, self.y, self.vx, self.vy = x, y, 0.0, 0.0
        self.pxx, self.pxy, self.pyy = rxx, rxy, ryy
        sv = self.params.init_vel_sd_m_s ** 2
        self.vxx, self.vxy, self.vyy = sv, 0.0, sv
        self.cxx = self.cxy = self.cyx = self.cyy = 0.0
        self.initialised = True
        self.streak = 0

    def _check(self) -> None:
        """Cap the speed and the position uncertainty; reset if anything became non-finite."""
        total = (self.x + self.y + self.vx + self.vy + self.pxx + self.pxy + self.pyy + self.vxx + self.vxy
                 + self.vyy + self.cxx + self.cxy + self.cyx + self.cyy + self.p)
        if not math.isfinite(total):
            self.resets += 1
            self.reset()
            return
        p = self.params
        s = math.hypot(self.vx, self.vy)
        if s > p.max_speed_m_s:
            k = p.max_speed_m_s / s
            self.vx *= k
            self.vy *= k
        cap = p.max_pos_sd_m ** 2
        if self.pxx > cap or self.pyy > cap:
            k = cap / max(self.pxx, self.pyy)  # shrink the block as a whole: stays positive definite
            self.pxx *= k
            self.pxy *= k
            self.pyy *= k
            r = math.sqrt(k)
            self.cxx *= r
            self.cxy *= r
            self.cyx *= r
            self.cyy *= r

    # ------------------------------------------------------------ prediction
    def _advance(self, t: float) -> None:
        """Predict through time to t (a non-finite or earlier t leaves the estimate where it is)."""
        if not math.isfinite(t):
            self.bad_time += 1
            return
        if self.time is None:
            self.time = t
            return
        dt = t - self.time
        if dt <= 0.0:
            return
        self.time = t
        if not self.initialised:
            return
        p = self.params
        dt = min(dt, p.max_dt_s)
        s = math.hypot(self.vx, self.vy)
        if s > 1e-9:
            s2, dist = roll(s, dt, p.decel_m_s2, p.decel_linear_below_m_s)
            k, g = s2 / s, dist / s
        else:
            tau = p.decel_linear_below_m_s / p.decel_m_s2
            k = math.exp(-dt / tau)
            g = tau * (1.0 - k)
        self.x += g * self.vx
        self.y += g * self.vy
        self.vx *= k
        self.vy *= k
        a2 = p.accel_sd_m_s2 ** 2
        qpp, qpv, qvv = a2 * dt ** 3 / 3.0, a2 * dt * dt / 2.0, a2 * dt
        # P' = P + g (C + Cᵀ) + g² V + qpp I;  C' = k (C + g V) + qpv I;  V' = k² V + qvv I
        cxx, cxy, cyx, cyy = self.cxx, self.cxy, self.cyx, self.cyy
        vxx, vxy, vyy = self.vxx, self.vxy, self.vyy
        g2 = g * g
        self.pxx += 2.0 * g * cxx + g2 * vxx + qpp
        self.pxy += g * (cxy + cyx) + g2 * vxy
        self.pyy += 2.0 * g * cyy + g2 * vyy + qpp
        self.cxx = k * (cxx + g * vxx) + qpv
        self.cxy = k * (cxy + g * vxy)
        self.cyx = k * (cyx + g * vxy)
        self.cyy = k * (cyy + g * vyy) + qpv
        k2 = k * k
        self.vxx = k2 * vxx + qvv
        self.vxy = k2 * vxy
        self.vyy = k2 * vyy + qvv

    def _odometry(self, dx: float, dy: float, da: float) -> None:
        """Carry the estimate into the robot's new frame after it moved by (dx, dy, da)."""
        c, s = math.cos(da), math.sin(da)
        # p' = R(-da) (p - d), v' = R(-da) v
        x0, y0 = self.x - dx, self.y - dy
        nx, ny = c * x0 + s * y0, -s * x0 + c * y0
        moved = math.hypot(nx - self.x, ny - self.y)  # the ball's apparent displacement
        self.x, self.y = nx, ny
        self.vx, self.vy = c * self.vx + s * self.vy, -s * self.vx + c * self.vy
        ox, oy = self.ox - dx, self.oy - dy
        self.ox, self.oy = c * ox + s * oy, -s * ox + c * oy

        def rot_sym(a: float, b: float, d: float) -> tuple[float, float, float]:  # R [[a b] [b d]] Rᵀ
            return (c * c * a + 2 * c * s * b + s * s * d,
                    (c * c - s * s) * b + c * s * (d - a),
                    s * s * a - 2 * c * s * b + c * c * d)

        self.pxx, self.pxy, self.pyy = rot_sym(self.pxx, self.pxy, self.pyy)
        self.vxx, self.vxy, self.vyy = rot_sym(self.vxx, self.vxy, self.vyy)
        # R C Rᵀ, with R = [[c s] [-s c]]
        a, b, e, d = self.cxx, self.cxy, self.cyx, self.cyy
        ra, rb, re_, rd = c * a + s * e, c * b + s * d, -s * a + c * e, -s * b + c * d  # R C
        self.cxx, self.cxy = ra * c + rb * s, -ra * s + rb * c
        self.cyx, self.cyy = re_ * c + rd * s, -re_ * s + rd * c
        add = (self.params.odom_var_frac * moved) ** 2
        self.pxx += add
        self.pyy += add

    def predict(self, t: float, odom: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Start a frame at time t (s): predict through time and through the robot's odometry (dx, dy, da)
        since the last frame, in the previous robot frame (m, m, rad); p decays toward 0."""
        p = self.params
        self._advance(_number(t))
        try:
            dx, dy, da = (_number(v) for v in odom)
        except (TypeError, ValueError):  # not three values
            dx = dy = da = math.nan
        if (math.isfinite(dx) and math.isfinite(dy) and math.isfinite(da)
                and math.hypot(dx, dy) <= p.max_odom_step_m and abs(da) <= math.radians(p.max_odom_turn_deg)):
            if dx or dy or da:
                self._odometry(dx, dy, da)
        else:
            self.dropped_odom += 1
        self.p *= 1.0 - p.gamma
        self.history = (self.history << 1) & ((1 << p.lock_window) - 1)
        self.seen_frame = False
        self._check()

    # ------------------------------------------------------------ observation
    def observe(self, t: float, x: float, y: float) -> bool:
        """A ball detection at (x, y) m in the robot frame at time t: True if the filter used it
        (False: dropped as bad input, or an outlier)."""
        p = self.params
        t, x, y = _number(t), _number(x), _number(y)
        r = math.hypot(x, y) if math.isfinite(x) and math.isfinite(y) else math.inf
        if not (math.isfinite(t) and math.isfinite(r) and p.min_range_m <= r <= p.max_range_m):
            self.dropped += 1
            return False
        self._advance(t)
        lost = self.initialised and self.time is not None and self.time - self.t_seen > p.lost_after_s
        if not self.initialised or lost:
            self.reinits += lost
            self._start(t, x, y, *self._detection_cov(x, y))
            return self._used(t)
        # the detection's error where the ball is predicted (a far-off detection must not widen its own gate)
        rxx, rxy, ryy = self._detection_cov(self.x, self.y)
        # innovation and its covariance S = P + R
        nx, ny = x - self.x, y - self.y
        sxx, sxy, syy = self.pxx + rxx, self.pxy + rxy, self.pyy + ryy
        det = sxx * syy - sxy * sxy
        if not det > TINY:
            self.resets += 1
            self._start(t, x, y, *self._detection_cov(x, y))
            return self._used(t)
        ixx, ixy, iyy = syy / det, -sxy / det, sxx / det  # S⁻¹
        d2 = nx * (ixx * nx + ixy * ny) + ny * (ixy * nx + iyy * ny)
        if d2 > p.gate_chi2:
            self.outliers += 1
            if self.streak and math.hypot(x - self.ox, y - self.oy) <= p.reinit_agree_m:
                self.streak += 1
            else:
                self.streak = 1
            self.ox, self.oy = x, y
            if self.streak >= p.reinit_after:
                self.reinits += 1
                self._start(t, x, y, *self._detection_cov(x, y))
                return self._used(t)
            return False
        self.streak = 0
        # gains K_p = P S⁻¹, K_v = Cᵀ S⁻¹
        pxx, pxy, pyy = self.pxx, self.pxy, self.pyy
        cxx, cxy, cyx, cyy = self.cxx, self.cxy, self.cyx, self.cyy
        kpxx, kpxy = pxx * ixx + pxy * ixy, pxx * ixy + pxy * iyy
        kpyx, kpyy = pxy * ixx + pyy * ixy, pxy * ixy + pyy * iyy
        # Cᵀ = [[cxx cyx] [cxy cyy]]
        kvxx, kvxy = cxx * ixx + cyx * ixy, cxx * ixy + cyx * iyy
        kvyx, kvyy = cxy * ixx + cyy * ixy, cxy * ixy + cyy * iyy
        self.x += kpxx * nx + kpxy * ny
        self.y += kpyx * nx + kpyy * ny
        self.vx += kvxx * nx + kvxy * ny
        self.vy += kvyx * nx + kvyy * ny
        # P' = P - K_p P;  C' = C - K_p C;  V' = V - K_v C (symmetrised)
        self.pxx = pxx - (kpxx * pxx + kpxy * pxy)
        self.pyy = pyy - (kpyx * pxy + kpyy * pyy)
        self.pxy = pxy - 0.5 * ((kpxx * pxy + kpxy * pyy) + (kpyx * pxx + kpyy * pxy))
        self.cxx = cxx - (kpxx * cxx + kpxy * cyx)
        self.cxy = cxy - (kpxx * cxy + kpxy * cyy)
        self.cyx = cyx - (kpyx * cxx + kpyy * cyx)
        self.cyy = cyy - (kpyx * cxy + kpyy * cyy)
        vxx, vxy, vyy = self.vxx, self.vxy, self.vyy
        self.vxx = vxx - (kvxx * cxx + kvxy * cyx)
        self.vyy = vyy - (kvyx * cxy + kvyy * cyy)
        self.vxy = vxy - 0.5 * ((kvxx * cxy + kvxy * cyy) + (kvyx * cxx + kvyy * cyx))
        # keep the diagonals positive against rounding
        self.pxx, self.pyy = max(self.pxx, TINY), max(self.pyy, TINY)
        self.vxx, self.vyy = max(self.vxx, TINY), max(self.vyy, TINY)
        return self._used(t)

    def _detection_cov(self, x: float, y: float) -> tuple[float, float, float]:
        """(xx, xy, yy) covariance of a detection of a ball at (x, y): diag(dr², (r·da)²) in
        range/bearing, rotated into x/y, each at least obs_min_sd_m²."""
        p = self.params
        r = math.hypot(x, y)
        c, s = (x / r, y / r) if r > 1e-9 else (1.0, 0.0)
        floor = p.obs_min_sd_m ** 2
        vr = max((p.obs_dr_frac * r) ** 2, floor)
        va = max((r * math.radians(p.obs_da_deg)) ** 2, floor)
        return c * c * vr + s * s * va, c * s * (vr - va), s * s * vr + c * c * va

    def _used(self, t: float) -> bool:
        self.updates += 1
        self.t_seen = t
        if not self.seen_frame:
            self.seen_frame = True
            self.p += self.params.gamma  # (1 - γ) p was applied by predict: now (1 - γ) p + γ
            self.history |= 1
        self._check()
        return True

    # ------------------------------------------------------------ output
    @property
    def locked_on(self) -> bool:
        return self.history.bit_count() >= self.params.lock_min_seen

    def v_inf(self) -> tuple[float, float]:
        """Where the ball will come to rest (robot frame, m)."""
        p = self.params
        s = math.hypot(self.vx, self.vy)
        if s < 1e-9:
            return self.x, self.y
        k = rest_distance(s, p.decel_m_s2, p.decel_linear_below_m_s) / s
        return self.x + k * self.vx, self.y + k * self.vy

    def fields(self, t: float) -> dict:
        """The wcm.ball fields of the estimate (as of the last predict/observe); `age` is counted to t.
        Before the first detection: x = y = 0, p = 0, t = 0, age = t (UPenn's ball.t starts at 0)."""
        age = t - self.t_seen if math.isfinite(t) else 0.0
        return {"x": self.x, "y": self.y, "t": self.t_seen, "velx": self.vx, "vely": self.vy,
                "dodge": 0.0, "locked_on": float(self.locked_on), "p": self.p, "v_inf": list(self.v_inf()),
                "std": [math.sqrt(max(self.pxx, 0.0)), math.sqrt(max(self.pyy, 0.0))], "age": max(0.0, age)}
