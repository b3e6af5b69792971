"""Tests of pipeline.off_row_crowns_join: crowns off the planting row join an on-row crown."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.weeding.config import PlantingPriorConfig
from cropsight.weeding.pipeline import off_row_crowns_join


def _scene():
    """Six crowns, four on the row x = 0 (y = -0.45 … 0.45 m); crown 5 a bulge 0.12 m off
    the row touching crown 3 (same component), crown 6 off the row alone; plant 7 is no
    crown. Labels are 1 px blocks, the components say who touches whom."""
    stems = np.array([[0.0, -0.45], [0.01, -0.15], [-0.01, 0.15], [0.0, 0.45],
                      [0.12, 0.18], [0.15, -0.40], [0.3, 0.0]])
    stems = np.concatenate([stems, np.zeros((7, 1))], axis=1)
    labels = np.arange(1, 8, dtype=np.int32).reshape(1, 7).repeat(3, axis=0)
    components = np.array([1, 2, 3, 4, 3, 5, 6], np.int32).reshape(1, 7).repeat(3, axis=0)
    return labels, components, stems


def test_off_row_crown_joins_the_on_row_crown_it_touches():
    labels, components, stems = _scene()
    owner = off_row_crowns_join(labels, components, 6, stems, PlantingPriorConfig())
    np.testing.assert_array_equal(owner, [0, 1, 2, 3, 2, 5, 6])
    # on another component (not touching), the off-row crown stays: a weed for the prior
    components[:, 4] = 7
    owner = off_row_crowns_join(labels, components, 6, stems, PlantingPriorConfig())
    np.testing.assert_array_equal(owner, np.arange(7))


def test_no_rows_no_join_and_bad_input():
    labels, components, stems = _scene()
    # two crowns: below min_row_crops, no row, nothing joins
    np.testing.assert_array_equal(
        off_row_crowns_join(labels, components, 2, stems, PlantingPriorConfig()), np.arange(7))
    with pytest.raises(InputError, match="match"):
        off_row_crowns_join(labels[:2], components, 6, stems, PlantingPriorConfig())
    with pytest.raises(InputError, match="n_crowns"):
        off_row_crowns_join(labels, components, 8, stems, PlantingPriorConfig())
