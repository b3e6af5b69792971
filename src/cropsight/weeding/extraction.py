"""003_ §3.3 plant extraction: above-ground map, connected components, Mexican hat (Eq. 7).

The normalised Mexican hat z = (2 − r²/s²) exp(−r²/2s²) / s² (Eq. 7) is −∇² of a Gaussian,
so its Fourier transform is analytic, Z(f) = 8π³ s² |f|² exp(−2π² s² |f|²): the masked
above-ground map is transformed once (zero-padded, so no wrap-around) and each scale
costs one product and one inverse FFT. Responses are divided by 2π, which makes them
metres: a flat disc of height h and radius R answers 2h/e ≈ 0.74 h at s = R/√2, its best
scale, so local maxima over (row, column, scale) give stems and canopy radii √2·s.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import cv2
import numpy as np
from scipy import fft as sfft
from scipy import ndimage

from cropsight.errors import InputError
from cropsight.weeding.config import ExtractionConfig

__all__ = [
    "PlantExtraction",
    "above_ground_map",
    "mexican_hat_responses",
    "extract_plants",
    "regroup_at_crowns",
]

#: FFT threads: the transforms are small (one 512×424 map per scale); on a 2-core machine
#: shared with the rest of the step, extra threads cost more than they save
#: (512×424 lettuce frame: 172 → 126 ms wall with everything single-threaded)
_FFT_WORKERS = 1


@dataclasses.dataclass(frozen=True, eq=False)
class PlantExtraction:
    """Plants found in a vegetation mask.

    ``labels`` (H, W) int32, 0 = no plant, k + 1 = plant k; ``stems_px`` (K, 2) float64
    (column u, row v); ``radius_px`` (K,) canopy radius from the best wavelet scale (or
    from the area for plants without a wavelet peak); ``response_m`` (K,) wavelet response
    (0 for those); ``from_wavelet`` (K,) bool; ``components`` (H, W) int32 connected components.
    """

    labels: np.ndarray
    stems_px: np.ndarray
    radius_px: np.ndarray
    response_m: np.ndarray
    from_wavelet: np.ndarray
    components: np.ndarray

    @property
    def count(self) -> int:
        return int(self.stems_px.shape[0])


def above_ground_map(height_m: np.ndarray, vegetation: np.ndarray) -> np.ndarray:
    """(H, W) float32: height above ground (≥ 0, m) on vegetation, 0 elsewhere.

    Vegetation pixels without a height (NaN: no depth) take the median vegetation height.
    """
    if height_m.shape != vegetation.shape or vegetation.dtype != bool:
        raise InputError(
            f"height {height_m.shape} and bool vegetation {vegetation.shape} must match"
        )
    h = np.where(vegetation, height_m, np.float32(0)).astype(np.float32)
    missing = vegetation & ~np.isfinite(h)
    if missing.any():
        known = h[vegetation & np.isfinite(h)]
        h[missing] = float(np.median(known)) if known.size else 0.0
    np.maximum(h, 0, out=h)
    return h


def mexican_hat_responses(height_map: np.ndarray, scales_px: np.ndarray) -> np.ndarray:
    """(S, H, W) float32 responses / 2π of Eq. 7 at each scale s (px), computed by FFT."""
    scales = np.asarray(scales_px, np.float64).ravel()
    if scales.size == 0 or np.any(scales <= 0):
        raise InputError(f"wavelet scales must be positive pixels, got {scales}")
    h, w = height_map.shape
    pad = int(math.ceil(4 * scales.max()))
    ph, pw = sfft.next_fast_len(h + pad, real=True), sfft.next_fast_len(w + pad, real=True)
    spec = sfft.rfft2(height_map.astype(np.float32), s=(ph, pw), workers=_FFT_WORKERS)
    out = np.empty((scales.size, h, w), np.float32)
    for i, s in enumerate(scales):
        out[i] = sfft.irfft2(spec * _hat_spectrum(ph, pw, float(s)), s=(ph, pw),
                             workers=_FFT_WORKERS)[:h, :w]
    return out


@functools.lru_cache(maxsize=64)
def _hat_spectrum(ph: int, pw: int, s: float) -> np.ndarray:
    """(ph, pw // 2 + 1) float32 Fourier transform of Eq. 7 / 2π at scale s (cached: the
    padded size and the scales are fixed per camera)."""
    fy = np.fft.fftfreq(ph).astype(np.float32)[:, None]
    fx = np.fft.rfftfreq(pw).astype(np.float32)[None, :]
    f2 = fy * fy + fx * fx
    k = (8 * math.pi**3 * s * s / (2 * math.pi)) * f2 * np.exp(
        np.float32(-2 * math.pi**2 * s * s) * f2)
    k.setflags(write=False)
    return k


def _pyramid_responses(height_map: np.ndarray, scales_px: np.ndarray, min_scale_px: float
                       ) -> np.ndarray:
    """(S, H, W) like :func:`mexican_hat_responses`, each scale computed on the map shrunk
    (area average) until it keeps ``min_scale_px`` pixels and resized back (bilinear): the
    responses are normalised, so a coarser grid gives the same values at a fraction of the
    FFT cost for the large scales."""
    h, w = height_map.shape
    scales = np.asarray(scales_px, np.float64)
    out = np.empty((scales.size, h, w), np.float32)
    factors = np.maximum(1, (scales // min_scale_px).astype(int))
    for f in np.unique(factors):
        idx = np.flatnonzero(factors == f)
        if f == 1 or h // f < 2 or w // f < 2:
            out[idx] = mexican_hat_responses(height_map, scales[idx])
            continue
        hh, ww = (h // f) * f, (w // f) * f
        coarse = cv2.resize(height_map[:hh, :ww], (ww // f, hh // f),
                            interpolation=cv2.INTER_AREA)
        resp = mexican_hat_responses(coarse, scales[idx] / f)
        for i, r in zip(idx, resp, strict=True):
            up = cv2.resize(r, (ww, hh), interpolation=cv2.INTER_LINEAR)
            out[i] = np.pad(up, ((0, h - hh), (0, w - ww)), mode="edge")
    return out


def _subpixel_peak(values: np.ndarray, rows: np.ndarray, cols: np.ndarray):
    """Parabolic sub-pixel refinement of 2D maxima (rows, cols) → float rows, cols."""
    h, w = values.shape
    r = np.clip(rows, 1, h - 2)
    c = np.clip(cols, 1, w - 2)
    out = []
    for a, b, centre in ((values[r - 1, c], values[r + 1, c], rows), (values[r, c - 1],
                         values[r, c + 1], cols)):
        mid = values[r, c]
        den = a - 2 * mid + b
        with np.errstate(divide="ignore", invalid="ignore"):
            off = np.where(den < 0, 0.5 * (a - b) / den, 0.0)
        out.append(centre + np.clip(off, -0.5, 0.5))
    return out[0], out[1]


def _nearest_stem(stems, radius, shape, rows, cols, factor: int = 1):
    """For pixels (rows, cols): the stem with the least distance / canopy radius.

    One exact Euclidean distance transform with labels per distinct radius (≤ the number of
    wavelet scales), so the cost is O(scales · H · W), not O(pixels · stems); with
    ``factor`` > 1 the transforms run on a grid that much coarser (distances within a
    coarse pixel; the wavelet already worked at that resolution).
    """
    f = max(1, int(factor))
    grid = (-(-shape[0] // f), -(-shape[1] // f))
    best_ratio = np.full(rows.size, np.inf)
    best_k = np.zeros(rows.size, np.intp)
    seeds_r = np.clip(np.floor((stems[:, 1] + 0.5) / f).astype(int), 0, grid[0] - 1)
    seeds_c = np.clip(np.floor((stems[:, 0] + 0.5) / f).astype(int), 0, grid[1] - 1)
    pr, pc = rows // f, cols // f
    for r in np.unique(radius):
        idx = np.flatnonzero(radius == r)
        # one seed per coarse pixel (a second stem there wins no pixel and is dropped)
        _, first = np.unique(seeds_r[idx] * grid[1] + seeds_c[idx], return_index=True)
        idx = idx[first]
        src = np.ones(grid, np.uint8)
        src[seeds_r[idx], seeds_c[idx]] = 0
        dist, lab = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE,
                                                    labelType=cv2.DIST_LABEL_PIXEL)
        # label l (1-based, in scan order of the zero pixels) → stem index
        order = np.lexsort((seeds_c[idx], seeds_r[idx]))
        which = np.zeros(idx.size + 1, np.intp)
        which[1:] = idx[order]
        ratio = dist[pr, pc] * (f / r)
        better = ratio < best_ratio
        best_ratio[better] = ratio[better]
        best_k[better] = which[lab[pr, pc]][better]
    return best_k, best_ratio


def _nms(cands: np.ndarray, resp: np.ndarray, radius: np.ndarray, ratio: float) -> np.ndarray:
    """Greedy scale-aware non-maximum suppression over the (few) candidates: kept indices."""
    order = np.argsort(-resp)
    kept: list[int] = []
    for i in order:
        if kept:
            k = np.asarray(kept)
            d = np.hypot(*(cands[k] - cands[i]).T)
            if np.any(d < ratio * np.maximum(radius[k], radius[i])):
                continue
        kept.append(int(i))
    return np.asarray(kept, np.intp)


def extract_plants(
    height_map: np.ndarray, vegetation: np.ndarray, pixel_size_m: float,
    config: ExtractionConfig | None = None,
) -> PlantExtraction:
    """Split vegetation into plants: components, Eq. 7 peaks → stems, pixels → nearest stem.

    Args:
        height_map: (H, W) float32 m from :func:`above_ground_map`.
        vegetation: (H, W) bool mask.
        pixel_size_m: ground size of one pixel, m (z / fx at the bed).

    A vegetation pixel joins the stem of its own component with the least distance / canopy
    radius, if that is within ``assign_radius_ratio``; the rest of each component becomes a
    plant of its own, stem at its centroid. With ``stem_from="centroid"`` (or "footprint" /
    "canopy_top",
    which the pipeline then replaces by the 3D footprint centroid) every stem is finally
    moved to the image centroid of its plant's pixels.
    """
    cfg = config if config is not None else ExtractionConfig()
    if not (math.isfinite(pixel_size_m) and pixel_size_m > 0):
        raise InputError(f"pixel_size_m must be positive metres, got {pixel_size_m}")
    if height_map.shape != vegetation.shape or vegetation.dtype != bool:
        raise InputError("height_map and a bool vegetation mask of the same shape are needed")
    shape = vegetation.shape
    n_comp, comp, stats, _ = cv2.connectedComponentsWithStats(
        vegetation.astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    min_area_px = cfg.min_component_area_m2 / pixel_size_m**2
    small = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] < min_area_px)
    keep_comp = np.ones(n_comp, bool)
    keep_comp[0] = False
    keep_comp[small] = False
    comp = np.where(keep_comp[comp], comp, 0).astype(np.int32)
    veg = comp > 0
    hmap = np.where(veg, height_map, np.float32(0))
    empty = PlantExtraction(np.zeros(shape, np.int32), np.zeros((0, 2)), np.zeros(0),
                            np.zeros(0), np.zeros(0, bool), comp)
    if not veg.any():
        return empty

    radii_px = np.asarray(cfg.canopy_radii_m) / pixel_size_m
    scales = radii_px / math.sqrt(2.0)
    # the wavelet runs on a map shrunk so that the smallest scale keeps min_scale_px pixels
    factor = max(1, int(scales.min() // cfg.min_scale_px))
    small_h = cv2.resize(hmap, (shape[1] // factor, shape[0] // factor),
                         interpolation=cv2.INTER_AREA) if factor > 1 else hmap
    small_veg = cv2.resize(veg.astype(np.uint8), (small_h.shape[1], small_h.shape[0]),
                           interpolation=cv2.INTER_NEAREST).astype(bool)
    resp = _pyramid_responses(small_h, scales / factor, cfg.min_scale_px)
    if cfg.scale_bias_exponent:  # favour the whole plant over its single leaves
        bias = (scales / scales.min()) ** cfg.scale_bias_exponent
        resp *= bias.astype(np.float32)[:, None, None]
    best = resp.max(axis=0)
    win = max(3, int(2 * radii_px.min() / factor) | 1)
    peaks = (best >= ndimage.maximum_filter(best, size=win)) & small_veg & (
        best > cfg.min_response_m)
    rows, cols = np.nonzero(peaks)
    radius = radii_px[resp[:, rows, cols].argmax(axis=0)]  # best scale at the peaks only
    response = best[rows, cols].astype(np.float64)
    rows, cols = _subpixel_peak(best, rows, cols)
    stems = np.stack([(cols + 0.5) * factor - 0.5, (rows + 0.5) * factor - 0.5], axis=1)
    inside = (stems[:, 0] >= 0) & (stems[:, 0] <= shape[1] - 1) & (stems[:, 1] >= 0) & (
        stems[:, 1] <= shape[0] - 1)
    stems, radius, response = stems[inside], radius[inside], response[inside]
    if stems.shape[0]:
        kept = _nms(stems, response, radius, cfg.min_separation_ratio)
        stems, radius, response = stems[kept], radius[kept], response[kept]
    stem_comp = comp[np.rint(stems[:, 1]).astype(int), np.rint(stems[:, 0]).astype(int)]
    on_veg = stem_comp > 0
    stems, radius, response, stem_comp = (
        stems[on_veg], radius[on_veg], response[on_veg], stem_comp[on_veg])

    labels = np.zeros(shape, np.int32)
    vr, vc = np.nonzero(veg)
    pix_comp = comp[vr, vc]
    if stems.shape[0]:
        k, ratio = _nearest_stem(stems, radius, shape, vr, vc, factor)
        near = (ratio <= cfg.assign_radius_ratio) & (stem_comp[k] == pix_comp)
        labels[vr[near], vc[near]] = k[near] + 1
    # left-over vegetation: one plant per component remainder, stem at its centroid
    rest = veg & (labels == 0)
    extra_stems, extra_radius = [], []
    if rest.any():
        rr, rc = np.nonzero(rest)
        rcomp = comp[rr, rc]
        ids, inv, counts = np.unique(rcomp, return_inverse=True, return_counts=True)
        big = counts >= min_area_px
        cu = np.bincount(inv, weights=rc) / counts
        cv_ = np.bincount(inv, weights=rr) / counts
        new_id = np.zeros(ids.size, np.int32)
        new_id[big] = stems.shape[0] + 1 + np.arange(int(big.sum()))
        labels[rr, rc] = new_id[inv]
        extra_stems = np.stack([cu[big], cv_[big]], axis=1)
        extra_radius = np.sqrt(counts[big] / math.pi)
    n_extra = len(extra_radius)
    all_stems = np.concatenate([stems, np.asarray(extra_stems).reshape(-1, 2)])
    all_radius = np.concatenate([radius, np.asarray(extra_radius, float)])
    all_resp = np.concatenate([response, np.zeros(n_extra)])
    from_wavelet = np.concatenate([np.ones(stems.shape[0], bool), np.zeros(n_extra, bool)])
    # drop stems that won no pixel and renumber 1..K
    counts = np.bincount(labels.ravel(), minlength=all_stems.shape[0] + 1)[1:]
    alive = counts > 0
    renumber = np.zeros(all_stems.shape[0] + 1, np.int32)
    renumber[1:][alive] = np.arange(1, int(alive.sum()) + 1)
    labels = renumber[labels]
    all_stems = all_stems[alive]
    if cfg.stem_from in ("centroid", "footprint", "canopy_top") and all_stems.shape[0]:
        rr, cc = np.nonzero(labels)
        ids = labels[rr, cc]
        n = np.bincount(ids, minlength=all_stems.shape[0] + 1)[1:]
        all_stems = np.stack([np.bincount(ids, cc, all_stems.shape[0] + 1)[1:] / n,
                              np.bincount(ids, rr, all_stems.shape[0] + 1)[1:] / n], axis=1)
    return PlantExtraction(labels, all_stems, all_radius[alive], all_resp[alive],
                           from_wavelet[alive], comp)



def regroup_at_crowns(
    labels: np.ndarray, height_map: np.ndarray, grouped: np.ndarray, pixel_size_m: float,
    min_separation_m: float, config: ExtractionConfig | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Regroup the pixels of some plants (the crops) around their crowns: one plant each.

    Args:
        labels: (H, W) int32 plant k + 1 (0 = none), K plants; height_map: (H, W) float32 m
        above the ground; grouped: (K,) bool, the plants to regroup (those called crop);
        pixel_size_m: ground size of one pixel, m; min_separation_m: two crowns closer than
        this are one plant (the planting distance), m.

    A rosette's crown (its youngest, highest leaves) stands over the stem, while its long
    outer leaves part from it at thin, low petioles (several pieces for one plant) and
    reach into the neighbour's canopy (one piece for two plants). Crowns are the maxima of
    the grouped pixels' height map smoothed by a Gaussian of ``crown_sigma_m``, taken
    highest first, none within ``min_separation_m`` of a higher one, each reaching
    ``crown_height_share`` of the highest crown within ``crown_share_reach_ratio`` times that
    distance (an outer
    leaf's bulge is about half the plant's height). Each seed then moves
    ``crown_iterations`` times to the centroid of the highest ``crown_top_share`` of the
    pixels nearest to it (seeds that come closer than the separation merge). Every grouped
    pixel within
    ``crown_reach_m`` of a crown joins its nearest crown, and so do the other pixels of a
    plant that has such pixels; the other plants keep theirs.
    Returns (H, W) labels, plants 1..K' (the N crowns first, then the other plants in their
    order), (K',) for each new plant the old plant 0..K-1 whose row it takes (a crown: the
    plant under its seed), and N.
    """
    cfg = config if config is not None else ExtractionConfig()
    if labels.shape != height_map.shape:
        raise InputError(f"labels {labels.shape} and height map {height_map.shape} must match")
    if not (math.isfinite(pixel_size_m) and pixel_size_m > 0 and min_separation_m > 0):
        raise InputError(f"pixel_size_m ({pixel_size_m}) and min_separation_m "
                         f"({min_separation_m}) must be positive metres")
    grp = np.asarray(grouped, bool).ravel()
    k = grp.size
    if labels.size and int(labels.max()) > k:
        raise InputError(f"labels hold plant {int(labels.max())} but grouped has {k}")
    allowed = np.concatenate([[False], grp])
    mask = allowed[labels]
    if not mask.any():
        return labels, np.arange(k), 0
    # the crown map on a grid coarse enough for a few pixels per crown σ
    sigma_px = cfg.crown_sigma_m / pixel_size_m
    f = max(1, int(sigma_px // cfg.min_scale_px))
    h, w = labels.shape
    gh, gw = -(-h // f), -(-w // f)
    hm = np.where(mask, height_map, np.float32(0)).astype(np.float32)
    if f > 1:
        hm = np.pad(hm, ((0, gh * f - h), (0, gw * f - w)))
        coarse = hm.reshape(gh, f, gw, f).max(axis=(1, 3))
        cmask = np.pad(mask, ((0, gh * f - h), (0, gw * f - w))).reshape(
            gh, f, gw, f).any(axis=(1, 3))
    else:
        coarse, cmask = hm, mask
    smooth = cv2.GaussianBlur(coarse, (0, 0), sigma_px / f)
    peaks = cmask & (smooth >= ndimage.maximum_filter(smooth, size=3)) & (smooth > 0)
    pr, pc = np.nonzero(peaks)
    order = np.argsort(-smooth[pr, pc], kind="stable")
    pr, pc, val = pr[order], pc[order], smooth[pr, pc][order]
    sep = min_separation_m / (pixel_size_m * f)
    kept: list[int] = []
    for i in range(pr.size):  # greedy over the few maxima, highest first
        if kept:
            kk = np.asarray(kept)
            d = np.hypot(pr[kk] - pr[i], pc[kk] - pc[i])
            if np.any(d < sep) or np.any((d < cfg.crown_share_reach_ratio * sep) & (
                    val[i] < cfg.crown_height_share * val[kk])):
                continue
        kept.append(i)
    kk = np.asarray(kept, np.intp)
    seeds = np.stack([pr[kk], pc[kk]], axis=1)
    reach = cfg.crown_reach_m / (pixel_size_m * f)
    crown, dist = _nearest_seed(seeds, (gh, gw))
    for _ in range(cfg.crown_iterations):  # seeds move to the crown of their pixels
        seeds = _crown_centres(crown, coarse, cmask & (dist <= reach), seeds.shape[0],
                               cfg.crown_top_share, seeds)
        # seeds that converged closer than the separation are one crown (the first, higher)
        d = np.hypot(*(seeds[:, None, :] - seeds[None, :, :]).transpose(2, 0, 1))
        close = np.triu(d < sep, 1).any(axis=0)
        seeds = seeds[~close]
        crown, dist = _nearest_seed(seeds, (gh, gw))
    rows = np.minimum(np.arange(h) // f, gh - 1)
    cols = np.minimum(np.arange(w) // f, gw - 1)
    near = (dist <= reach)[rows[:, None], cols[None, :]]
    full_crown = crown[rows[:, None], cols[None, :]]
    joins = mask & near
    # a plant with some pixels at a crown follows it whole (its far leaf tips too)
    partly = np.zeros(k + 1, bool)
    partly[np.unique(labels[joins])] = True
    joins = mask & (near | partly[labels])
    # crowns that won no pixel are dropped; crowns renumbered 1..N
    n_seeds = seeds.shape[0]
    won = np.bincount(full_crown[joins], minlength=n_seeds + 1) > 0
    won[0] = False
    crown_id = np.zeros(n_seeds + 1, np.int32)
    crown_id[won] = np.arange(1, int(won.sum()) + 1)
    n = int(won.sum())
    # the other plants (and grouped pixels out of reach) keep their plant, renumbered
    rest = np.where(joins, 0, labels)
    alive = np.zeros(k + 1, bool)
    alive[np.unique(rest)] = True
    alive[0] = False
    renumber = np.zeros(k + 1, np.int32)
    renumber[alive] = n + 1 + np.arange(int(alive.sum()))
    new_crown = crown_id[full_crown]
    out = np.where(joins, new_crown, renumber[rest]).astype(np.int32)
    # each crown takes the row of the old plant with most of its pixels
    pairs = np.bincount(new_crown[joins] * (k + 1) + labels[joins],
                        minlength=(n + 1) * (k + 1)).reshape(n + 1, k + 1)
    seed_plant = pairs[1:, 1:].argmax(axis=1)
    source = np.concatenate([seed_plant, np.flatnonzero(alive[1:])]).astype(np.intp)
    return out, source, n


def _nearest_seed(seeds: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) index 1..N of the nearest of the (N, 2) integer (row, col) seeds and the
    distance to it, px (exact Euclidean distance transform; a repeated seed wins nothing)."""
    src = np.ones(shape, np.uint8)
    src[seeds[:, 0], seeds[:, 1]] = 0
    dist, lab = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE,
                                                labelType=cv2.DIST_LABEL_PIXEL)
    # label j (1-based): the j-th seed cell in scan order; the first seed listed on it wins
    cell = seeds[:, 0] * shape[1] + seeds[:, 1]
    uniq, first = np.unique(cell, return_index=True)  # np.unique sorts = scan order
    which = np.zeros(uniq.size + 1, np.int32)
    which[1:] = first + 1
    return which[lab], dist


def _crown_centres(crown: np.ndarray, height: np.ndarray, cells: np.ndarray, n: int,
                   top_share: float, seeds: np.ndarray) -> np.ndarray:
    """(N, 2) integer (row, col): the centroid of each crown's ``top_share`` highest cells
    (a crown without cells keeps its seed)."""
    ids = crown[cells]
    rr, cc = np.nonzero(cells)
    hv = height[cells]
    order = np.lexsort((hv, ids))
    count = np.bincount(ids, minlength=n + 1)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    rank = np.empty(ids.size, np.int64)
    rank[order] = np.arange(ids.size) - start[ids[order]]
    top = rank >= np.floor((1.0 - top_share) * count[ids])
    m = np.bincount(ids[top], minlength=n + 1)[1:].astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.bincount(ids[top], rr[top], minlength=n + 1)[1:] / m
        c = np.bincount(ids[top], cc[top], minlength=n + 1)[1:] / m
    out = seeds.copy()
    ok = m > 0
    out[ok, 0] = np.clip(np.rint(r[ok]), 0, height.shape[0] - 1).astype(int)
    out[ok, 1] = np.clip(np.rint(c[ok]), 0, height.shape[1] - 1).astype(int)
    return out
