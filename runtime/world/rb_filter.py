"""The paper's pose filter: a hybrid Rao-Blackwellized filter (team paper §4, Fig. 8),
vectorised over hypotheses, with the particle filter's interface (runtime/world/pose_filter.py).

    P(x, y, theta) = sum_i P(theta_i) P(x, y | theta_i)

Each hypothesis i is a heading sample a_i with a log-weight w_i and a 2-D Gaussian over the
position given that heading: mean (x_i, y_i) and covariance [[pxx, pxy], [pxy, pyy]] (kept in
self.x, self.y, self.pxx, self.pxy, self.pyy so the world model's code sees the same arrays as
for particles). The 2x2 algebra is written out (no np.linalg on stacks of tiny matrices).

- Odometry (the motion update): each mean moves by R(a_i)(dx, dy); the heading by da plus sampled
  noise (sd odom_noise_a |da| + odom_noise_a_per_m dist, as the particle filter); the covariance
  grows by (odom_noise_xy dist)^2 + process_noise_m^2 in x and y.
- A single landmark (post, corner, far goal) seen at (r, b): given heading a_i it places the robot
  at m_i = L - r (cos(a_i + b), sin(a_i + b)), with covariance R_i = sr^2 u u' + (r sa)^2 v v'
  (u along the ray, v across it). A Kalman update of the position per hypothesis (L: the
  candidate nearest the mean, as the particle filter matches), and the innovation's likelihood
  re-weights the hypothesis: w -= scale (min(nu' S^-1 nu, weight cap) + log det S - log det R)
  with S = P + R / weight (a tempered likelihood: weight 0.5 counts an observation half; the
  particle filter's convention, no 1/2; the log-det terms make a zero-covariance hypothesis pay
  exactly the particle filter's err). Beyond the cap the observation is an outlier for that
  hypothesis: weighed at the cap, no Kalman update. A wrong heading puts m_i where the
  hypothesis is not, so the weights correct the headings and the Kalman update the position.
  UPenn's nudge fractions (filt) are not used.
- A triangulated goal (two posts): given heading a_i the posts' midpoint puts the robot at the
  candidate pose's position rotated about the goal centre by a_i - c_a; R = sr^2 I; the weight
  also takes the heading's (wrap(c_a - a_i) / sa)^2.
- Lines: per hypothesis and seen line the nearest straight field line at the mean (as the
  particle filter's line_errors). Both ends' distances across it are one linear measurement of
  the position along the field line's normal n (the ends share n: their joint update is one
  scalar update with the mean distance and variance sigma^2 / 2); weight line_weight (chi^2 +
  overshoot^2 / sigma^2, capped, + log-det term). Lines fix one coordinate each and, through the
  weights, the heading; corners, at corner_weight, likewise mainly the heading, as the paper says.
- Resampling: stratified, every `resample_period_s` of robot time (the paper's 0.1 s), unless the
  world model holds it (settling after an initialisation); the best hypothesis keeps slot 0;
  `heading_noise_deg` on the other headings, so copies of a hypothesis explore nearby headings.
- The same initialisation, fall (reset_heading), injection and bounds rules as the particle filter.
- estimate(): the pose as the particle filter's (weighted mean of the means near the best); std
  and position covariance of the whole mixture: sum w (P + d d') / sum w.

Every observation returns the same static error of the `probe` pose as the particle filter (the
world model's agreement measure compares alike). State: plain numpy arrays (picklable).
Reads/writes no tables (the world model does).
"""
from __future__ import annotations

import math

import numpy as np

from runtime.world.field_map import FieldMap
from runtime.world.params import LocalizationParams
from runtime.world.pose_filter import PoseFilter, wrap

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

P_MIN = 1e-6  # m^2: keeps every covariance positive definite through rounding


class RaoBlackwellizedFilter(PoseFilter):
    def __init__(self, field: FieldMap, params: LocalizationParams, rng: np.random.Generator):
        rb = params.rao_blackwellized
        super().__init__(field, params.model_copy(update={"n": rb.n}), rng)
        self.rb = rb
        n = rb.n
        self.pxx = np.ones(n)
        self.pyy = np.ones(n)
        self.pxy = np.zeros(n)
        self.last_resample_t: float | None = None

    # ---- initialisation ------------------------------------------------------------------------

    def init_clusters(self, centres, spread) -> None:
        """Means at the centres (split evenly), covariance the uniform spread's variance
        (spread^2 / 3), headings uniform within +-spread."""
        n, k = self.n, len(centres)
        c = np.asarray(centres, float)[np.arange(n) % k]
        self.x, self.y = c[:, 0].copy(), c[:, 1].copy()
        self.a = wrap(c[:, 2] + spread[2] * self.rng.uniform(-1.0, 1.0, n))
        self.pxx = np.full(n, max(spread[0] ** 2 / 3.0, P_MIN))
        self.pyy = np.full(n, max(spread[1] ** 2 / 3.0, P_MIN))
        self.pxy = np.zeros(n)
        self.w = np.zeros(n)

    def init_uniform(self) -> None:
        super().init_uniform()
        self._set_cov(np.arange(self.n), 1.0)

    def reset_heading(self, spread_m: float = 0.0) -> None:
        """A fall: every heading uniform, each covariance widened by spread_m^2."""
        self.a = self.rng.uniform(-math.pi, math.pi, self.n)
        self.pxx = self.pxx + spread_m ** 2
        self.pyy = self.pyy + spread_m ** 2
        self.w = np.zeros(self.n)

    def inject(self, poses: np.ndarray, log_prior: np.ndarray | None = None) -> None:
        m = min(len(poses), self.n - 1)
        if m <= 0:
            return
        worst = np.argsort(self.w)[:m]
        self.x[worst], self.y[worst], self.a[worst] = poses[:m, 0], poses[:m, 1], wrap(poses[:m, 2])
        self._set_cov(worst, self.rb.inject_sd_m ** 2)
        self.w[worst] = self.w.max() + (0.0 if log_prior is None else log_prior[:m])

    def _set_cov(self, idx, var: float) -> None:
        self.pxx[idx] = var
        self.pyy[idx] = var
        self.pxy[idx] = 0.0

    # ---- motion ---------------------------------------------------------------------------------

    def odometry(self, dx: float, dy: float, da: float) -> None:
        if dx == 0.0 and dy == 0.0 and da == 0.0:
            return
        p = self.params
        dist = math.hypot(dx, dy)
        c, s = np.cos(self.a), np.sin(self.a)
        self.x += c * dx - s * dy
        self.y += s * dx + c * dy
        sd_a = p.odom_noise_a * abs(da) + p.odom_noise_a_per_m * dist
        self.a = wrap(self.a + da + sd_a * self.rng.standard_normal(self.n))
        q = (p.odom_noise_xy * dist) ** 2 + self.rb.process_noise_m ** 2
        self.pxx += q
        self.pyy += q

    # ---- Kalman updates (2x2 written out, vectorised over hypotheses) ---------------------------

    def _update_2d(self, mx, my, rxx, rxy, ryy, cap):
        """Position measurement (mx, my) with covariance R per hypothesis: Kalman update of the
        hypotheses whose chi^2 is within `cap`; returns (min(chi^2, cap), log det S - log det R)."""
        sxx, sxy, syy = self.pxx + rxx, self.pxy + rxy, self.pyy + ryy
        det = sxx * syy - sxy * sxy
        ix, iy = mx - self.x, my - self.y
        # S^-1 = [[syy, -sxy], [-sxy, sxx]] / det
        chi2 = (syy * ix * ix - 2.0 * sxy * ix * iy + sxx * iy * iy) / det
        logdet = np.log(det / (rxx * ryy - rxy * rxy))
        ok = chi2 <= cap
        # K = P S^-1
        kxx = (self.pxx * syy - self.pxy * sxy) / det
        kxy = (self.pxy * sxx - self.pxx * sxy) / det
        kyx = (self.pxy * syy - self.pyy * sxy) / det
        kyy = (self.pyy * sxx - self.pxy * sxy) / det
        kxx, kxy, kyx, kyy = kxx * ok, kxy * ok, kyx * ok, kyy * ok
        self.x = self.x + kxx * ix + kxy * iy
        self.y = self.y + kyx * ix + kyy * iy
        # P' = (I - K) P (symmetrised)
        pxx = (1.0 - kxx) * self.pxx - kxy * self.pxy
        pyy = -kyx * self.pxy + (1.0 - kyy) * self.pyy
        pxy = 0.5 * ((1.0 - kxx) * self.pxy - kxy * self.pyy + (-kyx * self.pxx + (1.0 - kyy) * self.pxy))
        self.pxx, self.pyy, self.pxy = np.maximum(pxx, P_MIN), np.maximum(pyy, P_MIN), pxy
        return np.minimum(chi2, cap), logdet

    def observe_landmark(self, r: float, bearing: float, candidates: np.ndarray, r_sigma: float, a_sigma: float,
                         filt: tuple[float, float], probe=None, weight: float = 1.0) -> float:
        err, k, _ = self.landmark_error(*self._with(probe), r, bearing, candidates, r_sigma, a_sigma)
        n = self.n
        probe_err = float(err[n]) if probe is not None else math.nan
        k = k[:n]
        cu, su = np.cos(self.a + bearing), np.sin(self.a + bearing)
        mx = candidates[k, 0] - r * cu
        my = candidates[k, 1] - r * su
        w = max(weight, 1e-9)
        va, vc = r_sigma ** 2 / w, (r * a_sigma) ** 2 / w   # along and across the ray
        rxx = va * cu * cu + vc * su * su
        ryy = va * su * su + vc * cu * cu
        rxy = (va - vc) * cu * su
        chi2, logdet = self._update_2d(mx, my, rxx, rxy, ryy, w * self.params.error_cap)
        self.w -= self.params.likelihood_scale * (chi2 + logdet)
        self.observed = True
        return probe_err

    def observe_goal_pose(self, candidates: np.ndarray, r_sigma: float, a_sigma: float,
                          filt: tuple[float, float], probe=None) -> float:
        """`candidates` (2, 3) as goal_candidates makes them: row g fits goal g (field.goal_centres[g])."""
        err, k = self.pose_error(*self._with(probe), candidates, r_sigma, a_sigma)
        n = self.n
        probe_err = float(err[n]) if probe is not None else math.nan
        k = k[:n]
        c = candidates[k]
        g = self.field.goal_centres[k]
        # the posts' midpoint seen from heading a_i: the candidate's position turned about the goal centre
        turn = self.a - c[:, 2]
        ct, st = np.cos(turn), np.sin(turn)
        ox, oy = c[:, 0] - g[:, 0], c[:, 1] - g[:, 1]
        mx, my = g[:, 0] + ct * ox - st * oy, g[:, 1] + st * ox + ct * oy
        var = r_sigma ** 2
        cap = self.params.error_cap
        chi2, logdet = self._update_2d(mx, my, var, 0.0, var, cap)
        head = np.minimum((wrap(c[:, 2] - self.a) / a_sigma) ** 2, cap)
        self.w -= self.params.likelihood_scale * (np.minimum(chi2 + head, cap) + logdet)
        self.observed = True
        return probe_err

    def _nearest_segments(self, ends: np.ndarray) -> np.ndarray:
        """Per hypothesis and seen line, the index of the nearest straight field line at the mean
        (the particle filter's line_errors' choice). Shape (n, L)."""
        c, s = np.cos(self.a)[:, None, None], np.sin(self.a)[:, None, None]
        ex, ey = ends[None, :, :, 0], ends[None, :, :, 1]
        fx = (self.x[:, None, None] + c * ex - s * ey)[..., None]
        fy = (self.y[:, None, None] + s * ex + c * ey)[..., None]
        rx, ry = fx - self._seg_a[:, 0], fy - self._seg_a[:, 1]
        ux, uy = self._seg_u[:, 0], self._seg_u[:, 1]
        along = rx * ux + ry * uy
        across = rx * uy - ry * ux
        over = np.maximum(0.0, -along) + np.maximum(0.0, along - self._seg_len)
        return (across * across + over * over).sum(axis=2).argmin(axis=2)

    def observe_lines(self, ends: np.ndarray, sigmas: np.ndarray, probe=None) -> np.ndarray:
        """Per seen line (ends (L, 2, 2) robot frame, sigmas (L,)) a scalar Kalman update of the
        position across the nearest field line, and the weight; the probe pose's capped error per
        line as the particle filter's (empty without a probe)."""
        p = self.params
        cap = p.error_cap
        probe_err = (np.minimum(self.line_errors(np.array([probe[0]]), np.array([probe[1]]), np.array([probe[2]]),
                                                 ends, sigmas), cap)[0] if probe is not None else np.empty(0))
        seg = self._nearest_segments(ends)                       # (n, L)
        c, s = np.cos(self.a), np.sin(self.a)
        total = np.zeros(self.n)
        for line in range(len(ends)):
            sig2 = float(sigmas[line]) ** 2
            j = seg[:, line]
            ax, ay = self._seg_a[j, 0], self._seg_a[j, 1]
            ux, uy = self._seg_u[j, 0], self._seg_u[j, 1]
            nx, ny = uy, -ux                                     # across = n . (f - A), as line_errors
            nu, over2 = [], 0.0
            for end in range(2):
                ex, ey = ends[line, end]
                fx, fy = self.x + c * ex - s * ey, self.y + s * ex + c * ey
                rx, ry = fx - ax, fy - ay
                along = rx * ux + ry * uy
                nu.append(-(rx * nx + ry * ny))
                o = np.maximum(0.0, -along) + np.maximum(0.0, along - self._seg_len[j])
                over2 = over2 + o * o
            pnx, pny = self.pxx * nx + self.pxy * ny, self.pxy * nx + self.pyy * ny   # P n
            sn = nx * pnx + ny * pny                                                  # n' P n
            # both ends share n: S = sn 11' + sig2 I; chi^2 and log det in closed form
            chi2 = (nu[0] ** 2 + nu[1] ** 2 - sn * (nu[0] + nu[1]) ** 2 / (sig2 + 2.0 * sn)) / sig2
            logdet = np.log1p(2.0 * sn / sig2)
            ok = chi2 <= cap
            # joint update == one scalar update with the mean distance and variance sig2 / 2
            gain = ok / (sn + 0.5 * sig2)
            inn = 0.5 * (nu[0] + nu[1])
            self.x = self.x + gain * pnx * inn
            self.y = self.y + gain * pny * inn
            self.pxx = np.maximum(self.pxx - gain * pnx * pnx, P_MIN)
            self.pyy = np.maximum(self.pyy - gain * pny * pny, P_MIN)
            self.pxy = self.pxy - gain * pnx * pny
            total += np.minimum(chi2 + over2 / sig2, cap) + logdet
        self.w -= (p.likelihood_scale * p.line_weight) * total
        self.observed = True
        return probe_err

    # ---- upkeep ---------------------------------------------------------------------------------

    def finish_frame(self, hold: bool = False, t: float | None = None) -> bool:
        """Field bounds, non-finite hypotheses, normalisation; stratified resampling every
        resample_period_s of robot time `t` (every frame with an observation without one),
        unless `hold`. True if it resampled."""
        p, f = self.params, self.field
        bad = ~(np.isfinite(self.x) & np.isfinite(self.y) & np.isfinite(self.a) & np.isfinite(self.w)
                & np.isfinite(self.pxx) & np.isfinite(self.pyy) & np.isfinite(self.pxy))
        if bad.any():
            if bad.all():
                self.init_uniform()
            else:
                self.w[bad] = -np.inf
                self.x[bad] = self.y[bad] = self.a[bad] = 0.0
                self._set_cov(bad, 1.0)
        over = np.maximum(0.0, np.abs(self.x) - f.x_max) + np.maximum(0.0, np.abs(self.y) - f.y_max)
        if over.any():
            self.w -= over / p.out_penalty_m
            np.clip(self.x, -f.x_max, f.x_max, out=self.x)
            np.clip(self.y, -f.y_max, f.y_max, out=self.y)
        self.w -= self.w.max()
        if hold:
            self.observed = False
            return False
        if t is None:
            due = self.observed or bad.any()
        else:
            due = self.last_resample_t is None or t - self.last_resample_t >= self.rb.resample_period_s - 1e-9
        self.observed = False
        if due:
            self.resample()
            self.last_resample_t = t
        return bool(due)

    def resample(self) -> None:
        """Stratified: one uniform draw in each of n equal strata of the cumulative weight."""
        n = self.n
        w = np.exp(self.w - self.w.max())
        cum = np.cumsum(w)
        cum /= cum[-1]
        idx = np.searchsorted(cum, (np.arange(n) + self.rng.uniform(size=n)) / n)
        np.minimum(idx, n - 1, out=idx)
        idx[0] = int(np.argmax(self.w))
        noise = self.rng.standard_normal(n)
        noise[0] = 0.0  # the best hypothesis stays as it is
        self.x, self.y = self.x[idx], self.y[idx]
        self.pxx, self.pyy, self.pxy = self.pxx[idx], self.pyy[idx], self.pxy[idx]
        self.a = wrap(self.a[idx] + math.radians(self.rb.heading_noise_deg) * noise)
        self.w = np.zeros(n)
        self.resamples += 1

    def estimate(self):
        """(pose, std, cov): the pose as the particle filter's; std and position covariance of
        the whole mixture (each hypothesis' covariance plus the spread of the means)."""
        pose, _, _ = super().estimate()
        w = np.exp(self.w - self.w.max())
        sw = w.sum()
        mx, my = w @ self.x / sw, w @ self.y / sw
        dx, dy = self.x - mx, self.y - my
        cxx = float(w @ (self.pxx + dx * dx) / sw)
        cyy = float(w @ (self.pyy + dy * dy) / sw)
        cxy = float(w @ (self.pxy + dx * dy) / sw)
        ma = math.atan2(w @ np.sin(self.a), w @ np.cos(self.a))
        da = wrap(self.a - ma)
        sa = float(math.sqrt(w @ (da * da) / sw))
        return pose, (math.sqrt(cxx), math.sqrt(cyy), sa), (cxx, cyy, cxy)
