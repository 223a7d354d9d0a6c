"""Colortable training from labelled pixels, as the paper describes (§3.1.3).

API
---
    result = train(y, u, v, classes, class_bits, seed=0)
    result.colortable.write("configs/vision/lut_sim.raw", source="trained from sim ground truth, scenes ...")

- `y, u, v`: uint8 arrays of the same shape (any shape; flattened), one colour sample each.
- `classes`: int array of that shape, the class id of each sample (e.g. a segmentation id).
- `class_bits`: {class id: label bit}, e.g. {1: Label.FIELD, 2: Label.WHITE, 3: Label.ORANGE,
  4: Label.YELLOW, 0: 0}. A class mapped to 0 is *background* (sky, robots' bodies, the
  surroundings): it is trained like a colour and wins bins for "no colour". Ids not in the map
  (e.g. -1 for unlabelled pixels) are ignored. Several ids may map to the same bit.
- `samples_from_yuyv(yuyv, mask)` turns a YUYV frame (H, 2W) and a per-pixel class mask (H, W)
  into such arrays (both pixels of each pair: each has its own Y and the pair's U, V).
- Returns `TrainResult`: `.colortable` (a `Colortable`, side-file meta filled in except the
  source) and `.stats` per label name (samples, seed bins, Gaussian-mixture bins, final entries).
- Deterministic: the same inputs and `seed` give the same table byte for byte.

Method (all vectorised over the 64³ = 262144 bins of the table)
------
(a) Seeds: each class's pixels hit table bins; a bin hit at least `min_seed_count` times seeds
    its class, and the seed grows to the bins within `grow_threshold` (8-bit YUV distance, a
    ball). Where classes' grown seeds meet, the one with more hits nearby wins.
(b) Gaussian-mixture / Bayes expansion: per class a `components`-component Gaussian mixture
    (full covariance, EM in numpy, k-means++ start) is fitted to its samples. Every bin goes to
    the class with the highest posterior, prior × likelihood (prior ∝ samples, or uniform), among
    the classes for which it is *likely*: its likelihood at least `min_likelihood_ratio` times the
    level that all but the `outlier_quantile` least likely of the class's own samples reach. A
    bin likely for no class is *unknown*.
The table is (b), with the unknown bins filled from (a); background (and unknown bins with no
seed) are 0. So colours seen in training are covered, boundaries between classes follow the
densities, and a colour far from every class stays 0.
"""
from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .colortable import LUT_SIZE, Colortable, ColortableMeta, bin_centres, lut_index
from .labels import LABELS, NAMES, Label
from .label import check_yuyv

BACKGROUND = 0
# Densities are evaluated only within this many standard deviations (per axis) of a component's
# mean: beyond, the Mahalanobis distance to it is larger still, e^(-32) below its peak, far under
# the minimum likelihood (a few standard deviations).
NEAR_SIGMAS = 8.0


@dataclass
class Gmm:
    """A Gaussian mixture in (Y, U, V): weights (k,), means (k, 3), covariances (k, 3, 3)."""

    weights: np.ndarray
    means: np.ndarray
    covs: np.ndarray

    def log_pdf(self, x: np.ndarray) -> np.ndarray:
        """log p(x) for (N, 3) points."""
        return _logsumexp(self._component_log_pdf(x), axis=1)

    def support(self, sigmas: float) -> np.ndarray:
        """(262144,) bool: the table bins within `sigmas` standard deviations (per axis) of a mean."""
        grid = np.zeros((64, 64, 64), bool)
        for mu, cov in zip(self.means, self.covs):
            half = sigmas * np.sqrt(np.diag(cov))
            lo = np.clip(np.floor((mu - half) / 4), 0, 63).astype(int)
            hi = np.clip(np.floor((mu + half) / 4), 0, 63).astype(int) + 1
            grid[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] = True
        return grid.ravel()

    def _component_log_pdf(self, x: np.ndarray) -> np.ndarray:
        """(N, k): log(weight_j · N(x; mean_j, cov_j))."""
        out = np.empty((x.shape[0], len(self.weights)))
        for j, (w, mu, cov) in enumerate(zip(self.weights, self.means, self.covs)):
            chol = np.linalg.cholesky(cov)
            z = (x - mu) @ np.linalg.inv(chol).T
            out[:, j] = (np.log(w) - 0.5 * np.einsum("ij,ij->i", z, z)
                         - np.log(np.diag(chol)).sum() - 1.5 * np.log(2 * np.pi))
        return out


def _logsumexp(a: np.ndarray, axis: int) -> np.ndarray:
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    return (m + np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True))).squeeze(axis)


def fit_gmm(x: np.ndarray, components: int, rng: np.random.Generator, iterations: int = 100,
            tol: float = 1e-5, reg: float = 4.0) -> Gmm:
    """EM for a full-covariance Gaussian mixture on (N, 3) samples.

    `reg` (in 8-bit units²) is added to every covariance: samples are integers (and a rendered
    class may be a single colour), so a component must never collapse to a point."""
    x = np.asarray(x, np.float64)
    n = len(x)
    k = max(1, min(components, n // 10))
    eye = np.eye(3) * reg
    # k-means++ start: each further mean is a sample drawn with probability ∝ squared distance.
    means = [x[rng.integers(n)]]
    for _ in range(1, k):
        d2 = np.min([np.sum((x - m) ** 2, axis=1) for m in means], axis=0)
        total = d2.sum()
        means.append(x[rng.choice(n, p=d2 / total)] if total > 0 else x[rng.integers(n)])
    gmm = Gmm(np.full(k, 1.0 / k), np.array(means), np.repeat((np.cov(x.T) + eye)[None] if n > 1 else eye[None], k, 0))
    prev = -np.inf
    for _ in range(iterations):
        logp = gmm._component_log_pdf(x)
        total = _logsumexp(logp, axis=1)
        ll = total.mean()
        resp = np.exp(logp - total[:, None])          # E step: (N, k) responsibilities
        nk = resp.sum(axis=0) + 1e-12                 # M step
        means = (resp.T @ x) / nk[:, None]
        covs = np.empty((k, 3, 3))
        for j in range(k):
            d = x - means[j]
            covs[j] = (resp[:, j, None] * d).T @ d / nk[j] + eye
        gmm = Gmm(nk / nk.sum(), means, covs)
        if ll - prev < tol:
            break
        prev = ll
    return gmm


def _dilate_max(counts: np.ndarray, radius_bins: float) -> np.ndarray:
    """Grey dilation of a (64, 64, 64) count grid with a ball of `radius_bins`: each bin gets
    the largest count within that distance."""
    r = int(np.floor(radius_bins))
    if r < 1:
        return counts.copy()
    padded = np.pad(counts, r)
    out = counts.copy()
    n = counts.shape[0]
    for dy in range(-r, r + 1):
        for du in range(-r, r + 1):
            for dv in range(-r, r + 1):
                if dy * dy + du * du + dv * dv > radius_bins * radius_bins or not (dy or du or dv):
                    continue
                np.maximum(out, padded[r + dy:r + dy + n, r + du:r + du + n, r + dv:r + dv + n], out=out)
    return out


@dataclass
class ClassStats:
    bit: int
    samples: int
    seed_bins: int = 0       # bins the grown seeds gave this class
    gmm_bins: int = 0        # bins the Gaussian-mixture / Bayes step gave it
    entries: int = 0         # entries of the final table with this class


@dataclass
class TrainResult:
    colortable: Colortable
    stats: dict[str, ClassStats] = field(default_factory=dict)  # label name (or "background") -> stats
    gmms: dict[str, Gmm] = field(default_factory=dict)
    # (262144,) bool: the bins some class (background too) won, by (a) or (b); the rest are unknown
    # (0 in the table). An editor that trains on top of another table keeps that table's unknown bins.
    assigned: np.ndarray | None = None


def samples_from_yuyv(yuyv: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(y, u, v, classes) of every pixel of a YUYV frame (H, 2W) with its class mask (H, W).

    Pixel 2i has Y0 and pixel 2i+1 has Y1 of pair i; both have the pair's U and V."""
    w, h = check_yuyv(yuyv)
    mask = np.asarray(mask)
    if mask.shape != (h, w):
        raise ValueError(f"class mask must be {(h, w)} for a {w}x{h} YUYV frame, got {mask.shape}")
    quad = yuyv.reshape(h, w // 2, 4)
    y = quad[:, :, [0, 2]].reshape(h, w)
    u = np.repeat(quad[:, :, 1], 2, axis=1)
    v = np.repeat(quad[:, :, 3], 2, axis=1)
    return y.ravel(), u.ravel(), v.ravel(), mask.ravel()


def train(y: Any, u: Any, v: Any, classes: Any, class_bits: Mapping[int, int], *,
          seed: int = 0,
          grow_threshold: float = 8.0,
          min_seed_count: int = 2,
          components: int = 3,
          prior: str = "count",
          outlier_quantile: float = 0.01,
          min_likelihood_ratio: float = 0.05,
          max_samples: int = 40000,
          source: str = "") -> TrainResult:
    """Train a colortable from labelled colour samples (see the module doc for the method)."""
    y, u, v, cls = (np.asarray(a).ravel() for a in (y, u, v, classes))
    if not (len(y) == len(u) == len(v) == len(cls)):
        raise ValueError(f"y, u, v and classes must have the same size, got {len(y)}, {len(u)}, {len(v)}, {len(cls)}")
    for name, a in (("y", y), ("u", u), ("v", v)):
        if a.dtype != np.uint8:
            raise ValueError(f"{name} must be uint8, got {a.dtype}")
    if prior not in ("count", "uniform"):
        raise ValueError(f"prior must be 'count' or 'uniform', got {prior!r}")
    single_bits = {int(lb) for lb in LABELS}
    for cid, bit in class_bits.items():
        if int(bit) != BACKGROUND and int(bit) not in single_bits:
            raise ValueError(f"class {cid}: {bit} is not a single label bit ({', '.join(f'{n}={int(lb)}' for lb, n in NAMES.items())}) or 0 (background)")
    rng = np.random.default_rng(seed)

    # The training classes: one per distinct bit (background first), with their samples.
    bits = sorted({int(b) for b in class_bits.values()})
    ids_of = {b: [cid for cid, cb in class_bits.items() if int(cb) == b] for b in bits}
    members = {b: np.isin(cls, ids_of[b]) for b in bits}
    bits = [b for b in bits if members[b].any()]
    if not any(b != BACKGROUND for b in bits):
        raise ValueError("no samples of any colour class: every class id is background or absent")
    idx = lut_index(y, u, v)
    names = {b: ("background" if b == BACKGROUND else NAMES[Label(b)]) for b in bits}
    stats = {names[b]: ClassStats(b, int(members[b].sum())) for b in bits}

    # (a) Seeds grown by the threshold: per class the hit count of every bin, dilated.
    seed_score = np.zeros((len(bits), LUT_SIZE), np.int32)
    for i, b in enumerate(bits):
        hits = np.bincount(idx[members[b]], minlength=LUT_SIZE).astype(np.int32)
        hits[hits < min_seed_count] = 0
        seed_score[i] = _dilate_max(hits.reshape(64, 64, 64), grow_threshold / 4.0).ravel()
    seed_best = np.argmax(seed_score, axis=0)
    seed_class = np.where(seed_score.max(axis=0) > 0, seed_best, -1)  # index into bits, -1 none

    # (b) Gaussian mixture per class, Bayes over every bin centre, a minimum likelihood per class.
    centres = bin_centres()
    loglik = np.full((len(bits), LUT_SIZE), -np.inf)
    likely = np.zeros((len(bits), LUT_SIZE), bool)
    gmms: dict[str, Gmm] = {}
    total = sum(stats[names[b]].samples for b in bits)
    log_prior = np.empty(len(bits))
    for i, b in enumerate(bits):
        pts = np.stack([y[members[b]], u[members[b]], v[members[b]]], axis=1).astype(np.float64)
        if len(pts) > max_samples:
            pts = pts[rng.choice(len(pts), max_samples, replace=False)]
        gmm = fit_gmm(pts, components, rng)
        gmms[names[b]] = gmm
        near = gmm.support(NEAR_SIGMAS)  # elsewhere the density is far below any likelihood floor
        loglik[i, near] = gmm.log_pdf(centres[near])
        floor = np.quantile(gmm.log_pdf(pts), outlier_quantile) + np.log(min_likelihood_ratio)
        likely[i] = loglik[i] >= floor
        log_prior[i] = np.log(stats[names[b]].samples / total) if prior == "count" else 0.0
    posterior = np.where(likely, loglik + log_prior[:, None], -np.inf)
    gmm_best = np.argmax(posterior, axis=0)
    gmm_class = np.where(likely.any(axis=0), gmm_best, -1)

    final = np.where(gmm_class >= 0, gmm_class, seed_class)
    bit_of = np.array(bits + [BACKGROUND], np.uint8)  # index -1 -> background (0)
    lut = bit_of[final]
    for i, b in enumerate(bits):
        s = stats[names[b]]
        s.seed_bins = int((seed_class == i).sum())
        s.gmm_bins = int((gmm_class == i).sum())
        s.entries = int((final == i).sum())

    table = Colortable(lut)
    entries = table.entries()
    trained = [NAMES[Label(b)] for b in bits if b != BACKGROUND]
    table.meta = ColortableMeta(classes=trained, source=source,
                                date=dt.datetime.now(dt.timezone.utc).replace(microsecond=0),
                                entries={n: entries.get(n, 0) for n in trained})
    return TrainResult(table, stats, gmms, final >= 0)
