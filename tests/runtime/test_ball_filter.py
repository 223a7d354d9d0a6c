"""The ball filter (runtime/world/ball_filter.py): a static ball converges under UPenn-sized noise, a
rolling ball's velocity and resting point are estimated, odometry carries the ball (and its
velocity) into the robot's new frame with UPenn's 10 % variance growth, p and locked_on follow
γ = 0.3 per frame, outliers are gated and a moved ball re-initialises, garbage never propagates,
the state pickles; and on real oracle percepts in MuJoCo, a ball rolling past a standing robot."""
from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from runtime.config import ConfigError
from runtime.world.ball_filter import (DEFAULT_PATH, BallFilter, BallFilterParams, ball_in_field,
                                       load_ball_filter_params, rest_distance, roll)

DT = 0.03  # one cognition frame (33 Hz)
FIELDS = {"x", "y", "t", "velx", "vely", "p", "locked_on", "v_inf", "std", "age", "dodge"}


def detection(rng, x, y, dr_frac, da_deg):
    """(x, y) seen with range error dr_frac·r and bearing error da_deg (standard deviations)."""
    r, a = math.hypot(x, y), math.atan2(y, x)
    r += dr_frac * r * rng.standard_normal()
    a += math.radians(da_deg) * rng.standard_normal()
    return r * math.cos(a), r * math.sin(a)


class RollingBall:
    """A ball rolling under the filter's own friction model (exact motion, robot frame)."""

    def __init__(self, params, x, y, vx, vy):
        self.p, self.x, self.y, self.vx, self.vy = params, x, y, vx, vy

    def step(self, dt):
        s = math.hypot(self.vx, self.vy)
        if s < 1e-12:
            return
        s2, d = roll(s, dt, self.p.decel_m_s2, self.p.decel_linear_below_m_s)
        self.x += self.vx / s * d
        self.y += self.vy / s * d
        self.vx *= s2 / s
        self.vy *= s2 / s


def track(f, ball, rng, seconds, dr_frac, da_deg, t0=0.0):
    t = t0
    for _ in range(round(seconds / DT)):
        f.predict(t)
        f.observe(t, *detection(rng, ball.x, ball.y, dr_frac, da_deg))
        ball.step(DT)
        t += DT
    f.predict(t)
    return t


# ------------------------------------------------------------------ parameters
def test_the_shipped_file_is_upenns_model():
    p = load_ball_filter_params()
    assert (p.obs_dr_frac, p.obs_da_deg, p.odom_var_frac, p.gamma) == (0.25, 10.0, 0.10, 0.3)
    assert p == BallFilterParams()  # the schema's defaults are the shipped values


def test_a_bad_parameter_names_file_key_and_range(tmp_path):
    bad = tmp_path / "ball.toml"
    bad.write_text(DEFAULT_PATH.read_text().replace("gamma = 0.3", "gamma = 1.5"))
    with pytest.raises(ConfigError) as err:
        load_ball_filter_params(bad)
    assert str(bad) in str(err.value) and "gamma" in str(err.value) and "(0.0, 1.0]" in str(err.value)
    bad.write_text(DEFAULT_PATH.read_text().replace("lock_min_seen = 4", "lock_min_seen = 12"))
    with pytest.raises(ConfigError, match="lock_min_seen .12. must be at most lock_window .10."):
        load_ball_filter_params(bad)
    bad.write_text("gama = 0.3\n")
    with pytest.raises(ConfigError, match="gama: unknown key"):
        load_ball_filter_params(bad)


def test_the_friction_model_rolls_as_far_as_it_says():
    p = BallFilterParams()
    for v0 in (0.1, 0.3, 1.0, 2.5):
        ball = RollingBall(p, 0.0, 0.0, v0, 0.0)
        for _ in range(1000):
            ball.step(0.01)
        assert ball.x == pytest.approx(rest_distance(v0, p.decel_m_s2, p.decel_linear_below_m_s), rel=1e-3)
        assert ball.vx < 1e-3
    # in one step or in many: the same
    s1, d1 = roll(1.0, 2.0, 0.4, 0.3)
    ball = RollingBall(p, 0.0, 0.0, 1.0, 0.0)
    for _ in range(200):
        ball.step(0.01)
    assert (ball.vx, ball.x) == pytest.approx((s1, d1), rel=1e-9)


# ------------------------------------------------------------------ estimation
def test_a_static_ball_converges_to_its_position_under_upenns_noise():
    p = BallFilterParams()
    errors = []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        f = BallFilter(p)
        ball = RollingBall(p, 1.5, 0.4, 0.0, 0.0)
        t = track(f, ball, rng, 4.0, dr_frac=0.25, da_deg=10.0)
        out = f.fields(t)
        assert set(out) == FIELDS
        err = math.hypot(out["x"] - 1.5, out["y"] - 0.4)
        errors.append(err)
        assert err < 3 * max(out["std"]) + 0.05  # the reported uncertainty covers the error
        assert math.hypot(out["velx"], out["vely"]) < 0.3
        # track() ends with a frame without a detection: p = 0.7 · (1 - 0.7^n)
        assert out["p"] == pytest.approx(0.7, abs=0.01) and out["locked_on"] == 1.0 and out["age"] == pytest.approx(DT)
    # one detection's range error is 0.25 · 1.55 m = 0.39 m; the filter, which must allow the ball to
    # start rolling (accel_sd_m_s2), keeps about 0.11 m
    assert np.mean(errors) < 0.15


def test_a_ball_rolling_at_1_m_s_is_estimated_after_one_second():
    """Detections as accurate as our detectors (the oracle's fitted 1 % range, 0.07° bearing) while the
    filter assumes UPenn's dr = 0.25·r, da = 10°: within 0.15 m/s after 1 s, the resting point within
    0.15 m. With errors as large as UPenn's (an upper bound) at 1.4 m the data allow about 0.2 m/s."""
    p = BallFilterParams()
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        f = BallFilter(p)
        ball = RollingBall(p, 1.0, 1.0, 0.0, -1.0)  # crossing in front of the robot
        t = track(f, ball, rng, 1.0, dr_frac=0.0096, da_deg=0.07)
        out = f.fields(t)
        assert math.hypot(out["velx"] - ball.vx, out["vely"] - ball.vy) < 0.15
        assert math.hypot(out["x"] - ball.x, out["y"] - ball.y) < 0.05
        rest = rest_distance(math.hypot(ball.vx, ball.vy), p.decel_m_s2, p.decel_linear_below_m_s)
        assert out["v_inf"] == pytest.approx([ball.x, ball.y - rest], abs=0.15)
    upenn = []
    for seed in range(20):
        f = BallFilter(p)
        ball = RollingBall(p, 1.0, 1.0, 0.0, -1.0)
        track(f, ball, np.random.default_rng(200 + seed), 1.0, dr_frac=0.25, da_deg=10.0)
        upenn.append(math.hypot(f.vx - ball.vx, f.vy - ball.vy))
    assert np.mean(upenn) < 0.3


def test_an_unseen_ball_rolls_on_and_stops_where_v_inf_said():
    p = BallFilterParams()
    f = BallFilter(p)
    ball = RollingBall(p, 1.0, 1.0, 0.0, -1.0)
    t = track(f, ball, np.random.default_rng(3), 1.0, dr_frac=0.0096, da_deg=0.07)
    v_inf = f.fields(t)["v_inf"]
    for _ in range(200):  # 6 s unseen
        t += DT
        f.predict(t)
    out = f.fields(t)
    assert (out["x"], out["y"]) == pytest.approx(v_inf, abs=1e-3)
    assert abs(out["velx"]) + abs(out["vely"]) < 1e-3
    assert out["p"] < 1e-10 and out["locked_on"] == 0.0 and out["age"] == pytest.approx(6.0 + DT)
    assert out["std"][0] > 0.2  # it is no longer sure where it is


# ------------------------------------------------------------------ odometry
def test_odometry_walking_1_m_and_turning_90_deg_keeps_the_ball_in_place():
    f = BallFilter()
    t = track(f, RollingBall(f.params, 2.0, 0.0, 0.0, 0.0), np.random.default_rng(1), 1.0, 0.0096, 0.07)
    assert (f.x, f.y) == pytest.approx((2.0, 0.0), abs=0.02)
    trace0 = f.pxx + f.pyy
    added = 0.0
    for _ in range(20):  # 1 m forward in 5 cm steps, all at one instant: only odometry acts
        x, y = f.x, f.y
        f.predict(t, (0.05, 0.0, 0.0))
        added += 2 * (0.1 * math.hypot(f.x - x, f.y - y)) ** 2
    assert (f.x, f.y) == pytest.approx((1.0, 0.0), abs=0.02)
    for _ in range(18):  # turn 90° left in 5° steps: the ball ends up on the robot's right
        x, y = f.x, f.y
        f.predict(t, (0.0, 0.0, math.radians(5)))
        added += 2 * (0.1 * math.hypot(f.x - x, f.y - y)) ** 2
    out = f.fields(t)
    assert (out["x"], out["y"]) == pytest.approx((0.0, -1.0), abs=0.02)
    # the variance grew by (10 % of the ball's apparent motion)² per step (the trace is rotation-invariant)
    assert f.pxx + f.pyy == pytest.approx(trace0 + added, rel=1e-9)
    assert added == pytest.approx(2 * 0.01 * (20 * 0.05 ** 2 + 18 * (2 * math.sin(math.radians(2.5))) ** 2), rel=0.05)
    # and the ball was not seen meanwhile
    assert out["p"] < 0.01 and out["locked_on"] == 0.0


def test_odometry_rotates_the_velocity_and_a_step_moves_the_ball_back():
    f = BallFilter()
    f.predict(0.0)
    f.observe(0.0, 1.0, 0.5)
    f.vx, f.vy = 0.8, 0.0  # rolling away along the robot's x
    f.predict(0.0, (0.2, 0.1, math.radians(90)))
    # new frame: origin at (0.2, 0.1), x along the old y
    assert (f.x, f.y) == pytest.approx((0.4, -0.8))
    assert (f.vx, f.vy) == pytest.approx((0.0, -0.8))


def test_the_field_frame_helper():
    fx, fy, fvx, fvy = ball_in_field((1.0, 2.0, math.radians(90)), 1.0, 0.0, 0.5, 0.0)
    assert (fx, fy, fvx, fvy) == pytest.approx((1.0, 3.0, 0.0, 0.5))


# ------------------------------------------------------------------ confidence
def test_p_rises_and_decays_with_gamma_per_frame_and_locked_on_follows():
    f = BallFilter()
    t = 0.0
    for n in range(1, 8):
        f.predict(t)
        assert f.observe(t, 1.0, 0.0)
        assert f.observe(t, 1.01, 0.0)  # a second camera in the same frame: p counts the frame once
        assert f.fields(t)["p"] == pytest.approx(1 - 0.7 ** n)
        assert f.fields(t)["locked_on"] == float(n >= f.params.lock_min_seen)
        t += DT
    p7 = f.p
    for n in range(1, 11):
        f.predict(t)
        assert f.fields(t)["p"] == pytest.approx(p7 * 0.7 ** n)
        # the last 10 frames: n unseen, min(7, 10 - n) seen
        assert f.fields(t)["locked_on"] == float(min(7, 10 - n) >= f.params.lock_min_seen)
        t += DT
    assert f.fields(t)["t"] == pytest.approx(6 * DT)  # last seen
    assert f.fields(t)["age"] == pytest.approx(t - 6 * DT)


def test_locked_on_holds_for_a_ball_one_camera_sees_and_not_for_a_glimpse():
    """The cameras alternate top, top, bottom, bottom: a ball only one camera sees is in 4 to 6 of any
    10 frames (locked on); one in every 4 frames (2 or 3 of 10) is not."""
    for pattern, locked in (((1, 1, 0, 0), 1.0), ((1, 0, 0, 0), 0.0)):
        f = BallFilter()
        t = 0.0
        for k in range(40):
            f.predict(t)
            if pattern[k % 4]:
                f.observe(t, 1.0, 0.0)
            t += DT
            if k >= 10:
                assert f.fields(t)["locked_on"] == locked, (pattern, k)


# ------------------------------------------------------------------ outliers
def tracked_static(x=1.0, y=0.0, seconds=1.0):
    f = BallFilter()
    t = track(f, RollingBall(f.params, x, y, 0.0, 0.0), np.random.default_rng(9), seconds, 0.0096, 0.07)
    return f, t


def test_a_single_wild_detection_is_gated_and_counted():
    f, t = tracked_static()
    before = (f.x, f.y, f.vx, f.vy)
    assert not f.observe(t, 3.0, 2.0)
    assert f.outliers == 1 and f.reinits == 0
    assert (f.x, f.y, f.vx, f.vy) == before
    # scattered outliers never agree, so they never restart the filter
    rng = np.random.default_rng(4)
    for _ in range(20):
        t += DT
        f.predict(t)
        f.observe(t, *rng.uniform(2.0, 6.0, 2) * rng.choice([-1, 1], 2))
        f.observe(t, 1.0, 0.0)
    assert f.reinits == 0 and f.outliers >= 20
    assert (f.x, f.y) == pytest.approx((1.0, 0.0), abs=0.05)


def test_a_moved_ball_is_accepted_after_repeated_agreeing_outliers():
    f, t = tracked_static()
    used = []
    for _ in range(5):  # someone put the ball at (2.5, -1.0)
        t += DT
        f.predict(t)
        used.append(f.observe(t, 2.5, -1.0))
    assert used == [False, False, True, True, True]
    assert f.reinits == 1 and f.outliers == 3  # the third outlier is counted, then accepted
    assert (f.x, f.y) == pytest.approx((2.5, -1.0), abs=0.01)
    assert math.hypot(f.vx, f.vy) < 0.05  # restarted at rest, not flung by the jump


def test_a_detection_after_the_ball_was_lost_restarts_the_filter():
    f, t = tracked_static()
    for _ in range(round(3.5 / DT)):  # 3.5 s unseen (lost_after_s = 3)
        t += DT
        f.predict(t, (0.02, 0.0, 0.0))
    assert f.observe(t, -0.5, 3.0)
    assert f.reinits == 1 and (f.x, f.y, f.vx, f.vy) == (-0.5, 3.0, 0.0, 0.0)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("x, y", [(math.nan, 1.0), (1.0, math.inf), (-math.inf, 0.0), (16.0, 0.0), (0.0, -15.5),
                                  (0.01, 0.02), (1e308, 1e308), ("1.0x", 0.0), (None, 1.0)])
def test_a_garbage_detection_is_dropped_and_counted(x, y):
    f, t = tracked_static()
    before = dict(f.__dict__)
    assert not f.observe(t, x, y)
    assert f.dropped == 1
    assert {k: v for k, v in f.__dict__.items() if k != "dropped"} == \
        {k: v for k, v in before.items() if k != "dropped"}


@pytest.mark.parametrize("odom", [(math.nan, 0.0, 0.0), (0.0, 0.0, math.inf), (2.0, 0.0, 0.0), (0.0, 0.0, 4.0),
                                  None, (1.0, 2.0), ("a", 0, 0)])
def test_garbage_odometry_is_dropped_and_counted(odom):
    f, t = tracked_static()
    x, y = f.x, f.y
    f.predict(t, odom)
    assert f.dropped_odom == 1 and (f.x, f.y) == (x, y)


def test_garbage_time_does_not_advance_the_filter():
    f, t = tracked_static()
    f.predict(math.nan)
    f.predict(math.inf)
    assert f.bad_time == 2 and f.time == pytest.approx(t)
    assert not f.observe(math.nan, 1.0, 0.0) and f.dropped == 1
    f.predict(t - 5.0)  # backwards: no prediction, the next frame goes on from t
    assert f.time == pytest.approx(t)


def test_random_and_garbage_sequences_never_produce_nan():
    rng = np.random.default_rng(2024)
    garbage = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-320, 0.0, 50.0, "x", None]
    f = BallFilter()
    t = 0.0
    for step in range(20000):
        u = rng.random()
        if u < 0.05:
            t = float(rng.choice([math.nan, math.inf, t - 10.0, t + 1e6, t + 1e-9]))
            t = t if math.isfinite(t) and t >= 0 else float(step) * DT
        else:
            t += float(rng.exponential(DT))
        odom = tuple(rng.normal(0, 0.05, 2)) + (float(rng.normal(0, 0.2)),)
        if rng.random() < 0.05:
            odom = tuple(garbage[i] for i in rng.integers(0, len(garbage), 3))
        f.predict(t, odom)
        for _ in range(int(rng.integers(0, 3))):
            if rng.random() < 0.2:
                x, y = (garbage[i] for i in rng.integers(0, len(garbage), 2))
            else:
                x, y = rng.uniform(-12, 12, 2)
            f.observe(t, x, y)
        if rng.random() < 0.001:
            f.reset()
        out = f.fields(t)
        values = [out[k] for k in FIELDS if k not in ("v_inf", "std")] + out["v_inf"] + out["std"]
        assert all(math.isfinite(v) for v in values), (step, out)
        assert 0.0 <= out["p"] <= 1.0 and out["age"] >= 0.0
        assert math.hypot(out["velx"], out["vely"]) <= f.params.max_speed_m_s + 1e-9
    assert f.dropped > 100 and f.dropped_odom > 100 and f.updates > 1000 and f.resets == 0


# ------------------------------------------------------------------ state
def test_the_state_pickles_and_continues_identically():
    f, t = tracked_static()
    g = pickle.loads(pickle.dumps(f))
    for filt in (f, g):
        filt.predict(t + DT, (0.03, 0.01, 0.05))
        filt.observe(t + DT, 0.97, 0.02)
    assert f.__dict__ == g.__dict__
    f.reset()
    assert f.fields(t)["p"] == 0.0 and not f.initialised and f.updates > 0  # counters kept


# ------------------------------------------------------------------ MuJoCo, oracle percepts
def test_a_ball_rolling_past_a_standing_robot_on_oracle_percepts():
    """sim.world.World with the ball rolling past a standing robot; OracleSource percepts every 3 ticks
    (33 Hz, cameras alternating top, top, bottom, bottom as the cognition loop does), vcm.ball.v into
    the filter, against the true ball in the robot frame."""
    from sim.oracle import OracleSource, load_oracle_params, oracle_rng
    from sim.world import World

    with World("single") as world:
        src = OracleSource(world, "blue1", load_oracle_params(), oracle_rng(5, 0))
        f = BallFilter(load_ball_filter_params())
        world.step(30)
        world.move_ball(2.0, 0.8, 0.0, -1.0)

        def truth():
            x, y, yaw = world.torso_pose("blue1")
            b, v = world.ball_position(), world.ball_velocity()
            c, s = math.cos(yaw), math.sin(yaw)
            return c * (b[0] - x) + s * (b[1] - y), -s * (b[0] - x) + c * (b[1] - y), c * v[0] + s * v[1], -s * v[0] + c * v[1]

        t_start = world.time_s
        seen = 0
        v_inf = None
        checked = 0
        for frame in range(140):
            world.step(3)
            t = world.time_s
            f.predict(t)
            ball = src.percepts(("top", "top", "bottom", "bottom")[frame % 4])["vcm.ball"]
            if ball["detect"]:
                seen += f.observe(t, ball["v"][0], ball["v"][1])
            out = f.fields(t)
            tx, ty, tvx, tvy = truth()
            if t - t_start >= 1.0 and checked < 20:  # after 1 s: within 0.15 m/s and 0.1 m
                assert math.hypot(out["velx"] - tvx, out["vely"] - tvy) < 0.15, (t, out, tvx, tvy)
                assert math.hypot(out["x"] - tx, out["y"] - ty) < 0.1
                checked += 1
                if checked == 1:
                    v_inf = out["v_inf"]
        assert checked == 20 and seen > 40
        tx, ty, tvx, tvy = truth()
        assert math.hypot(tvx, tvy) < 0.02  # the ball has come to rest
        assert v_inf == pytest.approx([tx, ty], abs=0.2)  # where v_inf said 1 s after the kick
        assert out["locked_on"] == 1.0 and f.dropped == 0
