"""Planting-row prior: crops stand on straight rows, so a "crop" far from every row is not.

Rows are fitted to the stems the classifier calls crop, in the ground plane: every pair of
crop stems proposes a line (the few crops of one frame make this exhaustive, so no random
sampling), the line holding the most crops within ``row_tolerance_m`` (ties: the least
summed distance) is refined by least squares on those crops and taken as a row; its crops
are removed and further rows are fitted while ``min_row_crops`` remain on one line. With
fewer crops than that in the frame there is no row and nothing is rejected.

Along a row, transplanted crops stand at the planting distance (003_ §2: 0.3 m); the
intra-row weeder that 003_ cites (Tillett et al. 2008) matches plants to that grid.
:func:`planting_grid_stems` fuses each crop's stem with the grid its row's other crops put
it on.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cropsight.errors import InputError
from cropsight.weeding.config import PlantingPriorConfig

__all__ = ["CropRows", "fit_crop_rows", "beyond_row_ends", "planting_grid_stems"]


@dataclasses.dataclass(frozen=True, eq=False)
class CropRows:
    """Rows fitted to crop stems: ``points_m`` (R, 2) a point on each row and
    ``directions`` (R, 2) unit, ground frame; ``row_of`` (K,) row index per stem (−1 =
    none); ``distance_m`` (K,) distance to the nearest row (inf without rows);
    ``on_row`` (K,) bool within ``row_tolerance_m`` (all True without rows)."""

    points_m: np.ndarray
    directions: np.ndarray
    row_of: np.ndarray
    distance_m: np.ndarray
    on_row: np.ndarray

    @property
    def count(self) -> int:
        return int(self.points_m.shape[0])


def _line_distances(xy: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    d = xy - point
    return np.abs(d[:, 0] * direction[1] - d[:, 1] * direction[0])


def fit_crop_rows(stems_xy_m: np.ndarray, config: PlantingPriorConfig | None = None
                  ) -> CropRows:
    """Straight rows through (K, 2) ground-frame crop stems (m); NaN stems take no part."""
    cfg = config if config is not None else PlantingPriorConfig()
    xy = np.asarray(stems_xy_m, np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise InputError(f"stems must be (K, 2) ground x, y in m, got shape {xy.shape}")
    k = xy.shape[0]
    finite = np.isfinite(xy).all(axis=1)
    free = finite.copy()
    points, dirs = [], []
    row_of = np.full(k, -1)
    while free.sum() >= cfg.min_row_crops and len(points) < cfg.max_rows:
        idx = np.flatnonzero(free)
        i, j = np.triu_indices(idx.size, 1)
        a, b = xy[idx[i]], xy[idx[j]]
        span = b - a
        length = np.hypot(span[:, 0], span[:, 1])
        ok = length > 0
        if not ok.any():
            break
        a, u = a[ok], span[ok] / length[ok, None]
        # (pairs, free stems) distances of every free stem to every pair's line
        d = xy[idx][None, :, :] - a[:, None, :]
        dist = np.abs(d[..., 0] * u[:, None, 1] - d[..., 1] * u[:, None, 0])
        inl = dist <= cfg.row_tolerance_m
        score = inl.sum(axis=1) - np.where(inl, dist, 0).sum(axis=1) / (
            cfg.row_tolerance_m * (idx.size + 1))
        best = int(np.argmax(score))
        members = idx[inl[best]]
        if members.size < cfg.min_row_crops:
            break
        centre = xy[members].mean(axis=0)
        _, _, vt = np.linalg.svd(xy[members] - centre, full_matrices=False)
        direction = vt[0] / np.linalg.norm(vt[0])
        dist_all = _line_distances(xy[idx], centre, direction)
        members = idx[dist_all <= cfg.row_tolerance_m]
        if members.size < cfg.min_row_crops:
            break
        row_of[members] = len(points)
        free[members] = False
        points.append(centre)
        dirs.append(direction)
    if not points:
        return CropRows(np.zeros((0, 2)), np.zeros((0, 2)), row_of, np.full(k, np.inf),
                        np.ones(k, bool))
    P, D = np.asarray(points), np.asarray(dirs)
    dist = np.stack([_line_distances(np.nan_to_num(xy), p, d) for p, d in zip(P, D,
                                                                               strict=True)], 1)
    nearest = dist.min(axis=1)
    nearest[~finite] = np.inf
    return CropRows(P, D, row_of, nearest, nearest <= cfg.row_tolerance_m)


def beyond_row_ends(labels: np.ndarray, ground_xy_m: np.ndarray, stems_xy_m: np.ndarray,
                    is_crop: np.ndarray, config: PlantingPriorConfig | None = None
                    ) -> np.ndarray:
    """(H, W) bool: the pixels of each row's first and last crop that lie nearer to where
    the row's next plant stands (one median stem gap beyond, along the row) than to the
    crop's own stem: the leaves of a neighbour the view shows without its stem.

    Args:
        labels: (H, W) int32 plant k + 1 (0 = none), K plants; ground_xy_m: (H, W, 2)
            ground-frame x, y of each pixel, m (NaN = none); stems_xy_m: (K, 2) stems, m;
        is_crop: (K,) bool; config: the row fit (rows of at least ``min_row_crops``).

    Crops stand on rows at a planting distance, so past the end of the row in view the
    next plant stands a stem gap further on; where the end crop's canopy meets it, its
    leaves join the end crop (no crown of their own is in view) and pull its stem outward.
    """
    cfg = config if config is not None else PlantingPriorConfig()
    lab = np.asarray(labels)
    xy = np.asarray(ground_xy_m, np.float64)
    stems = np.asarray(stems_xy_m, np.float64)
    crop = np.asarray(is_crop, bool)
    if xy.shape != lab.shape + (2,) or stems.shape != (crop.size, 2):
        raise InputError(f"labels {lab.shape}, pixel ground xy {xy.shape}, stems "
                         f"{stems.shape} and is_crop {crop.shape} do not match")
    out = np.zeros(lab.shape, bool)
    idx = np.flatnonzero(crop & np.isfinite(stems).all(axis=1))
    if idx.size < cfg.min_row_crops:
        return out
    rows = fit_crop_rows(stems[idx], cfg)
    for r in range(rows.count):
        members = idx[rows.row_of == r]
        if members.size < cfg.min_row_crops:
            continue
        u = rows.directions[r]
        t = (stems[members] - rows.points_m[r]) @ u
        order = np.argsort(t)
        gap = float(np.median(np.diff(t[order])))
        if not gap > 0:
            continue
        for end, sign in ((members[order[0]], -1.0), (members[order[-1]], 1.0)):
            nxt = stems[end] + sign * gap * u
            on = lab == end + 1
            p = xy[on]
            with np.errstate(invalid="ignore"):
                nearer = np.hypot(*(p - nxt).T) < np.hypot(*(p - stems[end]).T)
            out[on] = nearer
    return out


def planting_grid_stems(stems_xy_m: np.ndarray, is_crop: np.ndarray, stem_sigma_m: np.ndarray,
                        config: PlantingPriorConfig | None = None) -> np.ndarray:
    """(K, 2) ground-frame stems (m) with each row's crop stems fused with its planting
    grid; weeds, crops off every row and rows that do not keep the planting distance are
    returned unchanged.

    Args:
        stems_xy_m: (K, 2) ground-frame x, y, m (NaN = none); is_crop: (K,) bool;
        stem_sigma_m: (K,) standard error of each stem estimate, m; config: the row fit,
            ``plant_spacing_m`` (None: nothing changes), ``plant_jitter_m``,
            ``grid_outlier_sigmas`` and ``grid_spacing_tolerance``.

    Per row (at least ``min_row_crops`` crops): a crop's position along the row is
    ``a + k · spacing`` (k its place in the row, counting missing plants) plus planting
    jitter, its estimate adds the stem error. The offset ``a`` is the weighted mean, by
    iteratively reweighted least squares with Tukey's biweight on the residuals in units
    of sqrt(jitter² + σ²) (a stem whose crown held a neighbour's leaves is an outlier and
    is then placed by the others); each stem's posterior along the row and across it (the
    row line, from the same crops) then weighs the estimate (robust weight / σ²) against
    the grid (1 / jitter²). A row with more than one outlier or fewer than
    ``min_row_crops`` inliers, or whose gap fitted freely to the inliers differs from
    ``plant_spacing_m`` by more than ``grid_outlier_sigmas`` of its standard error or by
    more than ``grid_spacing_tolerance`` of the spacing, is left as it is (it keeps another
    spacing: three or four crops in view cannot tell 0.35 m from 0.3 m by their scatter
    alone).
    """
    cfg = config if config is not None else PlantingPriorConfig()
    stems = np.asarray(stems_xy_m, np.float64)
    crop = np.asarray(is_crop, bool)
    sig = np.asarray(stem_sigma_m, np.float64)
    if stems.ndim != 2 or stems.shape[1] != 2 or crop.shape != (stems.shape[0],) or (
            sig.shape != crop.shape):
        raise InputError(f"stems must be (K, 2) ground m with (K,) is_crop and stem_sigma_m,"
                         f" got {stems.shape}, {crop.shape} and {sig.shape}")
    if np.any(sig[crop] <= 0):
        raise InputError("stem_sigma_m must be positive metres")
    out = stems.copy()
    g = cfg.plant_spacing_m
    idx = np.flatnonzero(crop & np.isfinite(stems).all(axis=1))
    if g is None or idx.size < cfg.min_row_crops:
        return out
    rows = fit_crop_rows(stems[idx], cfg)
    jit2 = cfg.plant_jitter_m ** 2
    c_t = cfg.grid_outlier_sigmas
    for r in range(rows.count):
        members = idx[rows.row_of == r]
        if members.size < cfg.min_row_crops:
            continue
        u = rows.directions[r]
        across = np.array([-u[1], u[0]])
        t = (stems[members] - rows.points_m[r]) @ u
        lat = (stems[members] - rows.points_m[r]) @ across
        order = np.argsort(t)
        members, t, lat = members[order], t[order], lat[order]
        # place in the row: a gap of about n spacings skips n − 1 missing plants
        k = np.concatenate([[0.0], np.cumsum(np.maximum(1.0, np.rint(np.diff(t) / g)))])
        s2 = sig[members] ** 2
        scale = np.sqrt(jit2 + s2)
        w = np.ones(members.size)
        for _ in range(20):
            var = jit2 + s2 / np.maximum(w, 1e-9)
            a = np.sum((t - g * k) / var) / np.sum(1.0 / var)
            z = (t - a - g * k) / scale
            w_new = np.where(np.abs(z) < c_t, (1.0 - (z / c_t) ** 2) ** 2, 0.0)
            if np.allclose(w_new, w, atol=1e-6):
                break
            w = w_new
        inl = w > 0
        if inl.sum() < max(cfg.min_row_crops, members.size - 1):
            continue  # more than one stem off the grid: the row keeps another spacing
        # the inliers' own gap must agree with the configured spacing
        vi = jit2 + s2[inl] / w[inl]
        A = np.stack([np.ones(int(inl.sum())), k[inl]], axis=1) / np.sqrt(vi)[:, None]
        coef, *_ = np.linalg.lstsq(A, t[inl] / np.sqrt(vi), rcond=None)
        cov = np.linalg.pinv(A.T @ A)
        if not np.isfinite(coef[1]) or abs(coef[1] - g) > min(
                c_t * np.sqrt(max(cov[1, 1], 0)), cfg.grid_spacing_tolerance * g):
            continue
        w_est = np.maximum(w, 1e-9) / s2
        w_grid = 1.0 / jit2
        t_post = (t * w_est + (a + g * k) * w_grid) / (w_est + w_grid)
        lat_post = lat * w_est / (w_est + w_grid)
        out[members] = rows.points_m[r] + t_post[:, None] * u + lat_post[:, None] * across
    return out
