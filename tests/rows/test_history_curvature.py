"""The cell history on the demo's rows recording (straight rows, seed 7, a vehicle driving
with attitude jitter; here 320x240): carried cells must not turn straight rows into a
curve (issue 6: with history, frames 2-3 gave ψ −7.3° / −14.5°, true −2.9°)."""

import importlib

import numpy as np
import pytest

from cropsight.rows import RowsConfig, RowsState, process
from cropsight.rows.follow import GroundCellHistory, _planar
from cropsight.synth.export import synth_frames
from cropsight.synth.rows import RowsSceneConfig

DEMO_SEED = 7


@pytest.fixture(scope="module")
def recording():
    cfg = RowsSceneConfig(width_px=320, height_px=240)
    return cfg, list(synth_frames("rows", frames=4, seed=DEMO_SEED, config=cfg))


def _psi_errors(items, **follow):
    rc = RowsConfig()
    rc = rc.replace(follow=rc.follow.replace(**follow))
    state = RowsState.for_config(rc)
    errors = []
    for item in items:
        r = process(item.frame, state, rc, disparity=item.disparity.astype(np.float32))
        assert r.ok, r.reason
        errors.append(r.psi_deg + float(item.truth["navigation_angle_deg"]))
    return np.array(errors)


def test_history_keeps_straight_rows_straight(recording):
    _, items = recording
    # the old window (from the reference point) with the curve kept on its own evidence:
    # frame 3 fits the straight rows as a curve, ψ 12° off
    old = _psi_errors(items, initial_window_from_view=False, curve_against_lines=False)
    assert np.abs(old).max() > 5.0
    # judged on every cell of the window against the rows as lines, the curve goes
    assert np.abs(_psi_errors(items, initial_window_from_view=False)).max() < 2.0
    assert np.abs(_psi_errors(items)).max() < 2.0


def test_carried_cells_agree_with_an_exact_carry(recording):
    # the carry by the poses (planar heading, camera foot above the vehicle point) against
    # the true chain T_world_vehicle · T_vehicle_camera · T_camera_ground of each frame:
    # the straight-row failure above is not a drift of the carried cells
    cfg, items = recording
    rc = RowsConfig()
    T_vc = cfg.T_ground_camera()
    seen = []
    proc = importlib.import_module("cropsight.rows.process")
    original = proc.crop_ground_cells

    def capture(points, crop, T, config=None):
        cells = original(points, crop, T, config)
        seen.append((cells, T))
        return cells

    proc.crop_ground_cells = capture
    try:
        state = RowsState.for_config(rc)
        for item in items:
            process(item.frame, state, rc, disparity=item.disparity.astype(np.float32))
    finally:
        proc.crop_ground_cells = original
    (c0, T0), (_, T2) = seen[0], seen[2]
    hist = GroundCellHistory(rc.follow)
    hist.merge(c0, items[0].frame.pose, camera_height_m=float(T0[2, 3]))
    R, _ = _planar(items[2].frame.pose)
    t = (items[2].frame.pose @ np.array([0.0, 0.0, T2[2, 3], 1.0]))[:2]
    carried = (hist.frames[0][:, :2] - t) @ R
    T_wg0 = items[0].frame.pose @ T_vc @ np.linalg.inv(T0)
    T_g2w = np.linalg.inv(items[2].frame.pose @ T_vc @ np.linalg.inv(T2))
    world = c0[:, :2] @ T_wg0[:2, :2].T + T_wg0[:2, 3]
    exact = world @ T_g2w[:2, :2].T + T_g2w[:2, 3]
    assert np.abs(carried - exact).max() < 0.01
