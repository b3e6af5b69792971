"""Scorers against synthetic truth: exact answers, degenerate records, bad input."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cropsight.camera import Intrinsics
from cropsight.errors import InputError
from cropsight.eval.scoring import (
    greenhouse_errors,
    harvest_cell_truth,
    harvest_errors,
    harvest_grid_errors,
    harvest_ground_pose,
    harvest_true_route,
    line_angle_deg,
    match_points,
    rows_errors,
    weeding_errors,
)


def test_line_angle_and_matching_exact():
    assert line_angle_deg(np.array([[0, 0], [1, 1], [2, 2]])) == pytest.approx(45.0)
    assert math.isnan(line_angle_deg(np.zeros((1, 2))))
    ip, it, d = match_points(np.array([[0, 0], [10, 0]]), np.array([[10, 1], [0, 2]]), 3.0)
    assert sorted(zip(ip.tolist(), it.tolist(), strict=True)) == [(0, 1), (1, 0)]
    assert np.allclose(sorted(d), [1.0, 2.0])
    assert match_points(np.zeros((0, 2)), np.ones((2, 2)), 1.0)[0].size == 0


#: synthetic harvest truth: 10 cm cells, x ∈ [−5, 5], y ∈ [−2, 20] m; cut edge x = 0
#: (route angle 0), crop right of it with height 0.5 + 0.05·y m, stubble 0.1 m left of it
CELL = 0.1
MOUNT_H = 2.4


def _harvest_truth():
    x = np.round(np.arange(-5.0, 5.0 + 1e-9, CELL), 6)
    y = np.round(np.arange(-2.0, 20.0 + 1e-9, CELL), 6)
    X, Y = np.meshgrid(x, y)
    crop = X > 0
    h = np.where(crop, 0.5 + 0.05 * Y, 0.1)
    cls = np.where(crop, 2, 1)
    cls[Y > 12] = np.where(crop[Y > 12], 4, 1)  # lodged far ahead
    return {"canopy_height_m": h.tolist(), "classes": cls.tolist(), "grid_x0_m": -5.0,
            "grid_y0_m": -2.0, "grid_cell_m": CELL, "route_angle_deg": 0.0,
            "route_offset_m": 0.0, "route_image_px": [[0, 0], [0, 10]],
            "roi_x_m": [-1.5, 3.5], "roi_y_m": [2.5, 8.0]}


def _camera_at(x_m=0.0, y_m=0.0, yaw_deg=0.0):
    """True T_scene_camera of a camera at the mount height, pitched 18° down, turned yaw."""
    from cropsight.synth.render import camera_pose

    return camera_pose((x_m, y_m, MOUNT_H), 18.0, 0.0, yaw_deg)


def _roi_mean(y_shift_m=0.0):
    """Hand-computed GT: crop cells with y in look_ahead (2, 3.5) + shift, x in (0.1, 2]."""
    y = np.round(np.arange(-2.0, 20.0 + 1e-9, CELL), 6) - y_shift_m
    rows = y[(y >= 2.0 - 1e-9) & (y <= 3.5 + 1e-9)] + y_shift_m
    return float(np.mean(0.5 + 0.05 * rows))


def _harvest_record(angle_deg, offset_m, height_m):
    return {"route": {"ok": True, "ground_angle_deg": angle_deg, "ground_offset_m": offset_m},
            "height": {"ok": True, "crop_height_m": height_m}}


def test_harvest_errors_zero_at_the_truth():
    truth = _harvest_truth()
    e = harvest_errors(_harvest_record(0.0, 0.0, _roi_mean()), truth, _camera_at())
    assert e["route_angle_error_deg"] == pytest.approx(0.0, abs=1e-9)
    assert e["route_offset_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert e["crop_height_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert e["true_crop_height_m"] == pytest.approx(_roi_mean())
    # the truth's own pose (a recording folder's truth JSON) is used when none is given
    e2 = harvest_errors(_harvest_record(0.0, 0.0, 0.6), {**truth,
                                                        "T_ground_camera": _camera_at()})
    assert e2["crop_height_error_m"] == pytest.approx(abs(0.6 - _roi_mean()))


def test_harvest_errors_follow_the_vehicle_pose():
    truth = _harvest_truth()
    # 5 m further along: the ROI covers scene y 7-8.5 m, the crop is 0.25 m taller there
    moved = _camera_at(y_m=5.0)
    assert _roi_mean(5.0) == pytest.approx(_roi_mean() + 0.25)
    e = harvest_errors(_harvest_record(0.0, 0.0, _roi_mean()), truth, moved)
    assert e["crop_height_error_m"] == pytest.approx(0.25, abs=1e-9)
    e = harvest_errors(_harvest_record(0.0, 0.0, _roi_mean(5.0)), truth, moved)
    assert e["crop_height_error_m"] == pytest.approx(0.0, abs=1e-9)
    # 1 m left of the edge: the edge is 1 m right of the camera in the ground frame
    e = harvest_errors(_harvest_record(0.0, 1.0, _roi_mean()), truth, _camera_at(x_m=-1.0))
    assert e["route_offset_error_m"] == pytest.approx(0.0, abs=1e-9)
    # heading 10° toward +x: the (scene-straight) edge runs at −10° to the travel direction
    turned = _camera_at(yaw_deg=10.0)
    e = harvest_errors(_harvest_record(-10.0, 0.0, _roi_mean()), truth, turned)
    assert e["route_angle_error_deg"] == pytest.approx(0.0, abs=1e-9)
    e = harvest_errors(_harvest_record(0.0, 0.0, _roi_mean()), truth, turned)
    assert e["route_angle_error_deg"] == pytest.approx(10.0, abs=1e-9)


def test_harvest_ground_pose_and_true_route():
    T = harvest_ground_pose(_camera_at(1.0, 2.0, 30.0), (0.0, 0.0, MOUNT_H))
    assert np.allclose(T[:3, 3], [1.0, 2.0, 0.0], atol=1e-9)  # origin below the camera
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    assert np.allclose(T[:3, :3], [[c, s, 0], [-s, c, 0], [0, 0, 1]], atol=1e-9)
    angle, offset = harvest_true_route({"route_angle_deg": 5.0, "route_offset_m": 0.8},
                                       np.eye(4), (0.0, 2.0))
    assert angle == pytest.approx(5.0) and offset == pytest.approx(0.8 + np.tan(
        np.radians(5.0)) * 2.0)


def test_harvest_grid_errors_per_cell():
    truth = _harvest_truth()
    # the app's grid: 10 cm cells x ∈ [0.2, 2.2), y ∈ [2, 3.5) m in a ground frame 1 m on
    nx, ny = 20, 15
    cy = 2.0 + (np.arange(ny) + 0.5) * CELL + 1.0
    exact = np.broadcast_to((0.5 + 0.05 * cy)[:, None], (ny, nx)).copy()
    grid = SimpleNamespace(origin_xy_m=(0.2, 2.0), cell_m=CELL, mean_m=exact,
                           valid=np.ones((ny, nx), bool))
    states = np.ones((ny, nx), np.uint8)
    T = harvest_ground_pose(_camera_at(y_m=1.0), (0.0, 0.0, MOUNT_H))
    e = harvest_grid_errors(grid, states, truth, T)
    assert e["cell_height_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert e["cells_scored_count"] == nx * ny
    assert e["upright_share_error_ratio"] == 0.0 and e["lodged_share_error_ratio"] == 0.0
    # 0.1 m too tall everywhere: error and bias 0.1 m, relative error 0.1 / h_GT
    grid.mean_m = exact + 0.1
    e = harvest_grid_errors(grid, states, truth, T)
    assert e["cell_height_error_m"] == pytest.approx(0.1)
    assert e["cell_height_bias_m"] == pytest.approx(0.1)
    assert e["cell_height_relative_error_ratio"] == pytest.approx(np.mean(0.1 / exact))
    # the same grid 10 m further on lies in the lodged crop: every state share is wrong
    gt_h, gt_s = harvest_cell_truth(truth, harvest_ground_pose(_camera_at(y_m=11.0), (
        0.0, 0.0, MOUNT_H)), grid.origin_xy_m, CELL, (ny, nx))
    assert (gt_s == 3).all() and np.allclose(gt_h, exact + 0.5, atol=1e-9)
    e = harvest_grid_errors(grid, states, truth, harvest_ground_pose(_camera_at(y_m=11.0), (
        0.0, 0.0, MOUNT_H)))
    assert e["upright_share_error_ratio"] == 1.0 and e["lodged_share_error_ratio"] == 1.0
    # cells left of the cut edge (stubble) are not scored; a grid off the truth gives NaN
    left = SimpleNamespace(origin_xy_m=(-2.0, 2.0), cell_m=CELL, mean_m=exact,
                           valid=np.ones((ny, nx), bool))
    assert harvest_grid_errors(left, None, truth, T)["cells_scored_count"] == 0
    assert math.isnan(harvest_grid_errors(None, None, truth, T)["cell_height_error_m"])


def test_harvest_errors_failed_and_bad_input():
    truth = _harvest_truth()
    e = harvest_errors({"route": {"ok": False}, "height": {"ok": False}}, truth, _camera_at())
    assert math.isnan(e["route_angle_error_deg"]) and math.isnan(e["crop_height_error_m"])
    assert math.isnan(e["cell_height_error_m"]) and e["cells_scored_count"] == 0  # no grid
    with pytest.raises(InputError, match="true camera pose"):
        harvest_errors({}, truth)
    with pytest.raises(InputError, match="T_scene_camera"):
        harvest_errors({}, truth, np.eye(3))
    bad = {**truth, "classes": [[1, 2]]}
    with pytest.raises(InputError, match="equal 2-D grids"):
        harvest_errors(_harvest_record(0.0, 0.0, 0.6), bad, _camera_at())


def test_rows_sign_conversion():
    e = rows_errors({"psi_deg": -3.0, "e_m": 0.05},
                    {"navigation_angle_deg": 3.0, "lateral_offset_m": 0.05})
    assert e == {"psi_error_deg": 0.0, "e_error_m": 0.0}
    assert math.isnan(rows_errors({}, {"navigation_angle_deg": 1.0,
                                       "lateral_offset_m": 0.0})["psi_error_deg"])


def test_weeding_errors_exact_and_bad_focal():
    truth = {"stem_pixels": [[100.0, 50.0], [None, None]], "plant_radii_m": [0.1, 0.1]}
    record = {"camera_height_m": 1.0, "plants": [
        {"stem_u_px": 103.0, "stem_v_px": 54.0, "is_crop": None},
        {"stem_u_px": 300.0, "stem_v_px": 300.0, "is_crop": None}]}
    e = weeding_errors(record, truth, fx_px=500.0)
    assert e["stem_error_mm"] == pytest.approx(5.0 / 500.0 * 1000.0)  # 5 px at 2 mm/px
    assert e["crop_recall_ratio"] == 1.0 and math.isnan(e["false_detection_ratio"])
    record["plants"][1]["is_crop"] = True
    assert weeding_errors(record, truth, 500.0)["false_detection_ratio"] == 0.5
    # the crop classified as a weed: not recalled after classification, but extracted
    record["plants"][0]["is_crop"] = False
    e = weeding_errors(record, truth, 500.0)
    assert e["crop_recall_ratio"] == 0.0 and e["extraction_recall_ratio"] == 1.0
    assert e["false_detection_ratio"] == 1.0
    assert math.isnan(weeding_errors({"plants": []}, truth, 500.0)["stem_error_mm"])
    with pytest.raises(InputError, match="fx_px"):
        weeding_errors(record, truth, fx_px=0.0)


def test_greenhouse_errors_exact():
    cam = Intrinsics(500.0, 500.0, 160.0, 120.0, 320, 240)
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # camera looking straight down from z = 1 m
    T[2, 3] = 1.0
    pots = [{"x_m": 0.0, "y_m": 0.0, "top_z_m": 0.3, "height_above_rim_m": 0.2},
            {"x_m": 0.15, "y_m": 0.0, "top_z_m": 0.3, "height_above_rim_m": 0.25}]
    uv = cam.project(np.array([[0.0, 0.0, 0.7], [0.15, 0.0, 0.7]]))
    record = {"plants": [{"top_u_px": uv[1, 0], "top_v_px": uv[1, 1], "height_m": 0.26},
                         {"top_u_px": uv[0, 0], "top_v_px": uv[0, 1], "height_m": 0.2}]}
    e, est, true = greenhouse_errors(record, {"pots": pots}, cam, T)
    assert e["pots_matched_ratio"] == 1.0
    assert e["pot_height_error_m"] == pytest.approx(0.005)
    assert sorted(est.tolist()) == [0.2, 0.26] and len(true) == 2
    e, est, _ = greenhouse_errors({"plants": []}, {"pots": pots}, cam, T)
    assert e["pots_matched_ratio"] == 0.0 and est.size == 0
    # a pot whose top is outside the image is not scored; a group of touching pots is
    # scored once, by its tallest pot (one canopy, one top)
    out = {"x_m": 0.5, "y_m": 0.0, "top_z_m": 0.3, "height_above_rim_m": 0.1}
    group = [dict(p, group=1) for p in pots]
    group[0]["top_z_m"] = 0.29
    e, est, true = greenhouse_errors(record, {"pots": [*group, out]}, cam, T)
    assert e["pots_scored_count"] == 1.0 and e["pots_matched_ratio"] == 1.0
    assert true.tolist() == [0.25] and est.tolist() == [0.26]
