"""Model selection of the followed-row fit: the curvature test (a cluster-robust t over
plant-sized blocks) and concentric circles against parabolas."""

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
    # straight rows in several fields (its ψ error up to 1.4°), plant blocks never do
    cfg = FollowConfig(min_curvature_t=8.0)
    iid_cfg = cfg.replace(curvature_cluster_m=0.0)
    curved = 0
    for seed in range(12):
        cells = _plant_cells(np.random.default_rng(seed))
        curved += fit_followed_row(cells, iid_cfg).coeffs.size > 2
        r = fit_followed_row(cells, cfg)
        assert r.ok and r.coeffs.size == 2, seed
        assert r.psi_deg == pytest.approx(4.0, abs=0.6)
        assert r.e_m == pytest.approx(0.05, abs=0.03)
    assert curved >= 4


def test_clear_arc_keeps_its_curvature_with_plant_clusters():
    # the same plants on arcs of radius 5 m: the curvature is far above the plants' scatter
    # (noise-free the fit is exact; the 3 cm plant jitter extrapolated to y = 0 moves ψ by
    # up to 1.4° and e by 2.4 cm on these seeds)
    for seed in range(4):
        cells = _plant_cells(np.random.default_rng(seed), curvature=0.2)
        r = fit_followed_row(cells)
        assert r.ok and r.coeffs.size > 2, seed
        assert r.curvature_per_m == pytest.approx(0.2, abs=0.04)
        assert r.psi_deg == pytest.approx(4.0, abs=1.8)
        assert r.e_m == pytest.approx(0.05, abs=0.035)


def _arc_cells(cx=8.0, cy=-1.0, r0=8.05, spacing=0.6):
    """Five concentric circles about (cx, cy) (m), radii r0 − 0.6k, y 0.5–4 m with 20 cm
    gaps, three cells 4 cm apart across each row."""
    y = np.arange(0.5, 4.0, 0.02)
    y = y[(np.arange(y.size) // 10) % 3 != 0]
    cells = []
    for k in range(-2, 3):
        r = r0 - k * spacing
        x = cx - np.sqrt(r * r - (y - cy) ** 2)
        for dx in (-0.04, 0.0, 0.04):
            cells.append(np.stack([x + dx, y, np.full_like(y, 0.1)], axis=1))
    return np.concatenate(cells)


def test_concentric_circles_are_fitted_as_circles():
    # O rows: the followed row (radius 8.05 m about (8, −1)) at y = 0 is at x = 8 − √(8.05²
    # − 1), heading atan(1 / √(8.05² − 1)) = 7.1°, curvature 1 / 8.05 (bending toward +x)
    cells = _arc_cells()
    root = math.sqrt(8.05 ** 2 - 1.0)
    r = fit_followed_row(cells)
    assert r.ok and r.coeffs.size == 5  # the circles, as a degree-4 polynomial
    assert r.psi_deg == pytest.approx(math.degrees(math.atan(1.0 / root)), abs=0.05)
    assert r.e_m == pytest.approx(-(8.0 - root), abs=1e-3)
    assert r.curvature_per_m == pytest.approx(1.0 / 8.05, abs=1e-3)
    y = np.linspace(0.0, 4.0, 9)
    assert np.allclose(r.centre_x_m(y), 8.0 - np.sqrt(8.05 ** 2 - (y + 1.0) ** 2), atol=1e-3)
    # the parabolas alone miss the circle's y⁴ / 8R³: ψ ≈ 3° off
    parabola = fit_followed_row(cells, FollowConfig(concentric_arcs=False))
    assert abs(parabola.psi_deg - r.psi_deg) > 1.5


def test_rows_shifted_sideways_keep_the_parabolas():
    # x = −e + 0.6k + tan ψ·y + 0.1 y²: translated, not concentric (radius 5 m): the
    # parabolas fit exactly and win; the circles alone would bend ψ by several degrees
    y = np.arange(0.5, 4.0, 0.02)
    cells = []
    for k in range(-2, 3):
        x = -0.05 + 0.6 * k + math.tan(math.radians(3.0)) * y + 0.1 * y * y
        for dx in (-0.04, 0.0, 0.04):
            cells.append(np.stack([x + dx, y, np.full_like(y, 0.1)], axis=1))
    r = fit_followed_row(np.concatenate(cells))
    assert r.ok and r.coeffs.size == 3
    assert r.psi_deg == pytest.approx(3.0, abs=0.05) and r.e_m == pytest.approx(0.05, abs=2e-3)
