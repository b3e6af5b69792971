"""The whole rows step on exact synthetic RGB-D and stereo frames."""

import dataclasses
import json

import numpy as np
import pytest

from cropsight.camera import Frame, StereoRig
from cropsight.errors import InputError
from cropsight.rows import RowsConfig, RowsState, process

CASES = [(0.0, 0.0), (0.05, 0.0), (0.0, 5.0), (-0.08, -4.0), (0.1, 8.0), (-0.12, 3.0)]


def test_open_loop_psi_and_e_on_fixed_frames(rows_frame):
    psi_err, e_err = [], []
    for e, psi in CASES:
        r = process(rows_frame(e_m=e, psi_deg=psi))
        assert r.ok, r.reason
        assert r.ground_source == "soil_fit"
        psi_err.append(abs(r.psi_deg - psi))
        e_err.append(abs(r.e_m - e))
        assert r.canopy_height_m == pytest.approx(0.12, abs=0.01)
    # issue targets: ψ error mean ≤ 1.5°, e error mean ≤ 2 cm (measured 0.98°, 1.0 cm)
    assert np.mean(psi_err) < 1.5
    assert np.mean(e_err) < 0.02


def test_result_schema_overlays_and_steering(rows_frame):
    frame = rows_frame(e_m=0.1, psi_deg=0.0)
    plain = process(frame)
    assert plain.overlays == {}
    d = plain.to_dict()
    json.dumps(d)
    assert "overlays" not in d and d["instruction"] in {
        "straight", "turn_left", "turn_left_then_straight", "turn_right",
        "turn_right_then_straight"}
    assert plain.steering_deg > 0  # right of the row → steer left
    with_debug = process(frame, overlays=True)
    assert {"elevation", "edges", "confidence", "overlay"} <= set(with_debug.overlays)
    assert with_debug.overlays["overlay"].shape == frame.color.shape


def test_degenerate_frames_give_reasons_not_exceptions(rows_frame):
    soil = process(rows_frame(crop=False))
    assert not soil.ok and "no vegetation" in soil.reason
    green = rows_frame()
    all_green = Frame(t_s=0.0, camera=green.camera,
                      color=np.full_like(green.color, (40, 170, 40)), depth=green.depth)
    r = process(all_green)
    assert not r.ok and "vegetation" in r.reason
    headland = process(rows_frame(rows_from_y_m=1.5))  # the rows start 1.5 m ahead
    assert not headland.ok and "headland" in headland.reason
    no_depth = Frame(t_s=0.0, camera=green.camera, color=green.color,
                     depth=np.full_like(green.depth, np.nan))
    r = process(no_depth)
    assert not r.ok and r.reason


def test_end_of_row_reported_after_tracked_rows(rows_frame):
    cfg = RowsConfig()
    state = RowsState.for_config(cfg)
    for i in range(3):
        assert process(rows_frame(t_s=i), state, cfg).ok
    statuses = [process(rows_frame(t_s=3 + i, crop=False), state, cfg).track_status
                for i in range(cfg.tracking.end_of_row_frames)]
    assert statuses[0] == "held" and statuses[-1] == "end_of_row"


def test_end_of_row_clears_the_cell_history(rows_frame):
    # frames with an odometry pose fill the cell history; the headland (end of row) empties
    # it, so the next row does not start from this row's plants
    cfg = RowsConfig()
    state = RowsState.for_config(cfg)
    for i in range(3):
        frame = dataclasses.replace(rows_frame(t_s=i), pose=np.eye(4))
        assert process(frame, state, cfg).ok
    assert len(state.cell_history.frames) == 3
    held = process(dataclasses.replace(rows_frame(t_s=3, crop=False), pose=np.eye(4)), state, cfg)
    assert held.track_status == "held" and len(state.cell_history.frames) == 3
    for i in range(1, cfg.tracking.end_of_row_frames):
        last = process(rows_frame(t_s=3 + i, crop=False), state, cfg)
    assert last.track_status == "end_of_row" and state.cell_history.frames == []


def test_stereo_frame_with_given_disparity(rows_scene):
    color, depth, intr, T, _ = rows_scene(e_m=0.06, psi_deg=2.0)
    rig = StereoRig.ideal(intr, 0.12)
    disparity = (intr.fx * 0.12 / depth).astype(np.float32)
    frame = Frame(t_s=0.0, camera=rig, left=color, right=color)
    r = process(frame, disparity=disparity)
    assert r.ok, r.reason
    # measured: e 0.070 m, ψ 3.15° (no IMU attitude: the forward axis is from the mount)
    assert r.e_m == pytest.approx(0.06, abs=0.015) and r.psi_deg == pytest.approx(2.0, abs=1.5)
    with pytest.raises(InputError, match="disparity"):
        process(frame, disparity=disparity[:10])


def test_bad_input_raises(rows_frame):
    with pytest.raises(InputError, match="Frame"):
        process("not a frame")
    with pytest.raises(InputError, match="RowsConfig"):
        process(rows_frame(), config={"a": 1})
    colour_only = Frame(t_s=0.0, camera=rows_frame().camera, color=rows_frame().color)
    with pytest.raises(InputError, match="depth"):
        process(colour_only)
