"""The curvature test of the followed-row fit: a cluster-robust t over plant-sized blocks."""

import math

import numpy as np
import pytest

import cropsight.rows.follow as follow
from cropsight.rows import FollowConfig, fit_followed_row


def _plant_cells(rng, psi_deg=4.0, e_m=0.05, curvature=0.0, jitter_m=0.03):
    """Five rows of plants every 0.25 m (y 0.6–3.85 m), each a 17 × 5 block of 2 cm cells
    (±8 cm along y, ±4 cm across) moved sideways by one random offset per plant (N(0,
    ``jitter_m``)): cells of one plant share its position error."""
    yy, xx = np.meshgrid(np.arange(-0.08, 0.081, 0.02), np.arange(-0.04, 0.041, 0.02),
                         indexing="ij")
    cells = []
    for k in range(-2, 3):
        for yp in np.arange(0.6, 4.0, 0.25):
            y = yp + yy.ravel()
            x = (-e_m + 0.6 * k + math.tan(math.radians(psi_deg)) * y + 0.5 * curvature * y * y
                 + rng.normal(0.0, jitter_m) + xx.ravel())
            cells.append(np.stack([x, y, np.full_like(y, 0.1)], axis=1))
    return np.concatenate(cells)


def test_cluster_robust_t_known_answer():
    # intercept-only model: the CR1 variance of a (weighted) mean is
    # Σ_g (Σ_{i∈g} r_i / N)² · G / (G − 1), with (N − 1) / (N − p) = 1 for p = 1
    rng = np.random.default_rng(0)
    clusters = np.repeat(np.arange(6), 4)
    x = 0.3 + rng.normal(0.0, 1.0, 6)[clusters] + rng.normal(0.0, 0.1, clusters.size)
    A = np.ones((x.size, 1))
    coef = np.array([x.mean()])
    sw = np.ones_like(x)
    r = x - coef[0]
    sums = np.bincount(clusters, weights=r / x.size)
    expected = abs(coef[0]) / math.sqrt(np.sum(sums ** 2) * 6 / 5)
    assert follow._curvature_t(A, x, coef, sw, 0, clusters) == pytest.approx(expected)
    # without clusters: the i.i.d. standard error σ / √N
    iid = abs(coef[0]) / (x.std(ddof=1) / math.sqrt(x.size))
    assert follow._curvature_t(A, x, coef, sw, 0) == pytest.approx(iid)
    # 24 cells of 6 independent plants are 6 samples, not 24: about half the i.i.d. |t|
    assert follow._curvature_t(A, x, coef, sw, 0, clusters) < 0.7 * iid


def test_straight_plants_are_a_line_with_plant_clusters():
    # one position error per plant: the i.i.d. |t| of the y² term is 2–3× the
    # cluster-robust one, so with a threshold of 8 i.i.d. cells keep a quadratic on
    # straight rows in several fields (its ψ error up to 1.3°), plant blocks never do
    cfg = FollowConfig(min_curvature_t=8.0)
    iid_cfg = cfg.replace(curvature_cluster_m=0.0)
    quadratics = 0
    for seed in range(12):
        cells = _plant_cells(np.random.default_rng(seed))
        quadratics += fit_followed_row(cells, iid_cfg).coeffs.size == 3
        r = fit_followed_row(cells, cfg)
        assert r.ok and r.coeffs.size == 2, seed
        assert r.psi_deg == pytest.approx(4.0, abs=0.6)
        assert r.e_m == pytest.approx(0.05, abs=0.03)
    assert quadratics >= 4


def test_clear_arc_keeps_its_curvature_with_plant_clusters():
    # the same plants on arcs of radius 5 m: the curvature is far above the plants' scatter
    # (noise-free the fit is exact; the 3 cm plant jitter extrapolated to y = 0 moves ψ by
    # up to 1.4° and e by 2.4 cm on these seeds)
    for seed in range(4):
        cells = _plant_cells(np.random.default_rng(seed), curvature=0.2)
        r = fit_followed_row(cells)
        assert r.ok and r.coeffs.size == 3, seed
        assert r.curvature_per_m == pytest.approx(0.2, abs=0.04)
        assert r.psi_deg == pytest.approx(4.0, abs=1.8)
        assert r.e_m == pytest.approx(0.05, abs=0.035)
