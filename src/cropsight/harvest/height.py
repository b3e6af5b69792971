"""Crop height ahead of the header on a 10 cm ground grid (000_ §3.6, 001_ §2.3).

Depth (from disparity, 000_ Eq. 7, or an RGB-D camera) is back-projected only inside the
image window that can see the region of interest, taken to the ground frame with
``T_ground_camera`` (IMU attitude + measured mount translation; 000_ Eq. 8 maps ground →
camera, cropsight's ``T_ground_camera`` is its inverse, see
:func:`cropsight.camera.attitude.T_ground_camera_from_eq8`) and cropped to 000_ Eq. 9 made
general (Eq. 9 takes y as height; here z is up):

* the unharvested side of the route: ``edge_margin ≤ side·(x − x_edge(y)) ≤ header width``
  where ``x_edge(y)`` is the ground route line, and the pixel is classified unharvested;
* ``look_ahead_m[0] ≤ y ≤ look_ahead_m[1]`` and ``height_band_m[0] ≤ z ≤ height_band_m[1]``.

Per cell: point count, mean height (000_), the canopy surface (a high percentile of the
cell's points, or 001_'s grid max after its filter chain) and the standard error of the
mean from the stereo range resolution ``σ_Z = Z²·Δd/(fx·b)`` projected on the vertical.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cropsight.camera.attitude import T_ground_camera_from_attitude, camera_rotation, level_attitude
from cropsight.camera.frame import check_transform
from cropsight.camera.intrinsics import Intrinsics
from cropsight.cloud import (
    Cloud,
    HeightGridConfig,
    MlsConfig,
    StatisticalOutlierConfig,
    VoxelConfig,
    grid_max_surface,
    height_grid,
    mls_smooth,
    statistical_outlier_removal,
    voxel_downsample,
)
from cropsight.errors import InputError
from cropsight.harvest.config import HeightConfig, MountConfig, RouteRefineConfig
from cropsight.harvest.route import GroundRoute
from cropsight.vision.lines import ransac_line

__all__ = [
    "CropHeightGrid",
    "TerrainSlope",
    "ground_transform",
    "terrain_slope",
    "track_terrain_slope",
    "RouteStrip",
    "roi_pixel_window",
    "strip_pixel_window",
    "crop_height_grid",
    "refine_route_with_height",
]

#: the per-cell mean and surface need at least this many points for a std / percentile
MIN_POINTS_FOR_STATS = 2
#: 001_'s voxel step before the grid max (m)
SURFACE_VOXEL_M = 0.02


def ground_transform(
    attitude: np.ndarray | None, mount: MountConfig
) -> tuple[np.ndarray, str]:
    """``T_ground_camera`` (4×4) from an IMU attitude ``R_level_camera`` (or the nominal
    mount angles) and the measured mount translation; and which was used ("imu"/"mount").
    """
    if attitude is not None and mount.use_imu:
        R, source = level_attitude(attitude), "imu"
    else:
        R, source = camera_rotation(mount.pitch_deg, mount.roll_deg), "mount"
    t = (mount.camera_x_m, mount.camera_y_m, mount.camera_height_m)
    return T_ground_camera_from_attitude(R, np.array(t)), source


@dataclasses.dataclass(frozen=True)
class RouteStrip:
    """The header's strip on the crop side of the cut edge, in the ground frame.

    Edge line ``x_edge(y) = x_at_y0_m + tan(angle)·y``; ``side`` = +1 when the crop is at
    larger x (right), −1 when left.
    """

    x_at_y0_m: float
    angle_deg: float
    side: int

    @classmethod
    def from_route(cls, route: GroundRoute, side: str, reference_x_m: float,
                   reference_y_m: float) -> RouteStrip:
        """From a ground route (offset measured at ``reference_y_m`` from ``reference_x_m``)."""
        tan = math.tan(math.radians(route.angle_deg))
        x_ref = reference_x_m + route.offset_m
        return cls(x_ref - tan * reference_y_m, route.angle_deg, 1 if side == "right" else -1)

    def across_m(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Signed distance along x from the edge into the crop (m) of ground points."""
        return self.side * (x - (self.x_at_y0_m + math.tan(math.radians(self.angle_deg)) * y))

    def x_range_m(self, y: float, lo_m: float, hi_m: float) -> tuple[float, float]:
        """x interval (m) of ``lo ≤ across ≤ hi`` at ground y."""
        x_edge = self.x_at_y0_m + math.tan(math.radians(self.angle_deg)) * y
        a, b = x_edge + self.side * lo_m, x_edge + self.side * hi_m
        return min(a, b), max(a, b)


@dataclasses.dataclass(frozen=True, eq=False)
class CropHeightGrid:
    """Height grid of the ROI. Arrays (ny, nx), row = y index, column = x index.

    Cell (r, c) spans x ∈ origin_x + [c, c+1)·cell, y ∈ origin_y + [r, r+1)·cell.
    ``in_roi`` marks cells of the ROI; ``count`` points per cell; ``mean_m`` mean height
    (000_); ``surface_m`` canopy surface height (lodging input); ``uncertainty_m`` standard
    error of the mean from the stereo range resolution; NaN where a cell has too few points.
    """

    ok: bool
    reason: str
    origin_xy_m: tuple[float, float]
    cell_m: float
    in_roi: np.ndarray
    count: np.ndarray
    mean_m: np.ndarray
    surface_m: np.ndarray
    uncertainty_m: np.ndarray
    crop_height_m: float
    crop_height_uncertainty_m: float
    confidence_ratio: float
    covered_ratio: float
    points_count: int
    up_source: str
    ground_slope_xy_ratio: tuple[float, float] = (0.0, 0.0)

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx) cells."""
        return self.count.shape

    @property
    def valid(self) -> np.ndarray:
        """(ny, nx) bool: ROI cells with a height."""
        return self.in_roi & np.isfinite(self.mean_m)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x (nx,) and y (ny,) of the cell centres (m)."""
        ny, nx = self.shape
        return (self.origin_xy_m[0] + (np.arange(nx) + 0.5) * self.cell_m,
                self.origin_xy_m[1] + (np.arange(ny) + 0.5) * self.cell_m)

    def summary(self) -> dict:
        """JSON-safe summary with unit-suffixed keys (no per-cell arrays)."""
        return {
            "ok": self.ok, "reason": self.reason,
            "crop_height_m": self.crop_height_m,
            "crop_height_uncertainty_m": self.crop_height_uncertainty_m,
            "confidence_ratio": self.confidence_ratio, "covered_ratio": self.covered_ratio,
            "cells_count": int(self.in_roi.sum()), "cells_with_height_count": int(
                self.valid.sum()),
            "points_count": self.points_count, "cell_m": self.cell_m,
            "origin_x_m": self.origin_xy_m[0], "origin_y_m": self.origin_xy_m[1],
            "up_source": self.up_source,
            "ground_slope_x_ratio": self.ground_slope_xy_ratio[0],
            "ground_slope_y_ratio": self.ground_slope_xy_ratio[1],
        }


def _strip_grid(strip: RouteStrip, config: HeightConfig):
    """Grid origin, shape and ROI cells of the strip (cells aligned to multiples of cell_m)."""
    s = config.cell_m
    y0, y1 = config.look_ahead_m
    xs = [strip.x_range_m(y, config.edge_margin_m, config.header_width_m) for y in (y0, y1)]
    x_lo = math.floor(min(a for a, _ in xs) / s) * s
    x_hi = math.ceil(max(b for _, b in xs) / s) * s
    oy = math.floor(y0 / s) * s
    nx = max(1, int(round((x_hi - x_lo) / s)))
    ny = max(1, int(round((math.ceil(y1 / s) * s - oy) / s)))
    cx = x_lo + (np.arange(nx) + 0.5) * s
    cy = oy + (np.arange(ny) + 0.5) * s
    across = strip.across_m(cx[None, :], cy[:, None])
    in_roi = (across >= config.edge_margin_m) & (across <= config.header_width_m) & \
        (cy[:, None] >= y0) & (cy[:, None] <= y1)
    return (x_lo, oy), (ny, nx), in_roi


def roi_pixel_window(
    intrinsics: Intrinsics, T_ground_camera: np.ndarray, strip: RouteStrip,
    config: HeightConfig,
) -> tuple[int, int, int, int] | None:
    """(u0, v0, u1, v1) pixel window (end-exclusive) that can see the ROI box, or None."""
    return strip_pixel_window(intrinsics, T_ground_camera, strip, (0.0, config.header_width_m),
                              config.look_ahead_m, config.height_band_m)


def strip_pixel_window(
    intrinsics: Intrinsics, T_ground_camera: np.ndarray, strip: RouteStrip,
    across_m: tuple[float, float], y_m: tuple[float, float], z_m: tuple[float, float],
) -> tuple[int, int, int, int] | None:
    """(u0, v0, u1, v1) pixel window (end-exclusive) that sees the ground box ``across_m``
    from the edge, ``y_m`` ahead and ``z_m`` high (m), or None when it is out of view."""
    T = check_transform(T_ground_camera, "T_ground_camera")
    pts = []
    for y in y_m:
        xa, xb = strip.x_range_m(y, *across_m)
        for x in (xa, xb):
            for z in z_m:
                pts.append((x, y, z))
    pts = np.array(pts)
    T_cg = np.linalg.inv(T)
    cam = pts @ T_cg[:3, :3].T + T_cg[:3, 3]
    if (cam[:, 2] <= 0).any():
        cam = cam[cam[:, 2] > 0]
        if cam.shape[0] == 0:
            return None
        # part of the box is behind the camera: take the full image width/height there
        return 0, 0, intrinsics.width, intrinsics.height
    uv = intrinsics.project(cam)
    u0 = int(np.clip(np.floor(uv[:, 0].min()), 0, intrinsics.width))
    u1 = int(np.clip(np.ceil(uv[:, 0].max()) + 1, 0, intrinsics.width))
    v0 = int(np.clip(np.floor(uv[:, 1].min()), 0, intrinsics.height))
    v1 = int(np.clip(np.ceil(uv[:, 1].max()) + 1, 0, intrinsics.height))
    if u1 <= u0 or v1 <= v0:
        return None
    return u0, v0, u1, v1


def _window_intrinsics(intrinsics: Intrinsics, window) -> Intrinsics:
    u0, v0, u1, v1 = window
    return Intrinsics(intrinsics.fx, intrinsics.fy, intrinsics.cx - u0, intrinsics.cy - v0,
                      u1 - u0, v1 - v0)


def _check_depth(depth: np.ndarray, intrinsics: Intrinsics, mask: np.ndarray | None,
                 mask_name: str) -> None:
    """InputError unless ``depth`` is (H, W) float32 m of the camera's size and ``mask``
    (None allowed) has its shape."""
    if not isinstance(depth, np.ndarray) or depth.ndim != 2 or depth.dtype != np.float32:
        raise InputError("depth must be an (H, W) float32 array of metres (NaN = none)")
    if depth.shape != intrinsics.shape:
        raise InputError(f"depth is {depth.shape[::-1]} but the camera is {intrinsics.size}")
    if mask is not None and mask.shape != depth.shape:
        raise InputError(f"{mask_name} mask {mask.shape} differs from depth {depth.shape}")


def _failed(reason, origin, cell, in_roi, up_source, points=0) -> CropHeightGrid:
    nan = np.full(in_roi.shape, np.nan)
    return CropHeightGrid(False, reason, origin, cell, in_roi, np.zeros(in_roi.shape, np.int64),
                          nan, nan.copy(), nan.copy(), math.nan, math.nan, 0.0, 0.0, points,
                          up_source)


def crop_height_grid(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    T_ground_camera: np.ndarray,
    strip: RouteStrip,
    unharvested: np.ndarray | None,
    config: HeightConfig = HeightConfig(),
    *,
    fx_baseline_m: float | None = None,
    up_source: str = "imu",
    ground_slope_xy_ratio: tuple[float, float] = (0.0, 0.0),
) -> CropHeightGrid:
    """Height grid of the header ROI from a z-depth map.

    ``depth`` (H, W) float32 m, NaN = none; ``intrinsics`` its (undistorted) camera;
    ``unharvested`` (H, W) bool of pixels classified as crop (None = all); ``fx_baseline_m``
    fx·b of the stereo rig (px·m) for σ_Z = Z²·Δd/(fx·b), or None for an RGB-D camera
    (σ_Z = ``config.rgbd_depth_sigma_ratio``·Z). ``ground_slope_xy_ratio`` (rise/run along
    x, y) is the terrain plane through the ground origin (:func:`terrain_slope`): heights
    are measured vertically above it (for slopes of a few % the vertical and the plane
    normal differ by < 0.1 % of the height).
    """
    _check_depth(depth, intrinsics, unharvested, "unharvested")
    T = check_transform(T_ground_camera, "T_ground_camera")
    origin, shape, in_roi = _strip_grid(strip, config)
    s = config.cell_m
    if not in_roi.any():
        return _failed("the ROI has no cells (header width or look-ahead too small)", origin, s,
                       in_roi, up_source)
    gx, gy = (float(v) for v in ground_slope_xy_ratio)
    if not (math.isfinite(gx) and math.isfinite(gy)):
        raise InputError(f"ground slope must be finite rise/run ratios, got {(gx, gy)}")
    # the terrain plane's level height over the ROI box widens the window's height band
    corners_x = [x for y in config.look_ahead_m
                 for x in strip.x_range_m(y, 0.0, config.header_width_m)]
    lift = [gx * x + gy * y for x in corners_x for y in config.look_ahead_m]
    band = (config.height_band_m[0] + min(0.0, min(lift)),
            config.height_band_m[1] + max(0.0, max(lift)))
    window = strip_pixel_window(intrinsics, T, strip, (0.0, config.header_width_m),
                                config.look_ahead_m, band)
    if window is None:
        return _failed("the ROI is outside the camera's view", origin, s, in_roi, up_source)
    u0, v0, u1, v1 = window
    k = 1 if config.surface_filter else config.stride_px
    z_cam = depth[v0:v1:k, u0:u1:k]
    keep = np.isfinite(z_cam) & (z_cam > 0)
    if unharvested is not None:
        keep &= unharvested[v0:v1:k, u0:u1:k]
    if config.surface_filter and keep.any():
        z_cam, keep = _filtered_depth(z_cam, keep, _window_intrinsics(intrinsics, window))
    if not keep.any():
        return _failed("no valid depth on the crop in the ROI", origin, s, in_roi, up_source)
    z = z_cam[keep]
    # ground-frame directions of the kept rays (float32: mm-level rounding at 4 m)
    dirs = intrinsics.ray_grid()[v0:v1:k, u0:u1:k][keep] @ T[:3, :3].T.astype(np.float32)
    p = dirs * z[:, None] + T[:3, 3].astype(np.float32)
    if gx or gy:
        p[:, 2] -= np.float32(gx) * p[:, 0] + np.float32(gy) * p[:, 1]
    across = strip.across_m(p[:, 0], p[:, 1])
    lo_z, hi_z = config.height_band_m
    inside = (across >= config.edge_margin_m) & (across <= config.header_width_m) & \
        (p[:, 1] >= config.look_ahead_m[0]) & (p[:, 1] <= config.look_ahead_m[1]) & \
        (p[:, 2] >= lo_z) & (p[:, 2] <= hi_z)
    p, z, dirs = p[inside], z[inside], dirs[inside]
    n_pts = int(p.shape[0])
    if n_pts == 0:
        return _failed("no crop points inside the ROI", origin, s, in_roi, up_source)
    # σ of each point's height: σ_Z along the ray (z-depth units), vertical component
    z = z.astype(np.float64)
    if fx_baseline_m is not None:
        sigma_z = z * z * (config.disparity_resolution_px / fx_baseline_m)
    else:
        sigma_z = z * config.rgbd_depth_sigma_ratio
    sigma_h = sigma_z * np.abs(dirs[:, 2])
    ny, nx = shape
    grid_cfg = HeightGridConfig(cell_size_m=s, x_min_m=origin[0], y_min_m=origin[1],
                                width_m=nx * s, length_m=ny * s,
                                percentile=None if config.surface_filter
                                else config.surface_percentile_pct)
    cloud = Cloud.from_points(p.astype(np.float32), frame="ground")
    grid = height_grid(cloud, grid_cfg)
    # width/length in metres may round up to one extra cell (e.g. 24·0.1/0.1 > 24): crop
    count = grid.count[:ny, :nx]
    enough = (count >= config.min_points_count) & in_roi
    mean = np.where(enough, grid.mean_m[:ny, :nx], np.nan)
    if config.surface_filter:
        surface_pts = grid_max_surface(voxel_downsample(cloud, VoxelConfig(
            voxel_size_m=SURFACE_VOXEL_M)), grid_cfg)
        surface = height_grid(surface_pts, grid_cfg).max_m
    else:
        surface = grid.percentile_m
    surface = np.where(enough, surface[:ny, :nx], np.nan)
    cx = np.floor((p[:, 0] - origin[0]) / s).astype(np.int64)
    cy = np.floor((p[:, 1] - origin[1]) / s).astype(np.int64)
    ok_idx = (cx >= 0) & (cx < nx) & (cy >= 0) & (cy < ny)
    flat = cy[ok_idx] * nx + cx[ok_idx]
    var_sum = np.bincount(flat, weights=sigma_h[ok_idx] ** 2, minlength=nx * ny).reshape(shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        uncertainty = np.where(enough, np.sqrt(var_sum) / np.maximum(count, 1), np.nan)
    valid = enough & np.isfinite(mean)
    covered = float(valid.sum() / in_roi.sum())
    if covered < config.min_covered_ratio or not valid.any():
        res = _failed(f"only {100 * covered:.0f} % of the ROI cells have crop heights "
                      f"(need {100 * config.min_covered_ratio:.0f} %)", origin, s, in_roi,
                      up_source, n_pts)
        return dataclasses.replace(res, count=count, mean_m=mean, surface_m=surface,
                                   uncertainty_m=uncertainty, covered_ratio=covered,
                                   ground_slope_xy_ratio=(gx, gy))
    heights = mean[valid]
    crop_h = float(heights.mean())
    # σ of the summary: cell spread over the cells plus the stereo term
    sigma = float(math.sqrt(heights.var() / heights.size + np.mean(uncertainty[valid] ** 2)
                            / heights.size))
    confidence = covered / (1.0 + (sigma / config.confidence_height_m) ** 2)
    return CropHeightGrid(True, "", origin, s, in_roi, count, mean, surface, uncertainty,
                          crop_h, sigma, float(confidence), covered, n_pts, up_source,
                          (gx, gy))


def _filtered_depth(
    z_cam: np.ndarray, keep: np.ndarray, intrinsics: Intrinsics
) -> tuple[np.ndarray, np.ndarray]:
    """001_'s chain on the organised window: statistical (3σ), MLS, statistical.

    Returns the smoothed z-depth (h, w) float32 and the kept pixels (h, w) bool.

    The MLS here works on the organised depth image, so 001_'s first voxel step moves after
    it (it is applied to the ground-frame points before the grid max).
    """
    depth = np.where(keep, z_cam, np.nan).astype(np.float32)
    cloud = Cloud.from_depth(depth, intrinsics)
    sor = StatisticalOutlierConfig.wen2023()
    cloud = statistical_outlier_removal(cloud, sor)
    cloud = mls_smooth(cloud, intrinsics, MlsConfig(fill_holes=False))
    cloud = statistical_outlier_removal(cloud, sor)
    return cloud.xyz[..., 2], cloud.valid


#: robust σ of residuals from their median absolute deviation (Gaussian consistency)
MAD_TO_SIGMA = 1.4826
#: floor of the robust σ (m), so that a perfect plane does not give zero weights
MIN_ROBUST_SIGMA_M = 1e-3


@dataclasses.dataclass(frozen=True)
class TerrainSlope:
    """Terrain plane z = a + slope_x·x + slope_y·y fitted to the harvested side (ground frame).

    ``slope_*_ratio`` rise/run; ``offset_m`` a = the stubble/soil top at the origin (stubble
    height included, so it is not the ground); ``points_count`` points with non-zero weight;
    ``rms_m`` their weighted RMS residual.
    """

    ok: bool
    reason: str
    slope_x_ratio: float = math.nan
    slope_y_ratio: float = math.nan
    offset_m: float = math.nan
    points_count: int = 0
    rms_m: float = math.nan

    @property
    def slope_xy_ratio(self) -> tuple[float, float]:
        """(slope along x, slope along y) rise/run."""
        return self.slope_x_ratio, self.slope_y_ratio


def _tukey_plane(p: np.ndarray, iterations: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Plane coefficients (a, gx, gy) of z = a + gx·x + gy·y and the final weights (N,)."""
    centre = p[:, :2].mean(axis=0)
    A = np.column_stack([np.ones(p.shape[0]), p[:, 0] - centre[0], p[:, 1] - centre[1]])
    w = np.ones(p.shape[0])
    coef = np.zeros(3)
    for _ in range(iterations):
        sw = np.sqrt(w)
        coef = np.linalg.lstsq(A * sw[:, None], p[:, 2] * sw, rcond=None)[0]
        r = p[:, 2] - A @ coef
        sigma = max(MAD_TO_SIGMA * float(np.median(np.abs(r - np.median(r)))),
                    MIN_ROBUST_SIGMA_M)
        u = r / (scale * sigma)
        w = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
    a = coef[0] - coef[1] * centre[0] - coef[2] * centre[1]
    return np.array([a, coef[1], coef[2]]), w


def terrain_slope(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    T_ground_camera: np.ndarray,
    strip: RouteStrip,
    harvested: np.ndarray | None,
    config: HeightConfig = HeightConfig(),
) -> TerrainSlope:
    """Slope of the terrain from the harvested side of the cut edge (stubble and soil).

    ``depth`` (H, W) float32 m (NaN = none), ``harvested`` (H, W) bool of pixels classified
    harvested (None = all). Points ``terrain_across_m`` from the edge on the harvested side,
    ``terrain_y_m`` ahead and within ``terrain_height_band_m`` get a plane by least squares
    reweighted with Tukey's biweight (misclassified crop and mismatches drop out). The
    stubble top runs parallel to the ground, so its slope is the terrain's; its offset
    holds the unknown stubble height, so heights keep the mount's ground origin
    (``T_ground_camera``) and take only the slope. ok=False (with the reason) when too few
    points or an implausibly steep fit.
    """
    _check_depth(depth, intrinsics, harvested, "harvested")
    T = check_transform(T_ground_camera, "T_ground_camera")
    lo, hi = config.terrain_across_m
    window = strip_pixel_window(intrinsics, T, strip, (-hi, -lo), config.terrain_y_m,
                                config.terrain_height_band_m)
    if window is None:
        return TerrainSlope(False, "the harvested side is outside the camera's view")
    u0, v0, u1, v1 = window
    k = config.terrain_stride_px
    z = depth[v0:v1:k, u0:u1:k]
    keep = np.isfinite(z) & (z > 0)
    if harvested is not None:
        keep &= harvested[v0:v1:k, u0:u1:k]
    rays = intrinsics.ray_grid()[v0:v1:k, u0:u1:k][keep]
    p = (rays @ T[:3, :3].T.astype(np.float32)) * z[keep, None] + T[:3, 3].astype(np.float32)
    across = -strip.across_m(p[:, 0], p[:, 1])
    sel = (across >= lo) & (across <= hi) & (p[:, 1] >= config.terrain_y_m[0]) & \
        (p[:, 1] <= config.terrain_y_m[1]) & (p[:, 2] >= config.terrain_height_band_m[0]) & \
        (p[:, 2] <= config.terrain_height_band_m[1])
    p = p[sel].astype(np.float64)
    if p.shape[0] < config.terrain_min_points_count:
        return TerrainSlope(False, f"only {p.shape[0]} harvested-side points for the terrain "
                                   f"slope (need {config.terrain_min_points_count})",
                            points_count=int(p.shape[0]))
    coef, w = _tukey_plane(p, config.terrain_irls_iterations_count, config.terrain_tukey_scale)
    used = w > 0
    r = p[:, 2] - (coef[0] + coef[1] * p[:, 0] + coef[2] * p[:, 1])
    rms = float(np.sqrt(np.sum(w * r * r) / max(np.sum(w), MIN_ROBUST_SIGMA_M)))
    n_used = int(used.sum())
    if n_used < config.terrain_min_points_count:
        return TerrainSlope(False, f"only {n_used} harvested-side points fit one terrain plane",
                            points_count=n_used)
    if math.hypot(coef[1], coef[2]) > config.terrain_max_slope_ratio:
        return TerrainSlope(False, f"terrain fit slope {math.hypot(coef[1], coef[2]):.2f} "
                                   f"exceeds {config.terrain_max_slope_ratio:.2f}",
                            float(coef[1]), float(coef[2]), float(coef[0]), n_used, rms)
    return TerrainSlope(True, "", float(coef[1]), float(coef[2]), float(coef[0]), n_used, rms)


def track_terrain_slope(
    previous: tuple[float, float, int] | None, fit: TerrainSlope, config: HeightConfig
) -> tuple[float, float, int] | None:
    """The run's terrain slope after one frame's ``fit``: (x, y) rise/run and the count of
    frames behind it; None = no frame yet.

    The estimate starts level with the weight of ``terrain_prior_frames_count`` frames and
    is a running mean of the fits until a new frame's weight falls to
    ``terrain_gain_ratio``, an exponential average after that. A failed fit changes nothing.
    """
    if not fit.ok:
        return previous
    gx, gy, n = previous if previous is not None else (0.0, 0.0, 0)
    step = max(1.0 / (n + 1 + config.terrain_prior_frames_count), config.terrain_gain_ratio)
    return gx + step * (fit.slope_x_ratio - gx), gy + step * (fit.slope_y_ratio - gy), n + 1


def refine_route_with_height(
    route: GroundRoute,
    strip: RouteStrip,
    depth: np.ndarray,
    intrinsics: Intrinsics,
    T_ground_camera: np.ndarray,
    config: RouteRefineConfig = RouteRefineConfig(),
    reference_x_m: float = 0.0,
    reference_y_m: float = 2.0,
) -> GroundRoute:
    """Move the segmentation's ground route onto the height step of the standing crop.

    Points within ``half_width_m`` of the route (every ``stride_px``-th pixel) are split
    into tall and low at half the crop-side canopy height; in each ``bin_m`` band along y the
    edge is the across-position that misplaces the fewest points (tall on the stubble side +
    low on the crop side); a seeded RANSAC line through the band edges is the refined
    route. Falls back to ``route`` (with its reason kept) when too few bands have an edge
    or fewer than ``min_band_inlier_ratio`` of them lie on the line.
    """
    T = check_transform(T_ground_camera, "T_ground_camera")
    window = strip_pixel_window(intrinsics, T, strip, (-config.half_width_m,
                                                       config.half_width_m),
                                config.y_range_m, config.height_band_m)
    if window is None:
        return route
    u0, v0, u1, v1 = window
    k = config.stride_px
    z = depth[v0:v1:k, u0:u1:k]
    ok = np.isfinite(z) & (z > 0)
    if not ok.any():
        return route
    rays = intrinsics.ray_grid()[v0:v1:k, u0:u1:k][ok]
    p = (rays @ T[:3, :3].T.astype(np.float32)) * z[ok, None] + T[:3, 3].astype(np.float32)
    across = strip.across_m(p[:, 0], p[:, 1])
    near = (np.abs(across) <= config.half_width_m) & (p[:, 1] >= config.y_range_m[0]) & \
        (p[:, 1] <= config.y_range_m[1])
    p, across = p[near], across[near]
    crop_side = across > 0
    if crop_side.sum() < config.min_points_count or (~crop_side).sum() < config.min_points_count:
        return route
    top = float(np.percentile(p[crop_side, 2], config.canopy_percentile_pct))
    low = float(np.percentile(p[~crop_side, 2], 100 - config.canopy_percentile_pct))
    if top - low < config.min_step_m:
        return route  # no height step at the edge (e.g. lodged crop along it)
    tall = p[:, 2] > 0.5 * (top + low)
    band = np.floor((p[:, 1] - config.y_range_m[0]) / config.bin_m).astype(np.int64)
    # one stable sort by (band, across): across ∈ [−w, w] fits inside a band's key step
    span = 2.0 * config.half_width_m + 1.0
    order = np.argsort(band * span + (across.astype(np.float64) + config.half_width_m),
                       kind="stable")
    band, tall, across_s = band[order], tall[order], across[order]
    starts = np.flatnonzero(np.r_[True, band[1:] != band[:-1]])
    sizes = np.diff(np.r_[starts, band.size])
    tall_cum = np.cumsum(tall) - np.repeat(np.cumsum(tall)[starts] - tall[starts], sizes)
    low_total = np.repeat(np.add.reduceat(~tall, starts), sizes)
    low_cum = np.cumsum(~tall) - np.repeat(np.cumsum(~tall)[starts] - (~tall)[starts], sizes)
    # edge just after point i: tall points up to i (stubble side) + low points after i
    cost = tall_cum + (low_total - low_cum)
    pick = np.argsort(band * (band.size + 1) + cost, kind="stable")  # by (band, cost)
    best = pick[np.r_[True, band[pick][1:] != band[pick][:-1]]]
    group = np.searchsorted(starts, best, side="right") - 1
    best = best[sizes[group] >= config.min_band_points_count]
    if best.size < config.min_bands_count:
        return route
    nxt = np.minimum(best + 1, band.size - 1)
    a_edge = 0.5 * (across_s[best] + across_s[nxt])
    y_edge = config.y_range_m[0] + (band[best] + 0.5) * config.bin_m
    tan = math.tan(math.radians(strip.angle_deg))
    x_edge = strip.x_at_y0_m + tan * y_edge + strip.side * a_edge
    fit = ransac_line(np.stack([x_edge, y_edge], 1), threshold=config.ransac_threshold_m,
                      iterations=config.ransac_iterations_count,
                      min_inliers=config.min_bands_count, seed=config.seed)
    if fit is None or fit.n_inliers < config.min_band_inlier_ratio * best.size:
        return route  # the band edges do not agree on one line
    d = fit.direction if fit.direction[1] > 0 else -fit.direction
    if abs(d[1]) < 1e-6:
        return route
    centre = np.stack([x_edge, y_edge], 1)[fit.inliers].mean(axis=0)
    x_ref = centre[0] + d[0] / d[1] * (reference_y_m - centre[1])
    return GroundRoute(True, "", float(math.degrees(math.atan2(d[0], d[1]))),
                       float(x_ref - reference_x_m), route.endpoints_m)
