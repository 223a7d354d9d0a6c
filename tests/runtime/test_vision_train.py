"""Colortable training (seeds grown by a threshold + Gaussian-mixture/Bayes) on synthetic colour clusters."""
from __future__ import annotations

import numpy as np
import pytest

from runtime.vision.colortable import bin_centres
from runtime.vision.label import label_a
from runtime.vision.labels import FIELD, ORANGE, WHITE, YELLOW
from runtime.vision.train import fit_gmm, samples_from_yuyv, train

# class id -> (mean Y, U, V, label bit); id 0 is background (e.g. the surroundings), 9 is unlabelled.
CLUSTERS = {
    1: ((150, 60, 200), ORANGE),
    2: ((100, 90, 90), FIELD),
    3: ((230, 128, 128), WHITE),
    4: ((190, 30, 150), YELLOW),
    0: ((60, 150, 110), 0),
}
BITS = {cid: bit for cid, (_, bit) in CLUSTERS.items()}


def samples(seed: int, n: int = 4000, sigma: float = 5.0):
    rng = np.random.default_rng(seed)
    ys, us, vs, cs = [], [], [], []
    for cid, (mean, _) in CLUSTERS.items():
        p = rng.normal(mean, sigma, (n, 3)).round().clip(0, 255).astype(np.uint8)
        ys.append(p[:, 0]), us.append(p[:, 1]), vs.append(p[:, 2]), cs.append(np.full(n, cid))
    # Unlabelled pixels (id 9, not in the map) of a colour no class has: ignored by training.
    ys.append(np.full(500, 20, np.uint8)), us.append(np.full(500, 240, np.uint8))
    vs.append(np.full(500, 20, np.uint8)), cs.append(np.full(500, 9))
    return tuple(np.concatenate(a) for a in (ys, us, vs, cs))


@pytest.fixture(scope="module")
def trained():
    return train(*samples(1), BITS, seed=0, source="synthetic clusters")


def test_fresh_pixels_of_each_cluster_are_labelled_right(trained):
    table = trained.colortable
    y, u, v, c = samples(99)                                  # new draws, not the training pixels
    got = table.lookup(y, u, v)
    for cid, (_, bit) in CLUSTERS.items():
        sel = c == cid
        rate = np.mean(got[sel] == int(bit))
        assert rate > 0.99, (cid, rate)
    for cid, (mean, bit) in CLUSTERS.items():
        assert table.lookup(*mean) == int(bit)


def test_colours_far_from_every_cluster_stay_zero(trained):
    table = trained.colortable
    for far in [(20, 240, 20), (128, 128, 128), (0, 0, 0), (255, 255, 255), (240, 200, 40)]:
        assert table.lookup(*far) == 0, far
    # Most of the colour cube is no class at all.
    assert np.count_nonzero(table.lut) < 0.05 * table.lut.size


def test_the_bayes_step_expands_beyond_the_seeds():
    # Sparse training (150 pixels a class, seeds not grown): the seeds alone (an impossible likelihood
    # floor switches the Bayes step off) miss much of each cluster; the fitted densities fill it in,
    # and every bin they add is nearer its own class's centre than any other.
    y, u, v, c = samples(6, n=150)
    seeds_only = train(y, u, v, c, BITS, seed=0, grow_threshold=0, min_seed_count=1, min_likelihood_ratio=1e9)
    full = train(y, u, v, c, BITS, seed=0, grow_threshold=0, min_seed_count=1)
    fy, fu, fv, fc = samples(98)
    for cid, (mean, bit) in CLUSTERS.items():
        sel = fc == cid
        seeds_rate = np.mean(seeds_only.colortable.lookup(fy[sel], fu[sel], fv[sel]) == int(bit))
        full_rate = np.mean(full.colortable.lookup(fy[sel], fu[sel], fv[sel]) == int(bit))
        assert full_rate > 0.98, (cid, full_rate)
        if bit:                                               # (background is 0 either way)
            assert seeds_rate < 0.9, (cid, seeds_rate)
            added = np.flatnonzero((full.colortable.lut == int(bit)) & (seeds_only.colortable.lut == 0))
            assert len(added) > 100
            centres = bin_centres()[added]
            dist = {k: np.linalg.norm(centres - np.array(m), axis=1) for k, (m, _) in CLUSTERS.items()}
            assert all((dist[cid] < dist[k]).all() for k in CLUSTERS if k != cid)
    st = full.stats["orange"]
    assert st.gmm_bins > 0 and st.entries >= st.gmm_bins and st.samples == 150
    assert set(full.stats) == {"background", "orange", "field", "white", "yellow"}


def test_meta_and_files(trained, tmp_path):
    table = trained.colortable
    assert table.meta.classes == ["orange", "yellow", "field", "white"]
    assert table.meta.entries == table.entries()
    assert table.meta.source == "synthetic clusters"
    table.write(tmp_path / "synthetic.raw")
    from runtime.vision.colortable import Colortable
    assert Colortable.read(tmp_path / "synthetic.raw") == table


def test_deterministic_with_a_seed():
    a = train(*samples(2, n=1500), BITS, seed=7)
    b = train(*samples(2, n=1500), BITS, seed=7)
    assert a.colortable.lut.tobytes() == b.colortable.lut.tobytes()


def test_seeds_alone_cover_a_class_whose_mixture_is_cut_off():
    # With an impossible likelihood floor the Bayes step assigns nothing: the grown seeds remain.
    y, u, v, c = samples(3, n=1500)
    r = train(y, u, v, c, BITS, seed=0, min_likelihood_ratio=1e9)
    assert all(s.gmm_bins == 0 for s in r.stats.values())
    t = r.colortable
    assert t.lookup(150, 60, 200) == int(ORANGE)
    assert t.lookup(150 + 8, 60, 200) == int(ORANGE)          # grown by the 8-unit threshold
    assert t.lookup(20, 240, 20) == 0


def test_samples_from_a_yuyv_frame_and_labelling_it():
    # A 4x2-pixel frame: left pair orange-ish, right pair field-ish, and its class mask.
    yuyv = np.array([[150, 60, 152, 200, 100, 90, 98, 90]] * 2, np.uint8)
    mask = np.array([[1, 1, 2, 2]] * 2)
    y, u, v, c = samples_from_yuyv(yuyv, mask)
    np.testing.assert_array_equal(y[:4], [150, 152, 100, 98])
    np.testing.assert_array_equal(u[:4], [60, 60, 90, 90])
    np.testing.assert_array_equal(v[:4], [200, 200, 90, 90])
    np.testing.assert_array_equal(c[:4], [1, 1, 2, 2])
    with pytest.raises(ValueError, match=r"class mask must be \(2, 4\)"):
        samples_from_yuyv(yuyv, mask[:, :3])
    table = train(*samples(4, n=1500), BITS, seed=0).colortable
    np.testing.assert_array_equal(label_a(yuyv, table), [[int(ORANGE), int(FIELD)]])


def test_bad_inputs():
    y, u, v, c = samples(5, n=200)
    with pytest.raises(ValueError, match="same size"):
        train(y[:-1], u, v, c, BITS)
    with pytest.raises(ValueError, match="y must be uint8"):
        train(y.astype(np.int32), u, v, c, BITS)
    with pytest.raises(ValueError, match="class 1: 3 is not a single label bit"):
        train(y, u, v, c, {1: 3})
    with pytest.raises(ValueError, match="no samples of any colour class"):
        train(y, u, v, c, {0: 0, 42: int(ORANGE)})


def test_em_recovers_two_components():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal((50, 50, 50), 3, (3000, 3)), rng.normal((150, 100, 200), 6, (1000, 3))])
    g = fit_gmm(x, 2, np.random.default_rng(1))
    order = np.argsort(g.means[:, 0])
    np.testing.assert_allclose(g.means[order], [[50, 50, 50], [150, 100, 200]], atol=1.0)
    np.testing.assert_allclose(g.weights[order], [0.75, 0.25], atol=0.02)
    np.testing.assert_allclose(np.sqrt(np.diagonal(g.covs[order[1]])), 6.3, atol=0.6)  # 6 with reg 4 added
