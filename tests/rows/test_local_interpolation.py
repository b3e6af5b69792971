"""The local re-fit around the pure-pursuit goal is a quartic once the cell history's cells
reach the robot (follow.local_interpolation_degree): a quadratic with Gaussian weights of
σ 1 m is biased at its centre by the row's y⁴ term (issue 6, 002_'s S rows)."""

import numpy as np
import pytest

from cropsight.rows.config import FollowConfig
from cropsight.rows.follow import fit_followed_row

AMPLITUDE_M, WAVELENGTH_M, CELL_M = 0.5, 8.0, 0.02  # bench_closedloop's S rows
PHASES_M = np.linspace(0.0, WAVELENGTH_M, 9)[:-1]


def _s_row(phase_m: float, y_min_m: float) -> np.ndarray:
    """Noise-free cells of one S row through the robot (x = 0 at y = 0), y_min..4.5 m."""
    y = np.arange(y_min_m, 4.5, CELL_M)
    x = AMPLITUDE_M * (np.sin(2 * np.pi * (y + phase_m) / WAVELENGTH_M)
                       - np.sin(2 * np.pi * phase_m / WAVELENGTH_M))
    return np.unique(np.c_[(np.floor(x / CELL_M) + 0.5) * CELL_M, y, np.full(y.size, 0.2)],
                     axis=0)


def _true_goal_x(phase_m: float, lookahead_m: float = 1.0) -> float:
    y = np.linspace(0.0, lookahead_m, 20001)
    x = AMPLITUDE_M * (np.sin(2 * np.pi * (y + phase_m) / WAVELENGTH_M)
                       - np.sin(2 * np.pi * phase_m / WAVELENGTH_M))
    return float(x[np.argmax(np.hypot(x, y) >= lookahead_m)])


def _goal_errors_cm(config: FollowConfig, y_min_m: float) -> tuple[np.ndarray, set]:
    errors, degrees = [], set()
    for phase in PHASES_M:
        row = fit_followed_row(_s_row(phase, y_min_m), config)
        assert row.ok, row.reason
        degrees.add(row.local_degree())
        gx, _ = row.goal_point_m(1.0, 0.0, 1.0)
        errors.append(100 * (gx - _true_goal_x(phase)))
    return np.abs(np.array(errors)), degrees


def test_quartic_goal_where_the_history_reaches_the_robot():
    # cells from 1 m behind the robot (the history): the quadratic's goal is up to ~1 cm
    # off the noise-free row (measured 0.96), the quartic's ≤ 0.2 cm
    quad, d2 = _goal_errors_cm(FollowConfig(local_interpolation_degree=2), -1.0)
    quart, d4 = _goal_errors_cm(FollowConfig(), -1.0)
    assert d2 == {2} and d4 == {4}
    assert quad.max() > 0.6
    assert quart.max() < 0.3
    assert quart.mean() < 0.5 * quad.mean()


def test_quadratic_goal_without_history():
    # the view alone (nearest cells 0.8 m ahead of the robot): the goal is extrapolated,
    # the re-fit stays a quadratic and gives the same goal as with degree 2
    errors, degrees = _goal_errors_cm(FollowConfig(), 0.8)
    same, _ = _goal_errors_cm(FollowConfig(local_interpolation_degree=2), 0.8)
    assert degrees == {2}
    np.testing.assert_array_equal(errors, same)


def test_interpolation_degree_is_validated():
    with pytest.raises(ValueError):
        FollowConfig(local_interpolation_degree=5)
