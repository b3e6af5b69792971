"""Tests of weeding.planting: crop rows fitted to crop stems, off-row crops rejected."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.weeding.config import PlantingPriorConfig
from cropsight.weeding.planting import fit_crop_rows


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
