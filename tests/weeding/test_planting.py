"""Tests of weeding.planting: crop rows fitted to crop stems, off-row crops rejected."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.weeding.config import PlantingPriorConfig
from cropsight.weeding.planting import fit_crop_rows, planting_grid_stems


def test_two_rows_and_an_off_row_weed():
    """Two rows 0.5 m apart at 20 deg, crops every 0.3 m (5 mm jitter), one weed between."""
    rng = np.random.default_rng(3)
    d = np.array([np.sin(np.radians(20)), np.cos(np.radians(20))])
    n = np.array([d[1], -d[0]])
    along = np.arange(-2, 3) * 0.3
    rows = [along[:, None] * d + off * n for off in (0.0, 0.5)]
    stems = np.concatenate(rows + [0.25 * n[None]]) + rng.normal(0, 0.005, (11, 2))
    res = fit_crop_rows(stems, PlantingPriorConfig(enabled=True))
    assert res.count == 2
    np.testing.assert_array_equal(res.on_row, [True] * 10 + [False])
    assert res.distance_m[-1] == pytest.approx(0.25, abs=0.02)
    for direction in res.directions:
        assert abs(abs(direction @ d) - 1) < 1e-3
    assert set(res.row_of[:5]) == {res.row_of[0]} and res.row_of[-1] == -1


def test_too_few_crops_or_nan_reject_nothing():
    res = fit_crop_rows(np.array([[0.0, 0.0], [0.0, 0.3]]))
    assert res.count == 0 and res.on_row.all()
    res = fit_crop_rows(np.array([[0.0, 0.0], [0.0, 0.3], [np.nan, np.nan]]))
    assert res.count == 0 and res.on_row.all()
    assert fit_crop_rows(np.zeros((0, 2))).count == 0
    with pytest.raises(InputError, match="K, 2"):
        fit_crop_rows(np.zeros((3, 3)))


def test_beyond_row_ends_marks_the_leaves_of_the_next_plant_out_of_view():
    from cropsight.weeding.planting import beyond_row_ends

    # ground grid 1 cm; crops on the row x = 0 every 0.3 m; the last one (stem y = 0.45)
    # holds pixels out to y = 0.8: past the bisector (0.6) with the next plant (0.75)
    y = np.arange(-0.605, 0.8, 0.01)  # no pixel on the bisector
    x = np.arange(-0.1, 0.1, 0.01)
    X, Y = np.meshgrid(x, y)
    xy = np.stack([X, Y], axis=-1)
    stems = np.array([[0.0, -0.45], [0.0, -0.15], [0.0, 0.15], [0.0, 0.45], [0.3, 0.0]])
    labels = np.zeros(X.shape, np.int32)
    for i, (_, sy) in enumerate(stems[:4]):
        labels[np.abs(Y - sy) < 0.1] = i + 1
    labels[Y >= 0.45] = 4
    labels[0, 0] = 5  # a weed: never marked
    xy[1, 1] = np.nan  # a pixel without depth: never marked
    beyond = beyond_row_ends(labels, xy, stems, np.array([True] * 4 + [False]))
    want = (labels == 4) & (Y > 0.6 + 1e-6)
    assert want.sum() > 100
    np.testing.assert_array_equal(beyond, want)
    # fewer crops than a row needs: nothing
    assert not beyond_row_ends(labels, xy, stems, np.array([True, True, False, False,
                                                            False])).any()
    with pytest.raises(InputError, match="do not match"):
        beyond_row_ends(labels, xy[:, :5], stems, np.ones(5, bool))


def _row(ys, x=0.0):
    return np.column_stack([np.full(len(ys), x), np.asarray(ys, float)])


def test_planting_grid_places_an_outlier_stem_by_its_row():
    # five crops 0.3 m apart on x = 0.02; the fourth estimate sits 0.08 m along the row
    # off (its crown held a neighbour's leaves), the others are within a few mm
    rng = np.random.default_rng(3)
    true = _row(np.arange(5) * 0.3 - 0.6, 0.02)
    est = true + rng.normal(0, 0.004, true.shape)
    est[3, 1] += 0.08
    sigma = np.full(5, 0.01)
    cfg = PlantingPriorConfig(plant_spacing_m=0.3)
    out = planting_grid_stems(est, np.ones(5, bool), sigma, cfg)
    assert np.hypot(*(out[3] - true[3])) < 0.015
    # the good stems move little: the grid (jitter 0.025 m) is weaker than their 0.01 m
    assert np.all(np.hypot(*(out[[0, 1, 2, 4]] - est[[0, 1, 2, 4]]).T) < 0.006)
    # a missing plant in the row (a gap of two spacings) keeps the grid
    keep = [0, 1, 3, 4]
    out2 = planting_grid_stems(est[keep], np.ones(4, bool), sigma[keep], cfg)
    assert np.hypot(*(out2[2] - true[3])) < 0.015


def test_planting_grid_leaves_other_spacings_weeds_and_short_rows_alone():
    cfg = PlantingPriorConfig(plant_spacing_m=0.3)
    sigma = np.full(5, 0.01)
    # a row planted at 0.4 m (the config says 0.3): left as it is
    wide = _row(np.arange(5) * 0.4)
    assert np.array_equal(planting_grid_stems(wide, np.ones(5, bool), sigma, cfg), wide)
    # a row at 0.35 m: the inliers' own gap disagrees with 0.3 m
    near = _row(np.arange(5) * 0.35)
    assert np.array_equal(planting_grid_stems(near, np.ones(5, bool), sigma, cfg), near)
    # weeds never move; with fewer than min_row_crops crops there is no row
    est = _row([0.0, 0.3, 0.68, 0.9, 1.2])
    crop = np.array([True, True, False, True, True])
    out = planting_grid_stems(est, crop, sigma, cfg)
    assert np.array_equal(out[2], est[2])
    few = np.array([True, True, False, False, False])
    assert np.array_equal(planting_grid_stems(est, few, sigma, cfg), est)
    # no planting distance configured (the default): nothing changes
    assert PlantingPriorConfig().plant_spacing_m is None
    assert np.array_equal(planting_grid_stems(est, np.ones(5, bool), sigma), est)
    # a row at 0.33 m: within 3 standard errors of 0.3 m, but more than 10 % off
    off = _row(np.arange(5) * 0.33)
    assert np.array_equal(planting_grid_stems(off, np.ones(5, bool), sigma, cfg), off)


def test_planting_grid_bad_input():
    with pytest.raises(InputError, match="stems must be"):
        planting_grid_stems(np.zeros((4, 3)), np.ones(4, bool), np.full(4, 0.01))
    with pytest.raises(InputError, match="positive"):
        planting_grid_stems(np.zeros((4, 2)), np.ones(4, bool), np.zeros(4))
