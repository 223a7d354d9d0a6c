"""The paper's Rao-Blackwellized pose filter on synthetic observations (no physics): its Kalman
updates against a reference written here with numpy matrices, the single-hypothesis case as a
plain Kalman filter, heading correction through the weights, the resampling clock, and the
particle filter's rules (bounds, bad numbers, clusters). The walking robots (both filters, one
kidnap): tests/sim/test_localization.py."""
import math

import numpy as np
import pytest

from runtime.field import CONFIG_DIR, load_field
from runtime.world.field_map import FieldMap
from runtime.world.params import load_localization_params
from runtime.world.pose_filter import wrap
from runtime.world.rb_filter import RaoBlackwellizedFilter

FIELD = FieldMap.from_config(load_field(CONFIG_DIR / "spl2013.toml"))
PARAMS = load_localization_params()


def make(seed=1, n=None, **changes):
    rb = PARAMS.rao_blackwellized.model_copy(update={"n": n} if n else {})
    return RaoBlackwellizedFilter(FIELD, PARAMS.model_copy(update={**changes, "rao_blackwellized": rb}),
                                  np.random.default_rng(seed))


def seen(pose, point):
    x, y, a = pose
    dx, dy = point[0] - x, point[1] - y
    return (math.cos(a) * dx + math.sin(a) * dy, -math.sin(a) * dx + math.cos(a) * dy)


def one(pf, x, y, a, P):
    """Put the filter in a hand-made state: every hypothesis the same."""
    pf.x[:], pf.y[:], pf.a[:] = x, y, a
    pf.pxx[:], pf.pxy[:], pf.pyy[:] = P[0][0], P[0][1], P[1][1]
    pf.w[:] = 0.0


def test_the_landmark_update_matches_a_reference_kalman_filter():
    pf = make(n=1)
    mu, a, P = np.array([1.0, -0.5]), 0.4, np.array([[0.30, 0.05], [0.05, 0.12]])
    one(pf, mu[0], mu[1], a, P)
    L = FIELD.posts_left[0]                 # (4.5, 0.8): the only candidate
    r, b, sr, sa = 3.2, 0.25, 0.4, math.radians(5)
    pf.observe_landmark(r, b, L[None, :], sr, sa, (0.0, 0.0))
    # reference: position measurement given the heading, R along and across the ray
    u = np.array([math.cos(a + b), math.sin(a + b)])
    v = np.array([-u[1], u[0]])
    m = L - r * u
    R = sr ** 2 * np.outer(u, u) + (r * sa) ** 2 * np.outer(v, v)
    S = P + R
    K = P @ np.linalg.inv(S)
    nu = m - mu
    assert (pf.x[0], pf.y[0]) == pytest.approx(tuple(mu + K @ nu), abs=1e-12)
    P_ref = (np.eye(2) - K) @ P
    assert (pf.pxx[0], pf.pxy[0], pf.pyy[0]) == pytest.approx((P_ref[0, 0], P_ref[0, 1], P_ref[1, 1]), abs=1e-12)
    chi2 = nu @ np.linalg.solve(S, nu)
    assert chi2 < PARAMS.error_cap     # a gated-in observation
    dw = -(chi2 + math.log(np.linalg.det(S)) - math.log(np.linalg.det(R)))
    assert pf.w[0] == pytest.approx(PARAMS.likelihood_scale * dw, abs=1e-12)


def test_an_outlier_reweighs_at_the_cap_and_leaves_the_gaussian_alone():
    pf = make(n=1)
    one(pf, 0.0, 0.0, 0.0, [[0.01, 0.0], [0.0, 0.01]])
    pf.observe_landmark(2.0, 1.5, FIELD.posts_left[:1], 0.3, math.radians(5), (0.0, 0.0))
    assert (pf.x[0], pf.y[0], pf.pxx[0]) == (0.0, 0.0, 0.01)
    assert pf.w[0] < -PARAMS.error_cap + 1e-9


def test_the_line_update_matches_a_reference_two_end_kalman_update():
    pf = make(n=1)
    pose, P = (0.5, -2.2, -math.pi / 2 + 0.05), np.array([[0.2, -0.03], [-0.03, 0.15]])
    one(pf, *pose, P)
    truth = (0.45, -2.0, -math.pi / 2 + 0.05)
    ends = np.array([[seen(truth, (0.0, -3.0)), seen(truth, (1.5, -3.0))]])   # the -y sideline
    sig = 0.12
    pf.observe_lines(ends, np.array([sig]))
    # reference: H = [n'; n'] on the nearest field line (y = -3, n across it), R = sig^2 I
    c, s = math.cos(pose[2]), math.sin(pose[2])
    f = np.array([[pose[0] + c * ex - s * ey, pose[1] + s * ex + c * ey] for ex, ey in ends[0]])
    n = np.array([0.0, 1.0])                # normal of the sideline (sign irrelevant)
    nu = -(f @ n - (-3.0))
    H = np.vstack([n, n])
    S = H @ P @ H.T + sig ** 2 * np.eye(2)
    K = P @ H.T @ np.linalg.inv(S)
    mu = np.array(pose[:2]) + K @ nu
    P_ref = (np.eye(2) - K @ H) @ P
    assert (pf.x[0], pf.y[0]) == pytest.approx(tuple(mu), abs=1e-12)
    assert (pf.pxx[0], pf.pxy[0], pf.pyy[0]) == pytest.approx((P_ref[0, 0], P_ref[0, 1], P_ref[1, 1]), abs=1e-12)
    chi2 = nu @ np.linalg.solve(S, nu)
    dw = -PARAMS.line_weight * (min(chi2, PARAMS.error_cap) + math.log(np.linalg.det(S) / sig ** 4))
    assert pf.w[0] == pytest.approx(PARAMS.likelihood_scale * dw, abs=1e-12)


def test_one_heading_at_the_truth_is_a_kalman_filter_that_converges_from_a_wrong_start():
    pf = make(n=1)
    truth = (-1.5, 0.8, math.radians(170))      # facing the -x goal
    pf.init_clusters([(-0.6, 0.1, truth[2])], (0.0, 0.0, 0.0))   # 1.1 m off, heading right
    pf.pxx[:] = pf.pyy[:] = 1.0
    rng = np.random.default_rng(3)
    errs, sds = [], []
    for _ in range(30):
        for post in FIELD.posts[[1, 3]]:        # the -x goal's posts
            x, y = seen(truth, post)
            r, b = math.hypot(x, y), math.atan2(y, x)
            sr, sa = PARAMS.single_r_sigma[0] * r + PARAMS.single_r_sigma[1], math.radians(PARAMS.single_a_sigma_deg)
            pf.observe_landmark(r * (1 + 0.03 * rng.standard_normal()), b + 0.01 * rng.standard_normal(),
                                FIELD.posts, sr, sa, (0.0, 0.0))
        pf.finish_frame()
        errs.append(math.hypot(pf.x[0] - truth[0], pf.y[0] - truth[1]))
        sds.append(math.sqrt(pf.pxx[0] + pf.pyy[0]))
        assert pf.a[0] == truth[2]              # one hypothesis: no resampling noise on the best
    assert errs[0] < 1.1 and errs[-1] < 0.1, [round(e, 3) for e in errs]
    assert sds[-1] < sds[0] < math.sqrt(2.0)  # the covariance shrinks with every landmark


def test_the_weights_find_the_heading():
    pf = make(n=100)
    truth = (1.0, -1.0, math.radians(-20))
    pf.init_clusters([truth], (0.3, 0.3, math.radians(40)))
    t = 0.0
    for _ in range(40):
        for post in FIELD.posts[[0, 2]]:        # the +x goal's posts
            x, y = seen(truth, post)
            r, b = math.hypot(x, y), math.atan2(y, x)
            sr, sa = PARAMS.single_r_sigma[0] * r + PARAMS.single_r_sigma[1], math.radians(PARAMS.single_a_sigma_deg)
            pf.observe_landmark(r, b, FIELD.posts, sr, sa, (0.0, 0.0))
        t += 1 / 30
        pf.finish_frame(t=t)
    (ex, ey, ea), std, _ = pf.estimate()
    assert abs(wrap(ea - truth[2])) < math.radians(3) and math.hypot(ex - truth[0], ey - truth[1]) < 0.15
    assert std[2] < math.radians(5)


def test_resampling_runs_on_the_robot_clock_and_keeps_the_best():
    pf = make(n=50)
    pf.init_uniform()
    pf.w = -np.linspace(0, 30, pf.n)
    pf.w[7] = 0.0
    pf.w[0] = -40.0
    best = (pf.x[7], pf.y[7], pf.a[7], pf.pxx[7])
    assert pf.finish_frame(t=0.0)               # the first frame starts the clock
    assert (pf.x[0], pf.y[0], pf.a[0], pf.pxx[0]) == pytest.approx(best, abs=1e-12)
    assert not pf.finish_frame(t=0.05) and pf.finish_frame(t=0.1) and not pf.finish_frame(t=0.13)
    assert not pf.finish_frame(hold=True, t=5.0) and pf.resamples == 2


def test_clusters_fall_and_injection_set_the_covariances():
    pf = make(n=40)
    pf.init_clusters([(-2.25, -3.0, math.pi / 2), (-2.25, 3.0, -math.pi / 2)], (0.3, 0.3, math.radians(15)))
    assert set(np.round(pf.y, 6)) == {-3.0, 3.0} and pf.pxx == pytest.approx(np.full(40, 0.03))
    assert np.abs(wrap(pf.a - np.where(pf.y < 0, math.pi / 2, -math.pi / 2))).max() <= math.radians(15)
    est, std, _ = pf.estimate()
    assert std[1] > 2.9                         # two clusters 6 m apart, each a Gaussian
    pf.reset_heading(0.5)
    assert pf.pxx == pytest.approx(np.full(40, 0.28)) and np.hypot(np.cos(pf.a).mean(), np.sin(pf.a).mean()) < 0.5
    pf.w[:] = -np.arange(40.0)
    pf.inject(np.array([[1.0, 1.0, 0.0], [2.0, 2.0, 1.0]]))
    assert set(np.flatnonzero(pf.x == 1.0)) | set(np.flatnonzero(pf.x == 2.0)) == {38, 39}
    assert pf.pxx[39] == pytest.approx(PARAMS.rao_blackwellized.inject_sd_m ** 2)


def test_hypotheses_off_the_field_and_non_finite_ones():
    pf = make(n=40)
    pf.init_clusters([(1.0, -1.0, 0.5)], (0.1, 0.1, 0.1))
    pf.x[:10] = 9.0
    pf.pyy[10:20] = np.nan
    pf.finish_frame(hold=True)
    assert pf.x.max() == pytest.approx(FIELD.x_max) and np.all(pf.w[:10] < -10) and np.all(pf.w[10:20] == -np.inf)
    est, std, cov = pf.estimate()
    assert np.all(np.isfinite([*est, *std, *cov])) and est[:2] == pytest.approx((1.0, -1.0), abs=0.15)
