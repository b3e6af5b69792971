"""Floors of the closed-loop steering error: oracles on exact and jittered plant rows."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.eval.closedloop import ClosedLoopConfig, simulate_rows
from cropsight.eval.steering_floor import (
    FLOOR_ESTIMATORS,
    field_plants,
    plant_rows,
    replay_floors,
)

SHORT = dict(steps=12, width_px=160, height_px=120)


@pytest.fixture(scope="module", params=["s", "o"])
def short_run(request):
    return simulate_rows(ClosedLoopConfig(path=request.param, seed=3, **SHORT))


def _on_line_plants(run, spacing_m: float = 0.25) -> np.ndarray:
    sc = run.config.scene_config()
    pts = []
    for k in range(sc.rows):
        s = np.arange(0.0 if sc.path == "o" else -0.5, sc.row_length_m(k), spacing_m)
        pts.append(np.stack(sc.row_point(k, s), axis=1))
    return np.concatenate(pts)


def _error(floors, name):
    return float(np.nanmean(np.abs(floors[name] - floors["reference"])))


def test_oracles_are_exact_on_plants_on_their_rows(short_run):
    plants = _on_line_plants(short_run)
    floors = replay_floors(short_run, plants)
    assert set(FLOOR_ESTIMATORS) <= set(floors)
    # the generator's own family fitted to plants on the centre lines is the true path
    assert _error(floors, "family_oracle") < 0.05
    assert _error(floors, "offset_oracle") < 0.05
    assert _error(floors, "family_oracle_seen") < 0.05
    # the stage's own estimator on noise-free plants: its model error only (measured
    # S 0.20°, O 0.02° on these 12 steps)
    assert _error(floors, "stage_on_plants") < 0.3
    # (the first frame of an O run: too few plants ahead of the view's edge yet)
    assert np.isfinite(floors["stage_on_plants"][1:]).all()


def test_floors_on_the_jittered_field(short_run):
    floors = replay_floors(short_run)
    exact = replay_floors(short_run, _on_line_plants(short_run))
    # plants 3 cm off their rows leave even the oracles off the true path (measured on
    # these 12 steps: family S 0.67° / O 1.28°, offset 0.32° / 0.21°, family on the seen
    # plants 0.24° / 2.11°; 1 cm of lateral goal error is 1.2° of σ at the 1 m look-ahead)
    for name in ("family_oracle", "offset_oracle", "family_oracle_seen"):
        assert 5 * _error(exact, name) < _error(floors, name) < 3.0
    assert np.array_equal(floors["stage"], [s["steering_deg"] for s in short_run.series])
    # the camera has not yet seen every plant of the window (those behind its first view,
    # those outside its field of view), so the seen-plant references differ
    assert not np.allclose(floors["stage_on_seen_plants"], floors["stage_on_plants"],
                           equal_nan=True)


def test_plant_rows_match_the_generator(short_run):
    plants = field_plants(short_run)
    k = plant_rows(short_run, plants)
    sc = short_run.config.scene_config()
    half = (sc.rows - 1) // 2
    assert set(np.unique(k)) == set(range(-half, half + 1))
    # plants on exact centre lines land on their own rows
    on_line = _on_line_plants(short_run)
    rows = plant_rows(short_run, on_line)
    per_row = [np.count_nonzero(rows == r) for r in range(-half, half + 1)]
    assert sum(per_row) == len(on_line) and min(per_row) > 10


def test_bad_input():
    with pytest.raises(InputError, match="ClosedLoopRun"):
        replay_floors("run")
    run = simulate_rows(ClosedLoopConfig(path="straight", seed=1, steps=2, width_px=64,
                                         height_px=48))
    with pytest.raises(InputError, match="no steps"):
        replay_floors(dataclasses.replace(run, series=[]))
    with pytest.raises(InputError, match="cell_blob"):
        replay_floors(run, cell_blob=0)
