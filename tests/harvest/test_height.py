"""Crop height grid on exact synthetic depth (a flat canopy at a known height) and degenerates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cropsight.camera.attitude import camera_pose
from cropsight.camera.intrinsics import Intrinsics
from cropsight.errors import InputError
from cropsight.harvest.config import HeightConfig, MountConfig
from cropsight.harvest.height import (
    RouteStrip,
    TerrainSlope,
    crop_height_grid,
    ground_transform,
    terrain_slope,
    track_terrain_slope,
)

CAM = Intrinsics.from_fov(320, 180, vfov_deg=70.0)
T = camera_pose(2.4, 18.0)


def plane_depth(height_m: float, slope_x: float = 0.0, slope_y: float = 0.0) -> np.ndarray:
    """z-depth (H, W) of the plane z = height_m + slope_x·x + slope_y·y seen by CAM at T."""
    rays = CAM.ray_grid().astype(np.float64)
    d = rays @ T[:3, :3].T
    o = T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (height_m + slope_x * o[0] + slope_y * o[1] - o[2]) / (
            d[..., 2] - slope_x * d[..., 0] - slope_y * d[..., 1])
    return np.where(s > 0, s, np.nan).astype(np.float32)  # z-depth = s (ray z = 1)


def test_flat_canopy_height_is_exact():
    strip = RouteStrip(x_at_y0_m=-0.5, angle_deg=0.0, side=1)
    grid = crop_height_grid(plane_depth(0.9), CAM, T, strip, None, HeightConfig(),
                            fx_baseline_m=CAM.fx * 0.12)
    assert grid.ok, grid.reason
    assert grid.crop_height_m == pytest.approx(0.9, abs=1e-4)
    assert np.nanmax(np.abs(grid.mean_m - 0.9)) < 1e-4
    assert np.all(grid.uncertainty_m[grid.valid] > 0)
    assert 0 < grid.confidence_ratio <= grid.covered_ratio <= 1
    cx, cy = grid.cell_centres()
    across = strip.across_m(*np.meshgrid(cx, cy))
    assert np.all((across[grid.in_roi] >= 0.1) & (across[grid.in_roi] <= 2.0))
    assert cy[grid.in_roi.any(axis=1)].min() >= 2.0 and cy[grid.in_roi.any(axis=1)].max() <= 3.5


def test_strip_of_a_left_crop_side():
    strip = RouteStrip(x_at_y0_m=0.3, angle_deg=10.0, side=-1)
    x_lo, x_hi = strip.x_range_m(2.0, 0.0, 2.0)
    edge = 0.3 + math.tan(math.radians(10.0)) * 2.0
    assert x_hi == pytest.approx(edge) and x_lo == pytest.approx(edge - 2.0)
    assert strip.across_m(np.array([edge - 1.0]), np.array([2.0]))[0] == pytest.approx(1.0)


def test_height_band_and_crop_mask_drop_points():
    strip = RouteStrip(x_at_y0_m=-0.5, angle_deg=0.0, side=1)
    too_high = crop_height_grid(plane_depth(1.7), CAM, T, strip, None, HeightConfig())
    assert not too_high.ok and "no crop points" in too_high.reason
    none = crop_height_grid(plane_depth(0.9), CAM, T, strip, np.zeros(CAM.shape, bool))
    assert not none.ok and "no valid depth" in none.reason
    nan = crop_height_grid(np.full(CAM.shape, np.nan, np.float32), CAM, T, strip, None)
    assert not nan.ok and math.isnan(nan.crop_height_m)


def test_bad_depth_raises():
    strip = RouteStrip(0.0, 0.0, 1)
    with pytest.raises(InputError, match="float32"):
        crop_height_grid(np.zeros(CAM.shape), CAM, T, strip, None)
    with pytest.raises(InputError, match="camera"):
        crop_height_grid(np.zeros((10, 10), np.float32), CAM, T, strip, None)


def test_ground_transform_uses_imu_or_mount():
    R_imu = camera_pose(2.4, 21.0)[:3, :3]
    T_imu, src = ground_transform(R_imu, MountConfig())
    assert src == "imu" and np.allclose(T_imu[:3, :3], R_imu)
    T_mount, src = ground_transform(R_imu, MountConfig(use_imu=False))
    assert src == "mount" and np.allclose(T_mount, T)
    assert ground_transform(None, MountConfig())[1] == "mount"


@pytest.mark.parametrize("x0", [-0.5, -0.47, -0.43, -0.4])
def test_grid_shapes_agree_whatever_the_strip_position(x0):
    strip = RouteStrip(x_at_y0_m=x0, angle_deg=3.0, side=1)
    grid = crop_height_grid(plane_depth(0.9), CAM, T, strip, None, HeightConfig())
    assert grid.count.shape == grid.in_roi.shape == grid.mean_m.shape == grid.surface_m.shape


def test_terrain_slope_of_a_sloped_field_is_exact():
    """Stubble (0.15 m) and crop (0.9 m) on a field rising 2 % ahead and 1 % to the right:
    the fit on the harvested side gives the slope, and heights above the terrain plane
    through the origin are the crop's own (with the level reference they are 4-8 cm off)."""
    gx, gy = 0.01, 0.02
    strip = RouteStrip(x_at_y0_m=-0.5, angle_deg=0.0, side=1)
    x = (CAM.ray_grid().astype(np.float64) @ T[:3, :3].T)
    stubble, crop = plane_depth(0.15, gx, gy), plane_depth(0.9, gx, gy)
    # ground x of each pixel on the crop plane decides which surface it sees
    crop_x = x[..., 0] * crop + T[0, 3]
    is_crop = crop_x > -0.5
    depth = np.where(is_crop, crop, stubble).astype(np.float32)
    fit = terrain_slope(depth, CAM, T, strip, ~is_crop, HeightConfig(terrain_stride_px=1))
    assert fit.ok, fit.reason
    assert fit.slope_x_ratio == pytest.approx(gx, abs=1e-4)
    assert fit.slope_y_ratio == pytest.approx(gy, abs=1e-4)
    assert fit.offset_m == pytest.approx(0.15, abs=1e-3) and fit.rms_m < 1e-3
    level = crop_height_grid(depth, CAM, T, strip, is_crop, HeightConfig())
    above = crop_height_grid(depth, CAM, T, strip, is_crop, HeightConfig(),
                             ground_slope_xy_ratio=fit.slope_xy_ratio)
    assert above.ok and np.nanmax(np.abs(above.mean_m[above.valid] - 0.9)) < 2e-3
    assert level.crop_height_m - 0.9 > 0.04
    assert above.summary()["ground_slope_y_ratio"] == pytest.approx(gy, abs=1e-4)


def test_terrain_slope_degenerate_and_bad_input():
    strip = RouteStrip(x_at_y0_m=-0.5, angle_deg=0.0, side=1)
    nan = terrain_slope(np.full(CAM.shape, np.nan, np.float32), CAM, T, strip, None)
    assert not nan.ok and "harvested-side points" in nan.reason
    steep = terrain_slope(plane_depth(0.15, 0.0, 0.3), CAM, T, strip, None,
                          HeightConfig(terrain_height_band_m=(-1.0, 2.0), terrain_stride_px=2))
    assert not steep.ok and "exceeds" in steep.reason
    with pytest.raises(InputError, match="float32"):
        terrain_slope(np.zeros(CAM.shape), CAM, T, strip, None)
    with pytest.raises(InputError, match="harvested mask"):
        terrain_slope(plane_depth(0.15), CAM, T, strip, np.zeros((3, 3), bool))
    with pytest.raises(InputError, match="finite"):
        crop_height_grid(plane_depth(0.9), CAM, T, strip, None,
                         ground_slope_xy_ratio=(math.nan, 0.0))


def test_terrain_slope_tracking():
    cfg = HeightConfig(terrain_gain_ratio=0.25, terrain_prior_frames_count=1)
    first = track_terrain_slope(None, TerrainSlope(True, "", 0.02, 0.04), cfg)
    assert first == pytest.approx((0.01, 0.02, 1))  # half way from level (prior of 1 frame)
    nxt = track_terrain_slope(first, TerrainSlope(True, "", 0.04, 0.08), cfg)
    assert nxt == pytest.approx((0.02, 0.04, 2))  # running mean: step 1/3
    later = track_terrain_slope((0.0, 0.0, 10), TerrainSlope(True, "", 0.04, 0.0), cfg)
    assert later == pytest.approx((0.01, 0.0, 11))  # the gain floor
    assert track_terrain_slope(nxt, TerrainSlope(False, "no points"), cfg) == nxt
    assert track_terrain_slope(None, TerrainSlope(False, "no points"), cfg) is None
    as_is = HeightConfig(terrain_prior_frames_count=0)
    assert track_terrain_slope(None, TerrainSlope(True, "", 0.02, 0.04), as_is)[:2] == (0.02, 0.04)
