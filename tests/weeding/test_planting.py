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
