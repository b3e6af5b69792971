"""Stem positions: pixel → ground frame (mm), → tool frame after latency; IRLS refinement.

The refinement is 003_ §3.5: primary veins point at the stem, so the stem is the point
nearest (in the weighted least-squares sense, Eq. 9) to the lines through the vein
segments, weighted by length × joint support (Eq. 8), with segments farther than mean +
k·std from the current centre switched off (and back on) until the centre converges.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import cv2
import numpy as np
from scipy.special import erfcx

from cropsight.camera.intrinsics import Intrinsics
from cropsight.cloud import GroundFit
from cropsight.errors import InputError
from cropsight.weeding.config import StemRefineConfig, ToolConfig

__all__ = [
    "footprint_stems",
    "canopy_top_stems",
    "view_distance",
    "truncated_crown_stems",
    "crown_spreads",
    "crown_points",
    "CrownPoints",
    "stems_to_ground",
    "ground_to_pixels",
    "ground_to_tool",
    "segment_weights",
    "IrlsCentre",
    "irls_centre",
]


def footprint_stems(
    labels: np.ndarray, xyz_camera: np.ndarray, valid: np.ndarray, count: int,
    ground: GroundFit, camera: Intrinsics,
) -> tuple[np.ndarray, np.ndarray]:
    """Stems at the centroid of each plant's footprint on the ground (an orthographic top view).

    Args:
        labels: (H, W) int32 plant k + 1 (0 = none); xyz_camera: (H, W, 3) float32 m;
        valid: (H, W) bool; count: K plants; ground: a successful fit; camera: intrinsics.

    Each plant point is dropped along the ground normal onto the plane and weighted by the
    ground area its pixel covers (∝ z²), so the canopy's height does not shift the stem:
    a canopy centre seen at height h and lateral distance X from the camera lies
    X·h / (H − h) beyond its stem along the viewing ray (35 mm for X = 0.3 m, h = 0.1 m,
    H = 0.95 m), which is what a ray through a raised canopy's image centroid gets wrong.
    Only the visible surface counts, so a domed canopy off the optical axis (whose far
    side is hidden) comes out shifted toward the camera (9 mm for a 0.1 m × 50 mm cap
    0.3 m off axis), where its image centroid, set by the rim on the soil, is exact.
    Returns (K, 3) ground-frame m (z = 0) and (K, 2) pixels (u, v) of those stems; NaN for
    a plant without a valid point.
    """
    if not ground.ok or ground.T_ground_camera is None:
        raise InputError("footprint_stems needs a successful ground fit")
    if labels.shape != valid.shape or xyz_camera.shape != labels.shape + (3,):
        raise InputError(f"labels {labels.shape}, valid {valid.shape} and xyz "
                         f"{xyz_camera.shape} must describe the same (H, W) grid")
    T = np.asarray(ground.T_ground_camera, np.float64)
    sel = valid & (labels > 0)
    ids = labels[sel]
    p = xyz_camera[sel].astype(np.float64)
    w = p[:, 2] * p[:, 2]
    g = p @ T[:3, :3].T + T[:3, 3]
    total = np.bincount(ids, w, minlength=count + 1)[1:count + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.bincount(ids, w * g[:, 0], minlength=count + 1)[1:count + 1] / total
        y = np.bincount(ids, w * g[:, 1], minlength=count + 1)[1:count + 1] / total
    stems_g = np.stack([x, y, np.zeros(count)], axis=1)
    stems_g[total <= 0] = np.nan
    T_cg = np.linalg.inv(T)
    pc = stems_g @ T_cg[:3, :3].T + T_cg[:3, 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        uv = np.stack([camera.fx * pc[:, 0] / pc[:, 2] + camera.cx,
                       camera.fy * pc[:, 1] / pc[:, 2] + camera.cy], axis=1)
    return stems_g, uv


def canopy_top_stems(
    labels: np.ndarray, xyz_camera: np.ndarray, valid: np.ndarray, count: int,
    ground: GroundFit, camera: Intrinsics, top_share: float, height_power: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Stems under the top of each plant: the footprint centroid of its highest points.

    Args:
        labels: (H, W) int32 plant k + 1 (0 = none); xyz_camera: (H, W, 3) float32 m;
        valid: (H, W) bool; count: K plants; ground: a successful fit; camera: intrinsics;
        top_share: share (0, 1] of each plant's points, highest above the plane, that count;
        height_power: each kept point also weighs its height above the plane to this power
            (heights floored at 1 mm; 0 = not at all), so the highest leaves count most.

    A rosette's youngest leaves stand highest and closest to the stem, so the crown of the
    canopy sits over the stem while the long, low outer leaves (and the side the camera
    cannot see) spread unevenly around it. Each kept point is dropped onto the plane and
    weighted by its pixel's ground area (∝ z²) as in :func:`footprint_stems`; with
    ``top_share = 1`` the two are the same. Returns (K, 3) ground-frame m (z = 0) and (K, 2)
    pixels (u, v); NaN for a plant without a valid point.
    """
    T, ids, g, w, _, _ = _top_points(labels, xyz_camera, valid, count, ground, top_share,
                                     "canopy_top_stems", height_power)
    stems_g = _weighted_centres(ids, g, w, count)
    return stems_g, ground_to_pixels(stems_g, T, camera)


class CrownPoints(NamedTuple):
    """The crown points of :func:`crown_points`: ``T_ground_camera`` (4, 4) and, per point,
    ``ids`` plant id, ``ground_m`` (N, 3) ground-frame xyz, ``weights``, ``rows``, ``cols``."""

    T_ground_camera: np.ndarray
    ids: np.ndarray
    ground_m: np.ndarray
    weights: np.ndarray
    rows: np.ndarray
    cols: np.ndarray


def crown_points(labels: np.ndarray, xyz_camera: np.ndarray, valid: np.ndarray, count: int,
                 ground: GroundFit, top_share: float, height_power: float = 0.0,
                 caller: str = "crown_points") -> CrownPoints:
    """The crown of each plant: its highest ``top_share`` of valid points, weighted by
    pixel ground area (∝ z²) times the height above the plane (floored at 1 mm) to
    ``height_power``; arguments as for :func:`canopy_top_stems`. Compute once and hand to
    :func:`crown_spreads` and :func:`truncated_crown_stems` of the same labels."""
    return CrownPoints(*_top_points(labels, xyz_camera, valid, count, ground, top_share,
                                    caller, height_power))


def _top_points(labels, xyz_camera, valid, count, ground, top_share, caller, height_power=0.0):
    """The highest ``top_share`` of each plant's valid points: T_ground_camera (4, 4) and,
    per point, plant id, ground-frame xyz (m), weight (pixel ground area ∝ z², times the
    height above the plane, floored at 1 mm, to ``height_power``), row, col."""
    if not 0 < top_share <= 1:
        raise InputError(f"top_share must be in (0, 1], got {top_share}")
    if not (math.isfinite(height_power) and height_power >= 0):
        raise InputError(f"height_power must be finite and >= 0, got {height_power}")
    if not ground.ok or ground.T_ground_camera is None:
        raise InputError(f"{caller} needs a successful ground fit")
    if labels.shape != valid.shape or xyz_camera.shape != labels.shape + (3,):
        raise InputError(f"labels {labels.shape}, valid {valid.shape} and xyz "
                         f"{xyz_camera.shape} must describe the same (H, W) grid")
    T = np.asarray(ground.T_ground_camera, np.float64)
    sel = valid & (labels > 0) & (labels <= count)
    rr, cc = np.nonzero(sel)
    ids = labels[rr, cc]
    p = xyz_camera[rr, cc].astype(np.float64)
    g = p @ T[:3, :3].T + T[:3, 3]
    # rank of each point's height within its plant (ascending), then keep the top share
    order = np.lexsort((g[:, 2], ids))
    n = np.bincount(ids, minlength=count + 1)
    start = np.concatenate([[0], np.cumsum(n)[:-1]])
    rank = np.empty(ids.size, np.int64)
    rank[order] = np.arange(ids.size) - start[ids[order]]
    keep = rank >= np.floor((1.0 - top_share) * n[ids])
    w = p[keep, 2] * p[keep, 2]
    if height_power:
        w = w * np.maximum(g[keep, 2], _HEIGHT_FLOOR_M) ** height_power
    return T, ids[keep], g[keep], w, rr[keep], cc[keep]


_HEIGHT_FLOOR_M = 1e-3  # height weights: points at or below the plane count as 1 mm high


def _weighted_centres(ids: np.ndarray, g: np.ndarray, w: np.ndarray, count: int) -> np.ndarray:
    """(K, 3) weighted ground (x, y, 0) centroid of plants 1..K (NaN without a point)."""
    total = np.bincount(ids, w, minlength=count + 1)[1:count + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.bincount(ids, w * g[:, 0], minlength=count + 1)[1:count + 1] / total
        y = np.bincount(ids, w * g[:, 1], minlength=count + 1)[1:count + 1] / total
    stems_g = np.stack([x, y, np.zeros(count)], axis=1)
    stems_g[~(total > 0)] = np.nan
    return stems_g


def view_distance(view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each pixel to the edge of the view and the outward direction there.

    Args:
        view: (H, W) bool, where the sensor measures (inside the image border and, when
            used, the usable-area circle).

    Returns (H, W) float32 distance to the nearest pixel outside ``view`` (px; the image
    border counts as outside) and (H, W, 2) float32 unit (u, v) direction toward that edge
    (minus the distance gradient; zero where it vanishes).
    """
    if view.ndim != 2 or view.dtype != bool:
        raise InputError(f"view must be an (H, W) bool mask, got {view.dtype} {view.shape}")
    inside = view.copy()
    inside[0, :] = inside[-1, :] = inside[:, 0] = inside[:, -1] = False
    dist = cv2.distanceTransform(inside.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    gu = cv2.Sobel(dist, cv2.CV_32F, 1, 0, ksize=3)
    gv = cv2.Sobel(dist, cv2.CV_32F, 0, 1, ksize=3)
    norm = np.hypot(gu, gv)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(norm[..., None] > 0, -np.stack([gu, gv], axis=-1) / norm[..., None], 0)
    return dist, out.astype(np.float32)


def truncated_crown_stems(
    labels: np.ndarray, xyz_camera: np.ndarray, valid: np.ndarray, count: int,
    ground: GroundFit, camera: Intrinsics, top_share: float,
    view_dist_px: np.ndarray, view_out: np.ndarray, reach_sigmas: float = 3.0,
    iterations: int = 16, height_power: float = 0.0, spread_floor_m: np.ndarray | None = None,
    points: CrownPoints | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Crown stems (:func:`canopy_top_stems`) that account for the view cutting the crown.

    Args:
        labels, xyz_camera, valid, count, ground, camera, top_share: as for
            :func:`canopy_top_stems`; view_dist_px, view_out: (H, W) distance to the view's
            edge (px) and (H, W, 2) outward unit direction from :func:`view_distance`;
        reach_sigmas: plants whose crown comes closer to the edge than this × its spread
            get the truncated fit (the others keep the plain centroid, which it equals
            there); iterations: safeguarded Newton steps of the fit (a step that leaves the
            bracket of the root is a bisection: 16 leave under 0.05 mm);
        height_power: as for :func:`canopy_top_stems` (the points' weights in the fit);
        spread_floor_m: (K,) least σ of each plant's crown, m (NaN or 0 = none): a crown
            that the view cuts near its middle shows only its narrow inner side, whose
            spread along the edge is less than the crown's (a compact crown is no normal),
            and with too small a σ the fit moves the stem too little; see
            :func:`crown_spreads` for the spread of the plants seen whole;
        points: :func:`crown_points` of the same labels, top_share and height_power, when
            the caller has them already (:func:`crown_spreads` took them).

    A crown near the edge of the view is only seen on its inner side: a point at height z
    is in view only up to the edge of the view at z, which for a tall plant near the image
    border passes a few centimetres beyond the stem (parallax: the edge at height z lies
    z/H nearer the optical axis than on the soil), so the centroid of the visible crown is
    pulled inward. Each crown is modelled as an isotropic normal spread about the stem:
    its σ is measured along the edge (fully seen), and the stem's position across the edge
    is the maximum-likelihood mean of a normal truncated, for each point, at that point's
    own distance to the edge at its depth (dist_px · z / fx). The log-likelihood is
    concave in the mean (a sum of exponential-family terms), so Newton's method on its
    derivative, kept inside a bracket of the root, finds it; all cut crowns at once.
    Returns (K, 3) ground-frame m (z = 0) and (K, 2) pixels (u, v); NaN for a plant
    without a valid point.
    """
    if view_dist_px.shape != labels.shape or view_out.shape != labels.shape + (2,):
        raise InputError(f"view distance {view_dist_px.shape} and direction {view_out.shape} "
                         f"must describe the labels' (H, W) = {labels.shape} grid")
    T, ids, g, w, rr, cc = points if points is not None else crown_points(
        labels, xyz_camera, valid, count, ground, top_share, height_power,
        "truncated_crown_stems")
    stems_g = _weighted_centres(ids, g, w, count)
    if ids.size == 0:
        return stems_g, ground_to_pixels(stems_g, T, camera)
    m = count + 1
    z = xyz_camera[rr, cc, 2].astype(np.float64)
    centre = np.vstack([np.zeros((1, 3)), stems_g])  # row = plant id
    d = g[:, :2] - centre[ids, :2]
    total = np.bincount(ids, w, m)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = np.sqrt(np.bincount(ids, w * np.einsum("ij,ij->i", d, d), m) / total / 2)
    margin = view_dist_px[rr, cc] * z / camera.fx  # to the view's edge at depth z, m
    near = margin < reach_sigmas * spread[ids]
    fit = np.bincount(ids[near], minlength=m) > 0
    fit &= spread > 0
    pick = fit[ids]
    if not pick.any():
        return stems_g, ground_to_pixels(stems_g, T, camera)
    ids, d, w, margin, z, near = ids[pick], d[pick], w[pick], margin[pick], z[pick], near[pick]
    rr, cc = rr[pick], cc[pick]
    # outward direction across the edge on the ground: the mean image direction at the
    # plant's near points, stepped at their mean depth and turned by the camera rotation
    wn = np.where(near, w, 0.0)
    wsum = np.bincount(ids, wn, m)
    with np.errstate(invalid="ignore", divide="ignore"):
        ou = np.bincount(ids, wn * view_out[rr, cc, 0], m) / wsum
        ov = np.bincount(ids, wn * view_out[rr, cc, 1], m) / wsum
        zc = np.bincount(ids, wn * z, m) / wsum
    step = np.stack([ou / camera.fx * zc, ov / camera.fy * zc, np.zeros(m)], axis=1)
    normal = step @ T[:2, :3].T
    length = np.hypot(normal[:, 0], normal[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = normal / length[:, None]
    n_pt = normal[ids]
    xn = d[:, 0] * n_pt[:, 0] + d[:, 1] * n_pt[:, 1]  # centred: weighted mean 0
    xt = d[:, 1] * n_pt[:, 0] - d[:, 0] * n_pt[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        sigma = np.sqrt(np.bincount(ids, w * xt * xt, m) / total)
    if spread_floor_m is not None:
        floor = np.asarray(spread_floor_m, np.float64).ravel()
        if floor.size != count:
            raise InputError(f"spread_floor_m must hold one σ per plant ({count}), got "
                             f"{floor.size}")
        sigma = np.fmax(sigma, np.concatenate([[0.0], np.where(floor > 0, floor, 0.0)]))
    ok = fit & (length > 0) & (sigma > 0)
    sig = np.where(ok, sigma, 1.0)[ids]
    b = xn + margin  # each point's truncation across the edge
    lo = np.full(m, np.inf)
    hi = np.full(m, -np.inf)
    np.minimum.at(lo, ids, xn)
    np.maximum.at(hi, ids, b)
    lo, hi = np.where(ok, lo - sigma, 0.0), np.where(ok, hi + sigma, 0.0)
    root_2_over_pi, inv_root_2 = math.sqrt(2 / math.pi), -1 / math.sqrt(2)
    mu = np.clip(np.zeros(m), lo, hi)  # start at the plain centroid
    for _ in range(iterations):  # safeguarded Newton on the decreasing score, per plant
        beta = (b - mu[ids]) / sig
        mills = root_2_over_pi / erfcx(inv_root_2 * beta)  # φ(β) / Φ(β), stable
        score = np.bincount(ids, w * ((xn - mu[ids]) / sig + mills), m)
        slope = -np.bincount(ids, w * (1 - mills * (beta + mills)), m) / np.where(ok, sigma, 1)
        up = score > 0
        lo, hi = np.where(up, mu, lo), np.where(up, hi, mu)
        with np.errstate(invalid="ignore", divide="ignore"):
            step = mu - score / slope
        inside = np.isfinite(step) & (step > lo) & (step < hi)
        mu = np.where(inside, step, 0.5 * (lo + hi))
    shift = np.where(ok, mu, 0.0)[1:]
    moved = ok[1:]
    stems_g[moved, :2] += shift[moved, None] * normal[1:][moved, :2]
    return stems_g, ground_to_pixels(stems_g, T, camera)


def crown_spreads(
    labels: np.ndarray, xyz_camera: np.ndarray, valid: np.ndarray, count: int,
    ground: GroundFit, top_share: float, height_power: float = 0.0,
    points: CrownPoints | None = None,
) -> np.ndarray:
    """(K,) isotropic spread σ of each plant's crown on the ground, m (NaN without points):
    the root of half the weighted mean squared distance of the crown points of
    :func:`canopy_top_stems` (same ``top_share`` and ``height_power``) from their centroid.
    ``points``: :func:`crown_points` of the same arguments, when the caller has them.
    """
    _, ids, g, w, _, _ = points if points is not None else crown_points(
        labels, xyz_camera, valid, count, ground, top_share, height_power, "crown_spreads")
    c = _weighted_centres(ids, g, w, count)
    m = count + 1
    centre = np.vstack([np.zeros((1, 3)), c])
    d = g[:, :2] - centre[ids, :2]
    total = np.bincount(ids, w, m)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.sqrt(np.bincount(ids, w * np.einsum("ij,ij->i", d, d), m) / total / 2)[1:]
    return np.where(total[1:] > 0, out, np.nan)


def ground_to_pixels(stems_g: np.ndarray, T_ground_camera: np.ndarray, camera: Intrinsics
                      ) -> np.ndarray:
    """(K, 3) ground-frame m → (K, 2) pixels (u, v), pinhole (the inverse of
    :func:`stems_to_ground` for points on the plane)."""
    T_cg = np.linalg.inv(T_ground_camera)
    pc = stems_g @ T_cg[:3, :3].T + T_cg[:3, 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.stack([camera.fx * pc[:, 0] / pc[:, 2] + camera.cx,
                         camera.fy * pc[:, 1] / pc[:, 2] + camera.cy], axis=1)


def stems_to_ground(stems_px: np.ndarray, camera: Intrinsics, ground: GroundFit) -> np.ndarray:
    """(K, 2) pixels (u, v) → (K, 3) ground-frame metres: each ray meets the fitted plane.

    For the pixel of a stem base (e.g. from :func:`footprint_stems`). The ray through a
    canopy's image centre meets the plane beyond the stem (parallax of the canopy height).
    """
    if not ground.ok or ground.T_ground_camera is None:
        raise InputError("stems_to_ground needs a successful ground fit")
    uv = np.asarray(stems_px, np.float64).reshape(-1, 2)
    rays = np.stack(
        [(uv[:, 0] - camera.cx) / camera.fx, (uv[:, 1] - camera.cy) / camera.fy,
         np.ones(len(uv))], axis=1)
    n = np.asarray(ground.normal, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = -ground.offset_m / (rays @ n)
    p_cam = rays * z[:, None]
    T = ground.T_ground_camera
    return p_cam @ T[:3, :3].T + T[:3, 3]


def ground_to_tool(points_ground_m: np.ndarray, tool: ToolConfig | None = None) -> np.ndarray:
    """(K, 3) ground-frame m → (K, 3) tool-frame m when the tool acts, ``latency_s`` later.

    The machine moves ``speed_mps × latency_s`` along +y meanwhile, so a plant's position
    relative to the tool moves that much along −y.
    """
    cfg = tool if tool is not None else ToolConfig()
    p = np.asarray(points_ground_m, np.float64).reshape(-1, 3)
    shift = np.array([0.0, cfg.speed_mps * cfg.latency_s, 0.0])
    return p - np.asarray(cfg.tool_offset_m) - shift


def segment_weights(lengths_px: np.ndarray, joint_counts: np.ndarray) -> np.ndarray:
    """003_ Eq. 8: length × max(1, 3c) / max(1, 3 c_max) per segment of one leaf."""
    length = np.asarray(lengths_px, np.float64)
    c = np.asarray(joint_counts, np.float64)
    if length.shape != c.shape:
        raise InputError(f"lengths {length.shape} and joint counts {c.shape} must match")
    if c.size == 0:
        return np.zeros(0)
    return length * np.maximum(1.0, 3.0 * c) / max(1.0, 3.0 * float(c.max()))


@dataclasses.dataclass(frozen=True)
class IrlsCentre:
    """Result of :func:`irls_centre`: ``centre_px`` (2,), ``active`` (J,) bool, iterations."""

    ok: bool
    reason: str
    centre_px: np.ndarray
    active: np.ndarray
    iterations: int


def _solve(points, normals, w):
    A = np.einsum("j,ji,jk->ik", w * w, normals, normals)
    b = np.einsum("j,ji,jk,jk->i", w * w, normals, normals, points)
    if abs(np.linalg.det(A)) < 1e-9 * max(1.0, float(np.trace(A)) ** 2):
        return None
    return np.linalg.solve(A, b)


def irls_centre(
    points_px: np.ndarray, directions: np.ndarray, weights: np.ndarray,
    config: StemRefineConfig | None = None,
) -> IrlsCentre:
    """003_ Eq. 9: the point with least weighted squared distance to the active lines.

    Args:
        points_px: (J, 2) a point on each vein line (u, v); directions: (J, 2) its direction;
        weights: (J,) Eq. 8 weights.

    Segments whose distance to the centre exceeds mean + ``outlier_sigmas`` × std of the
    active distances are deactivated for the next iteration (and reactivated when back
    within it). ``ok=False`` when the lines are (nearly) parallel or too few stay active.
    """
    cfg = config if config is not None else StemRefineConfig()
    P = np.asarray(points_px, np.float64).reshape(-1, 2)
    D = np.asarray(directions, np.float64).reshape(-1, 2)
    w = np.asarray(weights, np.float64).ravel()
    if not (P.shape == D.shape and w.size == P.shape[0]):
        raise InputError("points, directions and weights must describe the same J segments")
    norm = np.linalg.norm(D, axis=1)
    if np.any(norm == 0) or not np.all(np.isfinite(P)):
        raise InputError("segment directions must be non-zero and points finite")
    N = np.stack([-D[:, 1], D[:, 0]], axis=1) / norm[:, None]
    active = w > 0
    nan2 = np.full(2, np.nan)
    if active.sum() < cfg.min_segments:
        return IrlsCentre(False, f"{int(active.sum())} weighted segments: too few", nan2,
                          active, 0)
    centre = _solve(P[active], N[active], w[active])
    if centre is None:
        return IrlsCentre(False, "vein lines are parallel: no centre", nan2, active, 0)
    for it in range(1, cfg.max_iterations + 1):
        dist = np.abs(np.einsum("ji,ji->j", N, centre - P))
        ref = dist[active]
        limit = max(ref.mean() + cfg.outlier_sigmas * ref.std(), cfg.tolerance_px)
        new_active = (dist <= limit) & (w > 0)
        if new_active.sum() < cfg.min_segments:
            break
        new_centre = _solve(P[new_active], N[new_active], w[new_active])
        if new_centre is None:
            break
        moved = float(np.hypot(*(new_centre - centre)))
        centre, active = new_centre, new_active
        if moved < cfg.tolerance_px:
            return IrlsCentre(True, "", centre, active, it)
    return IrlsCentre(True, "", centre, active, cfg.max_iterations)
