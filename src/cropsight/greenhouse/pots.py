"""Pots and groups: plant clusters with per-pot heights and positions, and the group height
of a canopy grown together (004_ §1.2: the mean of the highest points of sampled regions)."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from scipy import ndimage

from cropsight.greenhouse.config import HeightConfig, PotConfig
from cropsight.greenhouse.height import (
    RobustField,
    depth_sigma_m,
    effective_sample_count,
    quadratic_peak,
)
from cropsight.greenhouse.result import PlantMeasurement

__all__ = [
    "label_plants",
    "measure_plants",
    "group_height",
    "ground_cells",
    "GroundCells",
    "merge_fragments",
    "typical_plant_diameter_px",
]

_CONNECTIVITY = 8


def label_plants(
    plant: np.ndarray,
    footprint_m2: np.ndarray,
    config: PotConfig,
    split_px: tuple[float, float] | None = None,
    join_px: float = 0.0,
    merge_gap_px: float = 0.0,
    min_half_width_px: float = 0.0,
) -> tuple[np.ndarray, int]:
    """Connected plant clusters (8-connected) with at least ``min_area_m2`` of canopy.

    ``footprint_m2`` (H, W) area each pixel covers at its depth; ``split_px`` (seed spacing,
    seed depth) in pixels splits touching plants (:func:`split_touching`; seeds at least
    ``split_plant_ratio`` of the typical plant diameter apart when set); ``join_px``:
    pixels parted by gaps up to this wide (px) belong to one cluster (connectivity of the
    mask dilated by half the gap; labels stay on the plant pixels); fragments below
    ``fragment_area_ratio`` of the median plant area join the nearest cluster within
    ``merge_gap_px`` (:func:`merge_fragments`); clusters whose deepest pixel lies less than
    ``min_half_width_px`` inside the mask are dropped (strips). Returns (labels (H, W) int32
    with 0 = none and clusters numbered 1..n by size, n).
    """
    grown = plant.view(np.uint8)
    half = int(round(join_px / 2.0))
    if half >= 1:
        grown = cv2.dilate(grown, np.ones((2 * half + 1, 2 * half + 1), np.uint8))
    n, lab = cv2.connectedComponents(grown, connectivity=_CONNECTIVITY, ltype=cv2.CV_32S)
    if half >= 1:
        lab[~plant] = 0
    if n <= 1:
        return np.zeros(plant.shape, np.int32), 0
    weights = np.where(plant, footprint_m2, 0.0).ravel()
    if split_px is not None:
        spacing, depth = split_px
        if config.split_plant_ratio is not None:
            d_px = typical_plant_diameter_px(lab, n, weights, config, plant)
            if np.isfinite(d_px):
                spacing = max(spacing, config.split_plant_ratio * d_px)
        lab, n = split_touching(plant, lab, n, spacing, depth)
    area = np.bincount(lab.ravel(), weights=weights, minlength=n)
    area[0] = 0.0
    if config.fragment_area_ratio > 0.0:
        lab, area = merge_fragments(lab, area, config, merge_gap_px)
    big_enough = area >= max(config.min_area_m2, np.finfo(float).tiny)
    if min_half_width_px > 0.0:
        inside = cv2.distanceTransform((lab > 0).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
        deep = np.bincount(lab[inside >= min_half_width_px], minlength=area.size) > 0
        big_enough &= deep
    keep = np.flatnonzero(big_enough)
    order = keep[np.argsort(-area[keep], kind="stable")]
    remap = np.zeros(n, np.int32)
    remap[order] = np.arange(1, order.size + 1, dtype=np.int32)
    return remap[lab], int(order.size)


def _single_plant_areas(area_m2: np.ndarray, config: PotConfig) -> np.ndarray:
    """Areas (m²) of the clusters 1.. that look like one plant (min_area..max_single)."""
    a = area_m2[1:]
    return a[(a >= config.min_area_m2) & (a <= config.max_single_area_m2) & (a > 0)]


def typical_plant_diameter_px(
    labels: np.ndarray, n: int, footprint_m2: np.ndarray, config: PotConfig,
    plant: np.ndarray | None = None,
) -> float:
    """Equivalent diameter (px) of the median single-plant cluster of ``labels`` (n labels
    incl. 0; ``footprint_m2`` (H·W,) per-pixel area, 0 off the plant; ``plant`` (H, W) bool
    the labelled pixels, to count only those); NaN when none."""
    if plant is not None:
        flat = plant.ravel()
        lab, fp = labels.ravel()[flat], footprint_m2[flat]
    else:
        lab, fp = labels.ravel(), footprint_m2
    count = np.bincount(lab, minlength=n).astype(float)
    area = np.bincount(lab, weights=fp, minlength=n)
    single = (area >= config.min_area_m2) & (area <= config.max_single_area_m2) & (count > 0)
    single[0] = False
    if not single.any():
        return float("nan")
    return float(2.0 * np.sqrt(np.median(count[single]) / np.pi))


def merge_fragments(
    labels: np.ndarray, area_m2: np.ndarray, config: PotConfig, merge_gap_px: float
) -> tuple[np.ndarray, np.ndarray]:
    """Join each fragment (area below ``fragment_area_ratio`` × the median single-plant
    area) to the nearest other cluster when the gap between them is at most
    ``merge_gap_px``; ``area_m2`` (n,) per label (entry 0 ignored). Returns the new
    (labels, areas); fragments with nothing near stay themselves."""
    singles = _single_plant_areas(area_m2, config)
    if singles.size == 0:
        return labels, area_m2
    small = area_m2 < config.fragment_area_ratio * float(np.median(singles))
    small[0] = False
    if not small.any() or small[1:].all():
        return labels, area_m2
    big = (labels > 0) & ~small[labels]
    # nearest big-cluster pixel of every pixel (its index), and the distance to it
    dist, nearest = cv2.distanceTransformWithLabels(
        (~big).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5, labelType=cv2.DIST_LABEL_PIXEL
    )
    owner = np.zeros(int(nearest.max()) + 1, np.int32)
    owner[nearest[big]] = labels[big]
    frag = small[labels]
    f_lab, f_dist, f_owner = labels[frag], dist[frag], owner[nearest[frag]]
    order = np.lexsort((f_dist, f_lab))  # per fragment, its closest pixel first
    f_lab, f_dist, f_owner = f_lab[order], f_dist[order], f_owner[order]
    first = np.flatnonzero(np.r_[True, f_lab[1:] != f_lab[:-1]])
    remap = np.arange(area_m2.size, dtype=np.int32)
    # a gap of g px between pixels is a distance of g + 1
    join = f_dist[first] <= merge_gap_px + 1.0
    remap[f_lab[first][join]] = f_owner[first][join]
    merged = remap[labels]
    area = np.bincount(remap, weights=area_m2, minlength=area_m2.size)
    area[0] = 0.0
    return merged, area


def split_touching(
    plant: np.ndarray, labels: np.ndarray, n: int, min_distance_px: float, min_radius_px: float
) -> tuple[np.ndarray, int]:
    """Split touching plants: per cluster, a watershed of its negated distance transform
    from one seed per distance maximum (a pixel that is the maximum of the cluster's
    distances within ± ``min_distance_px``, at least ``min_radius_px`` inside the mask;
    equal neighbours form one seed). A cluster with fewer than two seeds stays whole; the
    watershed runs on the bounding boxes of the others only. Returns (labels (H, W) int32,
    label count incl. 0)."""
    from skimage.segmentation import watershed

    dist = cv2.distanceTransform(plant.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    md = max(1, int(round(min_distance_px)))
    kernel = np.ones((2 * md + 1, 2 * md + 1), np.uint8)
    out = labels.copy()
    count = n
    for k, sl in enumerate(ndimage.find_objects(labels, n - 1), start=1):
        if sl is None:
            continue
        mine = labels[sl] == k
        d = np.where(mine, dist[sl], np.float32(0.0))
        if float(d.max()) < min_radius_px:
            continue
        local_max = cv2.dilate(d, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        peak = mine & (d >= min_radius_px) & (d >= local_max)
        m, seeds = cv2.connectedComponents(peak.view(np.uint8), connectivity=8,
                                           ltype=cv2.CV_32S)
        if m - 1 < 2:
            continue
        seg = watershed(-d, seeds, mask=mine, connectivity=2)
        remap = np.concatenate([[0, k], np.arange(count, count + m - 2)]).astype(np.int32)
        box = out[sl]
        box[mine] = remap[seg[mine]]
        count += m - 2
    return out, count


@dataclasses.dataclass(frozen=True)
class GroundCells:
    """Square ground cells of side ``cell_m`` over the bench: cell (i, j) covers
    x ∈ [(x0 + i)·cell, …), y ∈ [(y0 + j)·cell, …); ``total`` (ny·nx,) valid pixels per cell
    (counted on a strided grid and scaled by the stride², so an estimate)."""

    cell_m: float
    x0: int
    y0: int
    nx: int
    ny: int
    total: np.ndarray

    def keys(self, xy_m: np.ndarray) -> np.ndarray:
        """(N,) int64 cell index of (N, 2) ground points, −1 outside the grid or NaN."""
        with np.errstate(invalid="ignore"):
            c = np.floor(xy_m / self.cell_m)
        ok = np.isfinite(c).all(axis=1)
        ci = np.where(ok[:, None], c, -1).astype(np.int64) - (self.x0, self.y0)
        ok &= (ci[:, 0] >= 0) & (ci[:, 0] < self.nx) & (ci[:, 1] >= 0) & (ci[:, 1] < self.ny)
        return np.where(ok, ci[:, 1] * self.nx + ci[:, 0], -1)


def ground_cells(
    valid: np.ndarray, xy_m: np.ndarray, cell_m: float, stride_px: int = 1
) -> GroundCells:
    """Cells of side ``cell_m`` m covering the valid pixels, counted on every ``stride_px``-th
    row and column (``xy_m`` (H, W, 2) ground x, y of each pixel, m)."""
    sv, sxy = valid[::stride_px, ::stride_px], xy_m[::stride_px, ::stride_px]
    pts = sxy[sv]
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] == 0:
        return GroundCells(cell_m, 0, 0, 0, 0, np.zeros(0, np.int64))
    c = np.floor(pts / cell_m).astype(np.int64)
    # one cell of margin: full-resolution pixels between the strided ones
    x0, y0 = int(c[:, 0].min()) - 1, int(c[:, 1].min()) - 1
    nx, ny = int(c[:, 0].max()) - x0 + 2, int(c[:, 1].max()) - y0 + 2
    grid = GroundCells(cell_m, x0, y0, nx, ny, np.zeros(nx * ny, np.int64))
    total = np.bincount(grid.keys(pts), minlength=nx * ny) * stride_px * stride_px
    return dataclasses.replace(grid, total=total)


def group_height(
    robust: RobustField,
    valid: np.ndarray,
    xy_m: np.ndarray,
    select: np.ndarray,
    config: PotConfig,
    cells: GroundCells | None = None,
) -> tuple[float, int, np.ndarray]:
    """Mean of the robust maxima of square ground cells (side ``group_cell_m``) whose
    ``select`` share reaches ``group_min_fill_ratio``. ``cells`` reuses :func:`ground_cells`.
    Returns (height m, cells, cell maxima)."""
    use = select & np.isfinite(robust.mean_m)
    if not use.any():
        return float("nan"), 0, np.empty(0)
    if cells is None:
        cells = ground_cells(valid, xy_m, config.group_cell_m)
    sk = cells.keys(xy_m[select & valid])
    sel = np.bincount(sk[sk >= 0], minlength=cells.total.size)
    good = (sel >= config.group_min_fill_ratio * np.maximum(cells.total, 1)) & (sel > 0)
    uk = cells.keys(xy_m[use])
    uv = robust.mean_m[use]
    inside = (uk >= 0) & good[np.maximum(uk, 0)]
    if not inside.any():
        return float("nan"), 0, np.empty(0)
    cell_max = np.full(cells.total.size, -np.inf)
    np.maximum.at(cell_max, uk[inside], uv[inside].astype(float))
    maxima = cell_max[np.isfinite(cell_max)]
    return float(maxima.mean()), int(maxima.size), maxima


def measure_plants(
    height_m: np.ndarray,
    robust: RobustField,
    labels: np.ndarray,
    n: int,
    depth_m: np.ndarray,
    xy_m: np.ndarray,
    footprint_m2: np.ndarray,
    valid: np.ndarray,
    reference_m: float | np.ndarray,
    plane_sigma_m: float,
    scale_px: float,
    height_config: HeightConfig,
    pot_config: PotConfig,
    cells_hint: GroundCells | None = None,
    correlation_px: float = 0.0,
    border_box_px: tuple[int, int, int, int] | None = None,
) -> list[PlantMeasurement]:
    """One :class:`PlantMeasurement` per cluster 1..n: one ``find_objects`` pass, then each
    cluster's reductions on its bounding box only. ``reference_m`` one level (m above the
    bench) or (n,) per cluster. ``scale_px`` maps working pixels to input
    pixels; ``cells_hint`` reuses the frame's :func:`ground_cells`; ``correlation_px`` the
    depth-noise correlation length (working px) the robust σ counts independent samples
    with; ``border_box_px`` (v0, u0, v1, u1) the rectangle clusters were found in (default
    the image): a cluster within ``border_margin_px`` of its edge ``touches_border``."""
    if n == 0:
        return []
    c = height_config.depth_noise_per_m
    cells = cells_hint
    refs = np.broadcast_to(np.asarray(reference_m, float), (n,))
    bv0, bu0, bv1, bu1 = border_box_px or (0, 0, *labels.shape)
    margin = pot_config.border_margin_px
    out = []
    for k, sl in enumerate(ndimage.find_objects(labels, n)):  # one entry per cluster
        if sl is None:
            continue
        ref = float(refs[k])
        v0, u0 = sl[0].start, sl[1].start
        mine = labels[sl] == k + 1
        hb = np.where(mine, height_m[sl], -np.inf)
        hb = np.where(np.isnan(hb), -np.inf, hb)
        rv, ru = np.unravel_index(int(np.argmax(hb)), hb.shape)
        raw = float(hb[rv, ru])
        rv, ru = rv + v0, ru + u0
        z_raw = float(depth_m[rv, ru])
        raw_sigma = float(np.hypot(depth_sigma_m(z_raw, c), plane_sigma_m))
        rb = np.where(mine, robust.mean_m[sl], np.nan)
        rb_ok = np.isfinite(rb)
        if rb_ok.any():
            pv, pu = np.unravel_index(int(np.argmax(np.where(rb_ok, rb, -np.inf))), rb.shape)
            rob = float(rb[pv, pu])
            pv, pu = pv + v0, pu + u0
            sig_z = float(depth_sigma_m(float(depth_m[pv, pu]), c))
            peak, peak_sigma, _ = quadratic_peak(
                height_m, labels, k + 1, pv, pu, robust.window_px // 2, sig_z, correlation_px
            )
            if np.isfinite(peak):
                h_rob, rob_sigma = peak - ref, float(np.hypot(peak_sigma, plane_sigma_m))
            else:  # too few points for the quadric: the neighbourhood mean
                n_eff = effective_sample_count(float(robust.count[pv, pu]), correlation_px)
                rob_sigma = float(np.hypot(sig_z / np.sqrt(n_eff), plane_sigma_m))
                h_rob = rob - ref
        else:  # cluster thinner than the neighbourhood: fall back to the raw maximum
            pv, pu = rv, ru
            rob_sigma, h_rob = raw_sigma, raw - ref
        area = float(footprint_m2[sl][mine].sum())
        xyb = xy_m[sl][mine]
        vu = np.nonzero(mine)
        is_group = bool(area > pot_config.max_single_area_m2)
        g_h, g_n = float("nan"), 0
        if is_group:
            if cells is None:
                cells = ground_cells(valid, xy_m, pot_config.group_cell_m,
                                     pot_config.cell_count_stride_px)
            box = RobustField(robust.mean_m[sl], robust.count[sl], robust.window_px)
            g, g_n, _ = group_height(box, valid[sl], xy_m[sl], mine, pot_config, cells)
            g_h = g - ref
        out.append(
            PlantMeasurement(
                id=k + 1,
                x_m=float(np.mean(xyb[:, 0])),
                y_m=float(np.mean(xyb[:, 1])),
                height_m=float(h_rob),
                height_sigma_m=rob_sigma,
                raw_height_m=float(raw - ref),
                raw_height_sigma_m=raw_sigma,
                top_u_px=float(pu * scale_px),
                top_v_px=float(pv * scale_px),
                area_m2=area,
                pixels_count=int(np.count_nonzero(mine)),
                is_group=is_group,
                group_height_m=g_h,
                group_cells_count=g_n,
                u_px=float((np.mean(vu[1]) + u0) * scale_px),
                v_px=float((np.mean(vu[0]) + v0) * scale_px),
                reference_m=ref,
                touches_border=bool(
                    sl[0].start <= bv0 + margin or sl[1].start <= bu0 + margin
                    or sl[0].stop >= bv1 - margin or sl[1].stop >= bu1 - margin
                ),
            )
        )
    return out
