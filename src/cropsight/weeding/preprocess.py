"""003_ §3.1 pre-processing of the depth image, and colour-to-depth registration."""

from __future__ import annotations

import cv2
import numpy as np

from cropsight.camera.frame import check_transform
from cropsight.camera.intrinsics import Intrinsics
from cropsight.cloud import (
    Cloud,
    RangeCutoffConfig,
    neighbour_count_filter,
    range_cutoff,
    usable_area,
)
from cropsight.errors import InputError
from cropsight.vision.indices import check_rgb
from cropsight.weeding.config import PreprocessConfig

__all__ = ["prefilter_depth", "preprocess_depth", "register_colour_to_depth"]

_QUANTILE_STRIDE = 4  # every n-th row/column feeds the sensor-height quantile


def preprocess_depth(
    depth: np.ndarray, camera: Intrinsics, color: np.ndarray | None = None,
    config: PreprocessConfig | None = None,
) -> Cloud:
    """(H, W) float32 m depth (NaN = none) → camera-frame Cloud after Eq. 1–3
    (:func:`prefilter_depth`, then the neighbour count when ``use_neighbour_count``)."""
    cfg = config if config is not None else PreprocessConfig()
    cloud = prefilter_depth(depth, camera, color, cfg)
    if cfg.use_neighbour_count:
        cloud = neighbour_count_filter(cloud, cfg.neighbour_count)
    return cloud


def prefilter_depth(
    depth: np.ndarray, camera: Intrinsics, color: np.ndarray | None = None,
    config: PreprocessConfig | None = None,
) -> Cloud:
    """(H, W) float32 m depth (NaN = none) → camera-frame Cloud after Eq. 1–2.

    The range cut-off keeps min_depth < z < sensor height + margin (Eq. 2), the height
    given or estimated as a high quantile of the depths (the soil); the usable-area
    circle (Eq. 1) is scaled from 512×424 to the image (the 5×5 neighbour count of Eq. 3,
    which removes flying pixels, is :func:`preprocess_depth`'s). ``color`` (H, W, 3) uint8
    RGB, registered to the depth, rides along.
    """
    cfg = config if config is not None else PreprocessConfig()
    if color is not None:
        check_rgb(color, "color")
        if color.shape[:2] != depth.shape:
            raise InputError(
                f"colour {color.shape[:2]} and depth {depth.shape} differ: register the colour "
                "to the depth first (register_colour_to_depth)"
            )
    cloud = Cloud.from_depth(depth, camera, color)
    height = cfg.sensor_height_m
    if height is None:
        z = depth[::_QUANTILE_STRIDE, ::_QUANTILE_STRIDE]
        z = z[np.isfinite(z) & (z > cfg.min_depth_m)]
        height = float(np.quantile(z, cfg.ground_depth_quantile)) if z.size else None
    cloud = range_cutoff(
        cloud,
        RangeCutoffConfig(
            min_depth_m=cfg.min_depth_m, sensor_height_m=height, margin_m=cfg.depth_margin_m,
        ),
    )
    if cfg.use_usable_area:
        cloud = usable_area(cloud, cfg.usable_area)
    return cloud


def register_colour_to_depth(
    color: np.ndarray, color_camera: Intrinsics, depth: np.ndarray, depth_camera: Intrinsics,
    T_color_depth: np.ndarray,
) -> np.ndarray:
    """Sample the colour image at every depth pixel: (Hd, Wd, 3) uint8 RGB registered to depth.

    Each valid depth pixel is back-projected, moved by ``T_color_depth`` (4×4, depth-camera
    points → colour camera) and projected into the colour camera (with its distortion);
    the colour is read there bilinearly. Pixels with no depth or that fall outside the
    colour image are black. Occlusion between the two views is not resolved.
    """
    color = check_rgb(color, "color")
    T = check_transform(T_color_depth, "T_color_depth")
    if color.shape[:2] != color_camera.shape:
        raise InputError(f"colour is {color.shape[:2]} but its camera is {color_camera.shape}")
    if depth.shape != depth_camera.shape:
        raise InputError(f"depth is {depth.shape} but its camera is {depth_camera.shape}")
    pts = depth_camera.ray_grid() * depth[..., None]
    pts = pts.reshape(-1, 3).astype(np.float64) @ T[:3, :3].T + T[:3, 3]
    z = pts[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = np.isfinite(z) & (z > 0)
    uv = np.full((pts.shape[0], 2), -1.0, np.float32)
    if ok.any():
        proj, _ = cv2.projectPoints(
            pts[ok].reshape(-1, 1, 3), np.zeros(3), np.zeros(3), color_camera.K,
            color_camera.dist_coeffs,
        )
        uv[ok] = proj.reshape(-1, 2)
    uv = uv.reshape(depth.shape + (2,))
    return cv2.remap(
        color, uv[..., 0], uv[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
        borderValue=(0, 0, 0),
    )
