"""The ground transform ``T_ground_camera`` for a rows frame: soil-plane fit or the mount.

Ground frame (DESIGN): z up (the fitted soil normal), y forward along travel, x right,
origin on the ground below the camera. "Forward" is the robot's forward axis projected on
the fitted plane: the level forward direction of the camera (from the IMU attitude, else
from the mount pitch). "Below" is along the vehicle's vertical (the same IMU attitude or
mount), not along the fitted normal (``GroundConfig.origin_along``): the soil in view is
not the soil under the robot, and a plane tilted ε off level puts the normal's foot
h·sin ε sideways of the robot (1 m × 1° = 1.7 cm), which ψ, e and the pure-pursuit goal
would take for the robot's own offset. Projecting the optical axis instead
(``extrinsics_from_plane``) turns the frame by ε·tan(pitch) when the local soil is rolled
by ε, a heading error of ≈ 0.8° per degree of soil roll at 38° pitch; the level forward
axis lies (nearly) in the plane, so its projection moves only to second order.
"""

from __future__ import annotations

import numpy as np

from cropsight.camera.attitude import camera_pose, level_attitude
from cropsight.camera.transforms import make_transform
from cropsight.errors import CalibrationError, InputError
from cropsight.rows.config import GroundConfig
from cropsight.units import deg_to_rad

__all__ = ["down_axis", "fit_soil_plane", "forward_axis", "ground_frame_from_plane",
           "ground_transform", "mirror_symmetric_columns"]

#: closest a soil plane may pass the camera centre, m (closer: not the ground below it)
MIN_CAMERA_HEIGHT_M = 0.05
#: smallest in-plane length of the forward axis (it must not be the plane normal)
MIN_FORWARD_IN_PLANE = 0.1
#: smallest share of the vehicle's down axis pointing into the soil plane (its ray must
#: meet the plane below the camera, not run along it)
MIN_DOWN_INTO_PLANE = 0.1


def mirror_symmetric_columns(width: int, stride: int) -> np.ndarray:
    """Every ``stride``-th column of an image ``width`` wide, chosen mirror-symmetric about
    its centre: 0, s, 2s, … up to the centre, and their mirror images W − 1 − u.

    ``[::s]`` keeps 0, s, … W − 1 − ((W − 1) mod s): unless s divides W − 1, the image
    flipped left-right is sampled on other columns than the original, so a scene and its
    mirror image gave different soil planes (measured: up to 1e-3 in T_ground_camera and
    0.4° in ψ on 320×240 frames). Same density, (W // s + 1) columns or fewer.
    """
    if width < 1 or stride < 1:
        raise InputError(f"width and stride must be ≥ 1, got {width}, {stride}")
    left = np.arange(0, (width + 1) // 2, stride)
    return np.unique(np.concatenate([left, width - 1 - left]))


def forward_axis(attitude: np.ndarray | None, config: GroundConfig) -> np.ndarray:
    """The robot's level forward direction in camera coordinates (3,) unit.

    From the IMU ``attitude`` (R_level_camera; its yaw is dropped) when given, else from
    the mount pitch: (0, −sin p, cos p) for a camera pitched p below the horizon.
    """
    if attitude is not None:
        R = level_attitude(np.asarray(attitude, dtype=np.float64))
        return R.T @ np.array([0.0, 1.0, 0.0])
    p = deg_to_rad(config.camera_pitch_deg)
    return np.array([0.0, -np.sin(p), np.cos(p)])


def down_axis(attitude: np.ndarray | None, config: GroundConfig) -> np.ndarray:
    """The vehicle's (level) down direction in camera coordinates (3,) unit: from the IMU
    ``attitude`` (R_level_camera) when given, else from the mount pitch: (0, cos p, sin p)
    for a camera pitched p below the horizon (perpendicular to :func:`forward_axis`)."""
    if attitude is not None:
        R = level_attitude(np.asarray(attitude, dtype=np.float64))
        return R.T @ np.array([0.0, 0.0, -1.0])
    p = deg_to_rad(config.camera_pitch_deg)
    return np.array([0.0, np.cos(p), np.sin(p)])


def ground_frame_from_plane(normal_camera: np.ndarray, d_m: float,
                            forward_camera: np.ndarray,
                            down_camera: np.ndarray | None = None) -> np.ndarray:
    """``T_ground_camera`` (4×4) from the plane ``n·p + d = 0`` (camera frame): z = up
    normal, y = ``forward_camera`` projected on the plane, x = y × z; origin the camera
    foot along the normal, or with ``down_camera`` (3,) where the ray from the camera
    along it meets the plane (the camera then sits at (−x₀, −y₀, d) in the ground frame).
    """
    n = np.asarray(normal_camera, dtype=np.float64).reshape(3)
    f = np.asarray(forward_camera, dtype=np.float64).reshape(3)
    norm = float(np.linalg.norm(n))
    if norm == 0 or not np.isfinite(n).all() or not np.isfinite(d_m):
        raise InputError(f"plane must have a finite non-zero normal, got {n}, {d_m}")
    n, d = n / norm, float(d_m) / norm
    if abs(d) < MIN_CAMERA_HEIGHT_M:
        raise CalibrationError(f"the soil plane passes {abs(d):.3f} m from the camera: not "
                               "the ground below it")
    if d < 0:
        n, d = -n, -d
    y = f - (f @ n) * n
    if np.linalg.norm(y) < MIN_FORWARD_IN_PLANE:
        raise CalibrationError("the camera's forward axis is (nearly) normal to the soil plane")
    y /= np.linalg.norm(y)
    x = np.cross(y, n)
    R_ground_camera = np.stack([x, y, n])  # rows: ground axes in camera coordinates
    if down_camera is None:
        return make_transform(R_ground_camera, [0.0, 0.0, d])
    down = R_ground_camera @ np.asarray(down_camera, dtype=np.float64).reshape(3)
    if not np.isfinite(down).all() or down[2] > -MIN_DOWN_INTO_PLANE * np.linalg.norm(down):
        raise CalibrationError("the vehicle's down axis does not point into the soil plane")
    foot = np.array([0.0, 0.0, d]) - d / down[2] * down  # z = 0: where the ray meets it
    return make_transform(R_ground_camera, [-foot[0], -foot[1], d])


def fit_soil_plane(
    points_camera: np.ndarray, soil: np.ndarray, config: GroundConfig
) -> tuple[np.ndarray, float] | None:
    """Least-squares plane ``n·p + d = 0`` (camera frame) through the soil points.

    ``points_camera`` (H, W, 3) float32 m (NaN = none); ``soil`` (H, W) bool. Fits on a
    strided subsample (every ``soil_sample_stride_px``-th row; columns from
    :func:`mirror_symmetric_columns`, so a mirrored image gives the mirrored plane), then
    re-fits on points within ``robust_inlier_m``. Returns (n, d) with unit n, or None when
    fewer than ``min_soil_points`` soil points have depth.
    """
    s = config.soil_sample_stride_px
    cols = mirror_symmetric_columns(soil.shape[1], s)
    pts = points_camera[::s][:, cols][soil[::s][:, cols]]
    pts = pts[np.isfinite(pts[:, 2])].astype(np.float64)
    if pts.shape[0] < config.min_soil_points:
        return None
    keep = np.ones(pts.shape[0], dtype=bool)
    n = np.zeros(3)
    d = 0.0
    for _ in range(config.robust_iterations + 1):
        sel = pts[keep]
        if sel.shape[0] < config.min_soil_points:
            break
        centroid = sel.mean(axis=0)
        centred = sel - centroid
        # normal = eigenvector of the smallest eigenvalue of the 3×3 scatter matrix (the
        # same plane as an SVD of the N×3 points, at a fraction of the cost)
        _, vectors = np.linalg.eigh(centred.T @ centred)
        n = vectors[:, 0]
        d = -float(n @ centroid)
        keep = np.abs(pts @ n + d) < config.robust_inlier_m
    return n, d


def ground_transform(
    points_camera: np.ndarray | None,
    soil: np.ndarray | None,
    attitude: np.ndarray | None,
    config: GroundConfig,
) -> tuple[np.ndarray, str]:
    """``T_ground_camera`` (4×4) and where it came from (``"soil_fit"`` or ``"mount"``).

    With ``source='soil_fit'`` and enough soil points the fitted plane gives the pose
    (:func:`ground_frame_from_plane` with :func:`forward_axis` and, with
    ``origin_along='vertical'``, :func:`down_axis`); otherwise the IMU
    ``attitude`` (R_level_camera, yaw dropped) or ``camera_pitch_deg`` with
    ``camera_height_m``.
    """
    if config.source == "soil_fit" and points_camera is not None and soil is not None:
        plane = fit_soil_plane(points_camera, soil, config)
        if plane is not None:
            try:
                forward = forward_axis(attitude, config)
                down = down_axis(attitude, config) if config.origin_along == "vertical" \
                    else None
                return ground_frame_from_plane(plane[0], plane[1], forward, down), "soil_fit"
            except CalibrationError:
                pass
    if attitude is not None:
        R = level_attitude(attitude)
        return make_transform(R, [0.0, 0.0, config.camera_height_m]), "mount"
    return camera_pose(config.camera_height_m, config.camera_pitch_deg), "mount"
