"""Ground-plane fitting (RANSAC / MSAC with a normal prior, 004_ §3.4; colour-weighted cost,
003_ Eq. 4–5) and the levelling transform (axis–angle / Rodrigues, 004_ §3.5).

The plane is n·p + d = 0 in the cloud's frame with n a unit normal; for a camera-frame cloud
n points toward the camera (d > 0 is then the camera height above the plane).

Hypotheses are drawn in batches from a random subsample and all scored at once by one
matrix product; the adaptive trial count is 004_ Eq. 5, N = log(1 − P) / log(1 − pⁿ) with
n = 3 and p the best inlier ratio so far. Per-point weights from the caller (003_ Eq. 5:
weight = 1 + P(ground | colour)) multiply each point's loss, so `cloud` needs no colour model.
With weights, the least-squares refinement weighs each inlier by its colour evidence
P(ground)² = (w − 1)² and re-selects the inlier band until the plane settles: low weeds
inside the 2 cm band otherwise lift the plane by 1.5–2.5 cm (003_'s 1 + P only shrinks the
lift; ``weighted_refinement='weights'`` keeps that behaviour).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np
from pydantic import Field

from cropsight.camera.frame import check_rotation
from cropsight.camera.transforms import rotation_between
from cropsight.cloud.cloud import Cloud
from cropsight.config import StageConfig
from cropsight.errors import InputError

__all__ = [
    "GroundConfig",
    "GroundFit",
    "fit_ground",
    "levelling_transform",
    "up_from_attitude",
    "height_above_plane",
]

_SAMPLE_SIZE = 3  # points per plane hypothesis
_DEGENERATE_SINE = 1e-3  # |e1 × e2| / (|e1| |e2|) below this: (nearly) collinear triple
_MIN_HORIZONTAL = 0.05  # projected forward vector shorter than this → use the fallback axis
_GROUND_PROBABILITY_CUT = 0.5  # 'probability_above_half': P(ground) above this refines
_MIN_WEIGHT_SUM = 1e-6  # refinement weights averaging below this → unweighted fit


class GroundConfig(StageConfig):
    """Ground-plane fit parameters (defaults: 004_ §3.4)."""

    method: str = Field(
        "msac", pattern="^(msac|ransac)$",
        description="'msac': truncated quadratic loss (004_ Eq. 9); 'ransac': inlier count",
    )
    inlier_distance_m: float = Field(
        0.02, gt=0.0, description="inlier distance to the plane, m (004_: 2 cm)"
    )
    max_normal_angle_deg: float | None = Field(
        5.0, gt=0.0, le=90.0,
        description="largest angle between the normal and the expected up, deg (004_: 5); "
        "None = any",
    )
    expected_up: tuple[float, float, float] = Field(
        (0.0, 0.0, -1.0),
        description="expected up direction in the cloud's frame (default: camera looking straight "
        "down, as 003_/004_); pass `up=` per frame for a tilted camera",
    )
    forward_axis: Literal["optical_axis", "image_up"] = Field(
        "optical_axis", description="the ground frame's +y: the optical axis projected on the "
        "plane (a forward-looking camera; image up where the axis is within ~3° of the "
        "normal), or image up projected (a camera looking down, mounted with the top of the "
        "image toward travel: the frame then keeps its heading when the soil tilts)",
    )
    max_trials: int = Field(1000, ge=1, description="most plane hypotheses (004_: 1000)")
    confidence: float = Field(
        0.99, gt=0.0, lt=1.0, description="P of Eq. 5 for the adaptive trial count (004_: 0.99)"
    )
    batch_size: int = Field(64, ge=1, description="hypotheses scored per matrix product")
    score_sample_size: int = Field(
        8000, ge=10, description="random valid points scoring the hypotheses"
    )
    refine_sample_size: int = Field(
        60000, ge=10, description="random valid points of the least-squares refinement"
    )
    refine_iterations: int = Field(
        3, ge=0, description="least-squares refinement passes on the inliers"
    )
    min_inlier_ratio: float = Field(
        0.1, ge=0.0, le=1.0, description="ok needs at least this share of valid points as inliers"
    )
    min_inliers: int = Field(100, ge=3, description="ok needs at least this many inliers")
    weighted_refine_iterations: int = Field(
        20, ge=0, description="with weights and a probability refinement: most least-squares "
        "passes (the inlier band is re-selected each pass, so the plane walks down out of the "
        "low vegetation); stops earlier once the plane moves less than refine_tolerance_m",
    )
    refine_tolerance_m: float = Field(
        0.0005, gt=0.0, description="weighted refinement stops when the plane's offset and "
        "its tilt across the sample (normal change × sample radius) move less than this, m",
    )
    weighted_refinement: str = Field(
        "probability_squared", pattern="^(probability_squared|probability_above_half|weights)$",
        description="with weights w = 1 + P(ground) (003_ Eq. 5): how the least-squares "
        "refinement weighs its inliers. 'probability_squared': (w − 1)² = P(ground)², so "
        "low vegetation inside the inlier band barely pulls the plane; "
        "'probability_above_half': only inliers with P(ground) > 0.5, unweighted; "
        "'weights': w itself (003_ as written; low weeds lift the plane)",
    )


@dataclasses.dataclass(frozen=True, eq=False)
class GroundFit:
    """A fitted ground plane n·p + d = 0 in ``frame``.

    ``normal`` (3,) unit (toward the camera in a camera-frame cloud), ``offset_m`` d;
    ``inliers`` (H, W) bool; ``T_ground_camera`` (4×4) levels the cloud's frame (normal → +z,
    origin on the plane below the frame's origin, y along the viewing direction projected on
    the plane) or None when not ok; ``inlier_ratio`` over valid points; ``rms_residual_m``
    over the inliers; ``trials`` hypotheses drawn; ``angle_to_up_deg`` normal vs expected up.
    """

    ok: bool
    reason: str
    normal: np.ndarray
    offset_m: float
    inliers: np.ndarray
    T_ground_camera: np.ndarray | None
    inlier_ratio: float
    rms_residual_m: float
    n_inliers: int
    trials: int
    angle_to_up_deg: float
    frame: str = "camera"

    @property
    def camera_height_m(self) -> float:
        """Height of the frame's origin (the camera) above the plane, m."""
        return float(self.offset_m)


def up_from_attitude(R_level_camera: np.ndarray) -> np.ndarray:
    """Up (3,) in the camera frame from an IMU attitude R_level_camera (z up when levelled)."""
    R = check_rotation(R_level_camera, "R_level_camera")
    return R.T @ np.array([0.0, 0.0, 1.0])


def levelling_transform(
    normal: np.ndarray, offset_m: float, forward: np.ndarray = (0.0, 0.0, 1.0),
    fallback_forward: np.ndarray = (0.0, -1.0, 0.0),
) -> np.ndarray:
    """T_ground_<frame> (4×4) for the plane n·p + d = 0: z along n, origin at the foot of
    the frame's origin on the plane, y along ``forward`` (camera optical axis by default)
    projected on the plane, or along ``fallback_forward`` (image up) for a nadir camera."""
    n = np.asarray(normal, float)
    R = rotation_between(n, [0.0, 0.0, 1.0])
    f = R @ np.asarray(forward, float)
    if math.hypot(f[0], f[1]) < _MIN_HORIZONTAL:
        f = R @ np.asarray(fallback_forward, float)
    yaw = math.pi / 2.0 - math.atan2(f[1], f[0])
    cz, sz = math.cos(yaw), math.sin(yaw)
    R = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]]) @ R
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = R @ (float(offset_m) * n)  # = −R·foot with foot = −d·n
    return T


def height_above_plane(cloud: Cloud, normal: np.ndarray, offset_m: float) -> np.ndarray:
    """(H, W) float32 signed distance n·p + d, m (NaN where invalid)."""
    r = cloud.xyz.reshape(-1, 3) @ np.asarray(normal, np.float32) + np.float32(offset_m)
    return r.reshape(cloud.shape)


def _failed(cloud: Cloud, reason: str, trials: int = 0) -> GroundFit:
    return GroundFit(
        ok=False, reason=reason, normal=np.full(3, np.nan), offset_m=float("nan"),
        inliers=np.zeros(cloud.shape, bool), T_ground_camera=None, inlier_ratio=0.0,
        rms_residual_m=float("nan"), n_inliers=0, trials=trials, angle_to_up_deg=float("nan"),
        frame=cloud.frame,
    )


def _check_weights(weights: np.ndarray | None, cloud: Cloud) -> np.ndarray | None:
    if weights is None:
        return None
    w = np.asarray(weights)
    if w.shape != cloud.shape:
        raise InputError(f"weights must be (H, W) {cloud.shape} like the cloud, got {w.shape}")
    if not np.issubdtype(w.dtype, np.floating):
        raise InputError(f"weights must be floats (003_: 1 + P(ground)), got {w.dtype}")
    wv = w[cloud.valid]
    if not np.all(np.isfinite(wv)) or np.any(wv < 0):
        raise InputError("weights must be finite and ≥ 0 at the valid points")
    return w.astype(np.float32)


def _refinement_weights(w: np.ndarray | None, mode: str) -> np.ndarray | None:
    """(M,) least-squares weights of the refinement from point weights w = 1 + P(ground)."""
    if w is None or mode == "weights":
        return w
    p = np.clip(w.astype(np.float64) - 1.0, 0.0, 1.0)
    if mode == "probability_squared":
        return p * p
    return (p > _GROUND_PROBABILITY_CUT).astype(np.float64)


def _weighted_plane(pts: np.ndarray, w: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane through (M, 3) points: (normal, centroid); weights summing to
    (almost) nothing fall back to the plain fit."""
    pts = pts.astype(np.float64)
    if w is not None and float(np.sum(w)) <= _MIN_WEIGHT_SUM * pts.shape[0]:
        w = None
    if w is None:
        c = pts.mean(axis=0)
        q = pts - c
        cov = q.T @ q
    else:
        w = w.astype(np.float64)
        c = (w @ pts) / w.sum()
        q = pts - c
        cov = (q * w[:, None]).T @ q
    _, vecs = np.linalg.eigh(cov)
    return vecs[:, 0], c


def fit_ground(
    cloud: Cloud,
    config: GroundConfig | None = None,
    *,
    weights: np.ndarray | None = None,
    up: np.ndarray | None = None,
    rng: np.random.Generator | int | None = 0,
) -> GroundFit:
    """Fit the ground plane of ``cloud``; ``weights`` (H, W) multiply each point's loss
    (003_ Eq. 4–5), ``up`` (3,) overrides ``config.expected_up``, ``rng`` seeds sampling.

    Scene-level failure (too few points, no plane within the normal tolerance, too little
    support) gives ``ok=False`` with a reason, not an exception.
    """
    config = config or GroundConfig()
    if not isinstance(cloud, Cloud):
        raise InputError(f"fit_ground needs a Cloud, got {type(cloud).__name__}")
    w_grid = _check_weights(weights, cloud)
    up_vec = np.asarray(config.expected_up if up is None else up, dtype=np.float64).reshape(-1)
    if up_vec.shape != (3,) or not np.all(np.isfinite(up_vec)) or np.linalg.norm(up_vec) == 0:
        raise InputError(f"up must be a finite non-zero 3-vector, got {up_vec}")
    up_vec /= np.linalg.norm(up_vec)
    gen = np.random.default_rng(rng)

    flat_valid = np.flatnonzero(cloud.valid.ravel())
    n_valid = flat_valid.size
    if n_valid < max(config.min_inliers, _SAMPLE_SIZE):
        return _failed(cloud, f"too few valid points ({n_valid}) to fit a ground plane")
    xyz_flat = cloud.xyz.reshape(-1, 3)
    w_flat = None if w_grid is None else w_grid.ravel()

    def subsample(size: int) -> np.ndarray:
        if n_valid <= size:
            return flat_valid
        return flat_valid[gen.integers(0, n_valid, size)]

    score_idx = subsample(config.score_sample_size)
    centre = xyz_flat[score_idx].astype(np.float64).mean(axis=0)
    Q = (xyz_flat[score_idx] - centre).astype(np.float32)
    wq = None if w_flat is None else w_flat[score_idx]
    # with weights, hypotheses are drawn ∝ weight (guided sampling) and Eq. 5's p is the
    # weighted inlier share, so a heavily weighted minority (soil) is still sampled
    w_cdf = None
    if wq is not None:
        w_cdf = np.cumsum(wq, dtype=np.float64)
        if w_cdf[-1] <= 0:
            return _failed(cloud, "all ground weights are zero")
        w_total = float(w_cdf[-1])
    t = np.float32(config.inlier_distance_m)
    cos_tol = -1.0 if config.max_normal_angle_deg is None else math.cos(
        math.radians(config.max_normal_angle_deg))
    log_fail = math.log(1.0 - config.confidence)

    best_score, best_n, best_d, best_ratio = -np.inf, None, 0.0, 0.0
    trials, needed = 0, config.max_trials
    while trials < needed:
        b = min(config.batch_size, config.max_trials - trials)
        trials += b
        if w_cdf is None:
            tri = gen.integers(0, Q.shape[0], (b, _SAMPLE_SIZE))
        else:
            tri = np.minimum(np.searchsorted(w_cdf, gen.random((b, _SAMPLE_SIZE)) * w_total),
                             Q.shape[0] - 1)
        p1, p2, p3 = Q[tri[:, 0]], Q[tri[:, 1]], Q[tri[:, 2]]
        e1, e2 = p2 - p1, p3 - p1
        nrm = np.cross(e1, e2)
        size = np.linalg.norm(nrm, axis=1)
        scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
        good = size > _DEGENERATE_SINE * scale
        nrm = nrm[good] / size[good, None]
        p1 = p1[good]
        cos_up = nrm @ up_vec.astype(np.float32)
        nrm[cos_up < 0] *= -1.0
        keep = np.abs(cos_up) >= cos_tol
        nrm, p1 = nrm[keep], p1[keep]
        if nrm.shape[0] == 0:
            continue
        d = -np.einsum("ij,ij->i", nrm, p1)
        R = np.abs(Q @ nrm.T + d)  # (S, B) residuals, one matrix product
        inl = R < t
        if config.method == "ransac":
            score = inl.sum(axis=0, dtype=np.float64) if wq is None else wq @ inl
        else:
            loss = np.minimum(R * R, t * t)
            score = -(loss.sum(axis=0, dtype=np.float64) if wq is None else wq @ loss)
        k = int(np.argmax(score))
        if score[k] > best_score:
            best_score, best_n, best_d = float(score[k]), nrm[k].astype(np.float64), float(d[k])
            best_ratio = float(inl[:, k].mean() if wq is None else (wq @ inl[:, k]) / w_total)
            p3_all = best_ratio**_SAMPLE_SIZE
            if p3_all >= 1.0:
                needed = trials
            elif p3_all > 0.0:
                needed = min(config.max_trials, math.ceil(log_fail / math.log(1.0 - p3_all)))
    if best_n is None:
        tol = config.max_normal_angle_deg
        return _failed(cloud, f"no plane hypothesis within {tol}° of the expected up", trials)

    normal, offset = best_n, best_d - float(best_n @ centre)
    mode = config.weighted_refinement
    ref_idx = subsample(config.refine_sample_size)
    P = xyz_flat[ref_idx].astype(np.float64)
    wp = None if w_flat is None else w_flat[ref_idx]
    probability_refine = wp is not None and mode != "weights"
    passes = config.weighted_refine_iterations if probability_refine else config.refine_iterations
    radius = float(np.sqrt(np.mean(np.sum((P - P.mean(axis=0)) ** 2, axis=1)))) if P.size else 0.0
    for _ in range(passes):
        mask = np.abs(P @ normal + offset) < config.inlier_distance_m
        if mask.sum() < _SAMPLE_SIZE:
            break
        n_new, c = _weighted_plane(
            P[mask], None if wp is None else _refinement_weights(wp[mask], mode))
        if n_new @ normal < 0:
            n_new = -n_new
        offset_new = -float(n_new @ c)
        step = abs(offset_new - offset) + radius * float(np.linalg.norm(n_new - normal))
        normal, offset = n_new, offset_new
        if probability_refine and step < config.refine_tolerance_m:
            break

    if passes > 0:  # last pass: least squares on every inlier of the cloud
        full_in = np.abs(xyz_flat @ normal.astype(np.float32) + np.float32(offset)) < t
        if np.count_nonzero(full_in) >= _SAMPLE_SIZE:
            w_in = None if w_flat is None else _refinement_weights(w_flat[full_in], mode)
            n_new, c = _weighted_plane(xyz_flat[full_in], w_in)
            if n_new @ normal < 0:
                n_new = -n_new
            normal, offset = n_new, -float(n_new @ c)
    if cloud.frame == "camera" and offset < 0:  # face the camera (origin on the positive side)
        normal, offset = -normal, -offset
    resid = xyz_flat @ normal.astype(np.float32) + np.float32(offset)
    inliers = (np.abs(resid) < t).reshape(cloud.shape)  # NaN (invalid) compares False
    n_in = int(np.count_nonzero(inliers))
    ratio = n_in / n_valid
    r_in = resid.reshape(cloud.shape)[inliers].astype(np.float64)
    rms = float(np.sqrt(np.mean(r_in * r_in))) if n_in else float("nan")
    angle = math.degrees(math.acos(min(1.0, abs(float(normal @ up_vec)))))
    T = levelling_transform(normal, offset) if config.forward_axis == "optical_axis" else (
        levelling_transform(normal, offset, forward=(0.0, -1.0, 0.0)))
    ok, reason = True, ""
    if n_in < config.min_inliers or ratio < config.min_inlier_ratio:
        ok = False
        reason = (f"ground plane has too little support: {n_in} inliers, {ratio:.1%} of valid "
                  f"points (needs {config.min_inliers} and {config.min_inlier_ratio:.0%})")
    return GroundFit(
        ok=ok, reason=reason, normal=normal, offset_m=float(offset), inliers=inliers,
        T_ground_camera=T if ok else None, inlier_ratio=ratio, rms_residual_m=rms,
        n_inliers=n_in, trials=trials, angle_to_up_deg=angle, frame=cloud.frame,
    )
