"""The whole harvest step on small rendered scenes: accuracy with GT disparity, degenerates."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.camera import Frame
from cropsight.errors import InputError
from cropsight.harvest import HarvestConfig, HarvestState, process
from cropsight.harvest.default_model import default_model
from cropsight.harvest.truth import truth_on_grid, truth_shares
from cropsight.synth import HarvestSceneConfig, render_harvest

# 480×270 renders with GT disparity; tolerances looser than the 960×540 benchmark targets
ANGLE_TOL_DEG, OFFSET_TOL_M, HEIGHT_TOL_M, SHARE_TOL = 1.5, 0.1, 0.04, 0.05
SCENE = dict(width_px=480, height_px=270, lodged_patches=2, inclined_patches=1,
             route_angle_deg=4.0, route_offset_m=0.6)


@pytest.fixture(scope="module")
def model():
    return default_model()


@pytest.fixture(scope="module")
def sample():
    return render_harvest(HarvestSceneConfig(**SCENE), seed=31)


def _disparity(sample):
    return np.asarray(sample.render.disparity, np.float32).copy()


def test_route_height_lodging_on_a_rendered_scene(model, sample):
    cfg = HarvestConfig()
    state = HarvestState(cfg, model)
    res = process(sample.render.to_frame(0.0), state, cfg, disparity=_disparity(sample),
                  overlays=True)
    assert res.ok, res.reason
    t = sample.truth
    x_true = t.route_offset_m + np.tan(np.radians(t.route_angle_deg)) * cfg.route.reference_y_m
    assert abs(res.route["ground_angle_deg"] - t.route_angle_deg) < ANGLE_TOL_DEG
    assert abs(res.route["ground_offset_m"] - x_true) < OFFSET_TOL_M
    grid = res.grid
    gt_h, gt_s = truth_on_grid(sample, grid.origin_xy_m, grid.cell_m, grid.shape)
    err = np.abs(grid.mean_m - gt_h)[grid.valid]
    assert err.size > 20 and np.mean(err) < HEIGHT_TOL_M
    keys = ("upright_ratio", "inclined_ratio", "lodged_ratio")
    assert sum(res.lodging[k] for k in keys) == pytest.approx(1.0)
    # seed 31's ROI is about half upright, half inclined: the on-line H must split it
    truth = truth_shares(gt_s, grid.valid & (gt_s > 0))
    assert 0.3 < truth["inclined_ratio"] < 0.7
    for k in keys:
        assert abs(res.lodging[k] - truth[k]) < SHARE_TOL, k
    assert res.lodging["height_source"] == "estimated"
    assert res.setpoint["ok"] and res.setpoint["height_m"] >= cfg.setpoint.floor_m
    d = res.to_dict()  # unit-suffixed keys are enforced here
    assert "overlays" not in d and "grid" not in d and d["timings"]["total_s"] > 0
    assert set(res.overlays) == {"segmentation", "roi_cells"}
    assert res.overlays["segmentation"].shape == sample.render.left.image.shape


def test_configured_height_and_field_map(model, sample):
    cfg = HarvestConfig.from_dict({"lodging": {"upright_height_m": 1.05}})
    state = HarvestState(cfg, model)
    frame = sample.render.to_frame(0.0)
    pose = np.eye(4)
    frame = Frame(t_s=0.0, camera=frame.camera, left=frame.left, right=frame.right,
                  attitude=frame.attitude, pose=pose)
    res = process(frame, state, cfg, disparity=_disparity(sample))
    assert res.lodging["height_source"] == "configured"
    assert state.field_map.frames_count == 1 and np.isfinite(state.field_map.mean_height_m()).any()


def test_degenerate_frames_are_not_ok(model, sample):
    cfg = HarvestConfig()
    f = sample.render.to_frame(0.0)
    dust = np.full_like(f.left, 180)
    res = process(Frame(0.0, f.camera, left=dust, right=dust, attitude=f.attitude),
                  HarvestState(cfg, model), cfg)
    assert not res.ok and "cut edge" in res.reason
    no_depth = np.full(f.left.shape[:2], np.nan, np.float32)
    res = process(f, HarvestState(cfg, model), cfg, disparity=no_depth)
    assert not res.ok and "depth" in res.reason
    stubble = render_harvest(HarvestSceneConfig(**{**SCENE, "route_offset_m": 9.0}), seed=32)
    res = process(stubble.render.to_frame(0.0), HarvestState(cfg, model), cfg,
                  disparity=_disparity(stubble))
    assert not res.ok and "stubble" in res.reason


def test_bad_frames_raise(model, sample):
    f = sample.render.to_frame(0.0)
    grey = f.left[..., 0].copy()
    with pytest.raises(InputError, match="colour"):
        process(Frame(0.0, f.camera, left=grey, right=grey), HarvestState(model=model))
    with pytest.raises(InputError, match="Frame"):
        process(f.left, HarvestState(model=model))


def test_cold_start_on_a_mostly_inclined_view(model):
    """First frame, H estimated on-line: seed 42's ROI is ~87 % inclined (three large
    inclined patches), yet the few upright cells in view must set H and the shares."""
    scene = HarvestSceneConfig(width_px=480, height_px=270, lodged_patches=0,
                               inclined_patches=3, patch_radius_m=(1.8, 2.5),
                               route_angle_deg=2.0, route_offset_m=0.6)
    s = render_harvest(scene, seed=42)
    cfg = HarvestConfig()
    res = process(s.render.to_frame(0.0), HarvestState(cfg, model), cfg,
                  disparity=_disparity(s))
    assert res.ok and res.lodging["ok"], res.reason
    grid = res.grid
    _, gt_s = truth_on_grid(s, grid.origin_xy_m, grid.cell_m, grid.shape)
    truth = truth_shares(gt_s, grid.valid & (gt_s > 0))
    assert truth["inclined_ratio"] > 0.8
    for k in ("upright_ratio", "inclined_ratio", "lodged_ratio"):
        assert abs(res.lodging[k] - truth[k]) < SHARE_TOL, k
    assert abs(res.lodging["upright_height_m"] - s.truth.canopy_height_drawn_m) < 0.1
    assert res.height["ground_slope_y_ratio"] == pytest.approx(res.grid.ground_slope_xy_ratio[1])
