"""Start-up without history: the followed row is the one the robot straddles, a gap in it
does not hand the choice to a neighbour, and the tracker does not hold an estimate that
nothing supports against the frames after it (issue 6, S-path field seed 2001)."""

import math

import numpy as np
import pytest

from cropsight.rows import FollowConfig, RowTracker, TrackingConfig, fit_followed_row
from cropsight.rows.tracking import TrackStatus

#: the closed loop's mount: the robot centre 0.535 m behind the camera foot; the camera
#: sees the ground from ~0.43 m ahead of its foot
Y_REF = -0.535
VIEW_NEAR = 0.43


def _row_cells(x_m, y_plants, radius=0.08, height=0.15):
    """Cells (2 cm grid) of round plants of ``radius`` centred at (x_m, y) for y in
    ``y_plants``, weight ``height``; only the ground the camera sees (y ≥ VIEW_NEAR)."""
    g = np.arange(-radius, radius + 1e-9, 0.02)
    dx, dy = (a.ravel() for a in np.meshgrid(g, g))
    disc = np.hypot(dx, dy) <= radius
    cells = [np.column_stack([x_m + dx[disc], y + dy[disc], np.full(disc.sum(), height)])
             for y in y_plants]
    c = np.concatenate(cells)
    return c[c[:, 1] >= VIEW_NEAR]


def _field(followed_plants, e_m=0.05, spacing=0.75, followed_height=0.15, extra=()):
    """Three straight rows (x = −e + k·spacing at the robot); plants every 0.25 m, the
    followed row's at ``followed_plants``; ``extra``: more cell arrays."""
    full = np.arange(0.45, 4.0, 0.25)
    return np.concatenate([
        _row_cells(-e_m - spacing, full), _row_cells(-e_m + spacing, full),
        _row_cells(-e_m, followed_plants, height=followed_height), *extra])


def test_a_gap_in_the_followed_row_near_the_view_does_not_pick_a_neighbour():
    # the followed row has a small plant where the view starts, then three plants missing
    # (0.7–1.2 m): the window of the row search measured from the robot centre held 0.5 m
    # of view, where the neighbours had three plants each and the followed row the small
    # one, and the nearer neighbour became the followed row
    plants = np.arange(0.45, 4.0, 0.25)
    small = _row_cells(-0.05, [0.5], radius=0.04)
    cells = _field(plants[plants > 1.2], extra=[small])
    r = fit_followed_row(cells, x_ref_m=0.0, y_ref_m=Y_REF)
    assert r.ok, r.reason
    assert r.e_m == pytest.approx(0.05, abs=0.03)
    assert r.psi_deg == pytest.approx(0.0, abs=2.0)
    # the old window (from the robot reference point) with the old peak rule loses it;
    # the window from the view alone keeps it
    old = fit_followed_row(cells, FollowConfig(initial_window_from_view=False,
                                               followed_peak_ratio=0.3),
                           x_ref_m=0.0, y_ref_m=Y_REF)
    assert not old.ok or abs(old.e_m - 0.05) > 0.3
    window = fit_followed_row(cells, FollowConfig(followed_peak_ratio=0.3), x_ref_m=0.0,
                              y_ref_m=Y_REF)
    assert window.e_m == pytest.approx(0.05, abs=0.03)


def test_a_weak_followed_row_still_wins_over_a_strong_neighbour():
    # the followed row's plants are small and sparse (a gap, young plants): its histogram
    # peak is well below peak_ratio of its neighbours', but the robot straddles it
    plants = np.array([0.5, 1.0, 1.5, 2.5])
    cells = _field(plants, followed_height=0.06)
    r = fit_followed_row(cells, x_ref_m=0.0, y_ref_m=Y_REF)
    assert r.ok, r.reason
    assert r.e_m == pytest.approx(0.05, abs=0.05)
    old = fit_followed_row(cells, FollowConfig(followed_peak_ratio=0.3), x_ref_m=0.0,
                           y_ref_m=Y_REF)
    assert not old.ok or abs(old.e_m - 0.05) > 0.3
    # the neighbours still need peak_ratio: a weed-like speck between the rows is no row
    speck = np.array([[0.40, 1.0, 0.04], [0.40, 1.02, 0.04]])
    with_speck = fit_followed_row(np.concatenate([cells, speck]), x_ref_m=0.0, y_ref_m=Y_REF)
    assert with_speck.e_m == pytest.approx(r.e_m, abs=0.01)


def test_a_first_goal_without_support_is_outvoted_by_the_frames_after_it():
    cfg = TrackingConfig(max_jump_goal_m=0.08, hold_frames=5)
    tr = RowTracker(cfg)
    assert tr.update_goal(-0.5) == pytest.approx(-0.5)  # frame 0: a wrong row
    assert tr.update_goal(0.10) == pytest.approx(-0.5)  # one frame against one: held
    # two consistent frames against one: the new goal (it was held for 5 frames)
    assert tr.update_goal(0.12) == pytest.approx(0.12)
    assert tr.update_goal(0.13) == pytest.approx(0.13)
    # an established goal still holds over scattered outliers, up to hold_frames
    tr = RowTracker(cfg)
    for g in (0.0, 0.01, 0.0, 0.01, 0.0, 0.01):
        tr.update_goal(g)
    for g in (0.3, 0.31, 0.3, 0.31, 0.3):
        assert tr.update_goal(g) == pytest.approx(0.01)
    assert tr.update_goal(0.3) == pytest.approx(0.3)  # past hold_frames: taken


def test_a_first_row_estimate_without_support_is_outvoted():
    tr = RowTracker(TrackingConfig(smoothing=1.0, hold_frames=5))
    assert tr.update(-25.0, -0.9).status == TrackStatus.TRACKING  # frame 0: wrong row
    held = tr.update(1.0, 0.05)
    assert held.outlier and held.status == TrackStatus.HELD
    out = tr.update(1.5, 0.06)  # agrees with the last outlier: two against one
    assert out.status == TrackStatus.TRACKING and out.e_m == pytest.approx(0.06)
    # outliers that disagree with one another do not outvote a track
    tr = RowTracker(TrackingConfig(smoothing=1.0, hold_frames=5))
    tr.update(0.0, 0.0)
    assert tr.update(0.0, 0.5).status == TrackStatus.HELD
    assert tr.update(0.0, -0.5).status == TrackStatus.HELD
    assert tr.update(0.0, 0.01).e_m == pytest.approx(0.01)
    assert math.isfinite(tr.e_m)
