"""Planting-row prior: crops stand on straight rows, so a "crop" far from every row is not.

Rows are fitted to the stems the classifier calls crop, in the ground plane: every pair of
crop stems proposes a line (the few crops of one frame make this exhaustive, so no random
sampling), the line holding the most crops within ``row_tolerance_m`` (ties: the least
summed distance) is refined by least squares on those crops and taken as a row; its crops
are removed and further rows are fitted while ``min_row_crops`` remain on one line. With
fewer crops than that in the frame there is no row and nothing is rejected.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cropsight.errors import InputError
from cropsight.weeding.config import PlantingPriorConfig

__all__ = ["CropRows", "fit_crop_rows"]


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
