"""Plant height by 004_ Eq. 22 generalised: the highest plant point above a reference level,
as a raw maximum and a robust one (the best neighbourhood mean), each with its σ from the
sensor's depth noise σ_z = c·z² at that range."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from cropsight.errors import InputError
from cropsight.greenhouse.config import HeightConfig

__all__ = [
    "RobustField",
    "robust_field",
    "depth_sigma_m",
    "reference_level",
    "height_above_bench",
    "quadratic_peak",
    "local_references",
    "local_ground",
    "highest_flat_level",
    "support_levels",
    "correlation_area_px2",
    "effective_sample_count",
    "measure_correlation_px",
]

#: semivariogram lags (px) the correlation length is read at
_CORRELATION_LAGS_PX = (1, 2, 3)
#: bench residuals farther than this many σ from the plane are structure, not noise
_RESIDUAL_SIGMAS = 3.0
#: the semivariogram is taken on every n-th row and column
_CORRELATION_STRIDE_PX = 2
#: fewest residual pairs per lag for a measured correlation length
_MIN_PAIRS_COUNT = 200
#: a correlation below this at a lag is sampling noise: independent pixels at that lag
_MIN_CORRELATION_RATIO = 0.05


def _clipped_variance_ratio(k_sigmas: float) -> float:
    """Variance of a unit normal clipped to ±k (truncated), over 1."""
    import math

    phi = math.exp(-0.5 * k_sigmas**2) / math.sqrt(2.0 * math.pi)
    return 1.0 - 2.0 * k_sigmas * phi / math.erf(k_sigmas / math.sqrt(2.0))


def depth_sigma_m(depth_m: np.ndarray | float, noise_per_m: float) -> np.ndarray | float:
    """Depth σ (m) of a stereo depth camera at z-depth ``depth_m``: c·z² (D435-like)."""
    return noise_per_m * np.square(depth_m)


def correlation_area_px2(correlation_px: float) -> float:
    """Area (px²) that holds one independent depth sample: 2πℓ² for a Gaussian correlation
    ρ(r) = exp(−r²/2ℓ²) (the variance of a mean over A ≫ ℓ² px is σ²·2πℓ²/A), at least 1."""
    return max(1.0, 2.0 * np.pi * correlation_px**2)


def effective_sample_count(pixels_count: float, correlation_px: float) -> float:
    """Independent samples among ``pixels_count`` correlated depth pixels (ℓ px): the window
    area over the correlation area, between 1 and the pixel count."""
    n = max(float(pixels_count), 1.0)
    return max(1.0, n / correlation_area_px2(correlation_px))


def measure_correlation_px(
    height_m: np.ndarray, bench: np.ndarray, sigma_m: float, max_px: float
) -> float:
    """Correlation length ℓ (px) of the depth noise from the bench residuals: the
    semivariogram γ(h) = ½·E[(r(x+h) − r(x))²] of the heights above the fitted plane along
    rows and columns at lags h = 1, 2, 3 px, with the sill σ² of the sensor model:
    ρ(h) = 1 − γ(h)/σ², ℓ(h) = h / √(−2 ln ρ(h)) (Gaussian correlation); the median over
    the lags, capped at ``max_px``. ``bench`` (H, W) bool: non-plant pixels on the plane
    (residuals beyond 3σ are structure and dropped; the sill is lowered by the variance
    that clip removes). 0 for independent pixels (ρ < 0.05 at every lag); NaN when too
    few residual pairs."""
    if sigma_m <= 0.0:
        return 0.0
    s = _CORRELATION_STRIDE_PX
    with np.errstate(invalid="ignore"):
        ok = bench & (np.abs(height_m) < _RESIDUAL_SIGMAS * sigma_m)
    ells = []
    for h in _CORRELATION_LAGS_PX:
        sq, n = 0.0, 0
        for a, b, ma, mb in (
            (height_m[::s, h:], height_m[::s, :-h], ok[::s, h:], ok[::s, :-h]),
            (height_m[h:, ::s], height_m[:-h, ::s], ok[h:, ::s], ok[:-h, ::s]),
        ):
            both = ma & mb
            d = (a[both] - b[both]).astype(np.float64)
            sq += float(d @ d)
            n += d.size
        if n < _MIN_PAIRS_COUNT:
            return float("nan")
        rho = 1.0 - 0.5 * sq / n / (sigma_m**2 * _clipped_variance_ratio(_RESIDUAL_SIGMAS))
        if rho < _MIN_CORRELATION_RATIO:
            ells.append(0.0)
        elif rho >= 1.0:
            ells.append(max_px)
        else:
            ells.append(min(max_px, h / np.sqrt(-2.0 * np.log(rho))))
    return float(np.median(ells))


def height_above_bench(
    xyz_camera: np.ndarray, T_ground_camera: np.ndarray, levelling: bool
) -> np.ndarray:
    """(H, W) float32 height above the bench, m.

    ``levelling``: z of the levelled points (004_ §3.5: along the bench normal). Without it,
    the camera height minus the z-depth (Eq. 22 with an unlevelled camera: along the
    optical axis), which is wrong by the tilt — kept to show what levelling buys.
    """
    if xyz_camera.ndim != 3 or xyz_camera.shape[2] != 3:
        raise InputError(f"points must be (H, W, 3), got {xyz_camera.shape}")
    T = np.asarray(T_ground_camera, np.float64)
    if levelling:
        row = T[2, :3].astype(np.float32)
        return (xyz_camera.reshape(-1, 3) @ row + np.float32(T[2, 3])).reshape(xyz_camera.shape[:2])
    return np.float32(T[2, 3]) - xyz_camera[..., 2]


def reference_level(
    height_m: np.ndarray, config: HeightConfig, candidates: np.ndarray | None = None
) -> tuple[float, str]:
    """Reference height above the bench (m) and a note ('' or why it fell back).

    'bench' → 0, 'pot' → pot height, 'soil' → soil height; 'rim' → the highest flat level (histogram
    peak of ≥ min_rim_pixels) within ± rim_search of the pot height among ``candidates``
    (non-plant pixels): the rim, above the soil; the pot height when none is seen.
    """
    if config.reference == "bench":
        return 0.0, ""
    if config.reference == "soil":
        return config.soil_height_m, ""
    if config.reference == "pot":
        return config.pot_height_m, ""
    if config.reference == "local" or (
        config.reference == "rim" and config.rim_detection == "around_plant"
    ):
        return 0.0, ""  # per plant, from its ring (local_references)
    h = height_m if candidates is None else np.where(candidates, height_m, np.nan)
    lo = config.pot_height_m - config.rim_search_m
    with np.errstate(invalid="ignore"):
        vals = h[np.abs(h - np.float32(config.pot_height_m)) < config.rim_search_m]
    level = highest_flat_level(vals, lo, 2 * config.rim_search_m, config.rim_bin_m,
                               config.min_rim_pixels_count)
    if not np.isfinite(level):
        return config.pot_height_m, (
            f"rim not found ({vals.size} pixels near "
            f"{config.pot_height_m:.3f} m); the configured pot height "
            "was used"
        )
    return level, ""


def highest_flat_level(
    values_m: np.ndarray, low_m: float, span_m: float, bin_m: float, min_pixels_count: int
) -> float:
    """The highest flat level among (N,) heights (m) in [low_m, low_m + span_m): the top
    local peak of their ``bin_m`` histogram holding at least
    ``min_pixels_count`` pixels, refined to the median of the heights within 1.5 bins of it
    (a rim above the soil, a box top above the table). NaN when no bin holds enough.
    A level "holds" the pixels within ± 1 bin of it."""
    nbins = max(int(round(span_m / bin_m)), 3)
    with np.errstate(invalid="ignore"):
        vals = values_m[(values_m >= low_m) & (values_m < low_m + span_m)]
    if vals.size < min_pixels_count:
        return float("nan")
    hist = np.bincount(
        np.clip(((vals - low_m) / bin_m).astype(np.intp), 0, nbins - 1), minlength=nbins
    ).astype(float)
    hist = np.convolve(hist, np.ones(3), mode="same")  # pixels within ± 1 bin
    peak = (
        (hist >= min_pixels_count) & (hist >= np.roll(hist, 1)) & (hist >= np.roll(hist, -1))
    )
    if not peak.any():
        return float("nan")
    top = int(np.flatnonzero(peak)[-1])  # the highest flat level: the rim (soil lies below)
    centre = low_m + (top + 0.5) * bin_m
    near = vals[np.abs(vals - centre) <= 1.5 * bin_m]
    return float(np.median(near))


def local_references(
    height_m: np.ndarray,
    labels: np.ndarray,
    n: int,
    background: np.ndarray,
    gap_px: float,
    width_px: float,
    min_pixels_count: int,
) -> np.ndarray:
    """(n,) local reference of each cluster 1..n, m above the bench plane: the median height
    of the ``background`` (H, W) bool pixels (valid, not plant) lying between ``gap_px`` and
    ``gap_px + width_px`` from the cluster, each pixel given to its nearest cluster. NaN
    where fewer than ``min_pixels_count`` such pixels exist (the caller falls back)."""
    out = np.full(n, np.nan)
    if n == 0:
        return out
    inside = labels > 0
    # distance to the nearest cluster pixel (5x5 chamfer, ~1 % of Euclidean) and its index
    dist, nearest = cv2.distanceTransformWithLabels(
        (~inside).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5, labelType=cv2.DIST_LABEL_PIXEL
    )
    owner = np.zeros(int(nearest.max()) + 1, np.int64)
    owner[nearest[inside]] = labels[inside]
    ring = background & (dist > gap_px) & (dist <= gap_px + width_px) & np.isfinite(height_m)
    lab = owner[nearest[ring]]
    h = height_m[ring].astype(np.float64)
    order = np.lexsort((h, lab))
    lab, h = lab[order], h[order]
    count = np.bincount(lab, minlength=n + 1)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    ok = count >= max(min_pixels_count, 1)
    ok[0] = False
    idx = np.flatnonzero(ok)
    lo = start[idx] + (count[idx] - 1) // 2
    hi = start[idx] + count[idx] // 2
    out[idx - 1] = 0.5 * (h[lo] + h[hi])
    return out


def local_ground(height_m: np.ndarray, window_px: int) -> np.ndarray:
    """(H, W) float32 local ground level, m: the grey opening (erosion then dilation) of the
    height map by a ``window_px`` square — what is left when every object narrower than the
    window is shaved off (NaN pixels do not pull the minimum down)."""
    if window_px < 1:
        raise InputError(f"local ground window must be ≥ 1 px, got {window_px}")
    big = np.float32(np.finfo(np.float32).max)
    h = np.where(np.isfinite(height_m), height_m, big).astype(np.float32)
    kernel = np.ones((window_px, window_px), np.uint8)
    ground = cv2.dilate(cv2.erode(h, kernel), kernel)
    ground[ground >= big] = np.nan
    return ground


@dataclasses.dataclass(frozen=True, eq=False)
class RobustField:
    """Neighbourhood means of the plant heights.

    ``mean_m`` (H, W) float32: the mean plant height over the ``window_px`` square around
    each pixel, NaN where less than the fill share of it is plant; ``count`` (H, W) float32
    plant pixels in that window.
    """

    mean_m: np.ndarray
    count: np.ndarray
    window_px: int


def robust_field(height_m: np.ndarray, plant: np.ndarray, config: HeightConfig) -> RobustField:
    """Box-filtered plant heights (two separable sums, any window) for the robust maximum."""
    w = config.robust_window_px
    if w % 2 == 0:
        raise InputError(f"robust_window_px must be odd, got {w}")
    m = plant.astype(np.float32)
    hv = np.where(plant, height_m, np.float32(0.0)).astype(np.float32)
    count = cv2.boxFilter(m, -1, (w, w), normalize=False, borderType=cv2.BORDER_CONSTANT)
    total = cv2.boxFilter(hv, -1, (w, w), normalize=False, borderType=cv2.BORDER_CONSTANT)
    enough = plant & (count >= config.robust_min_fill_ratio * w * w - 0.5)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(enough, total / count, np.float32(np.nan)).astype(np.float32)
    return RobustField(mean, count, w)


def quadratic_peak(
    height_m: np.ndarray,
    labels: np.ndarray,
    label: int,
    v: int,
    u: int,
    half_px: int,
    sigma_m: float,
    correlation_px: float = 0.0,
) -> tuple[float, float, int]:
    """Peak of the least-squares quadric h = a + b·du + c·dv + d·du² + e·dv² + f·du·dv fitted
    to the heights of pixels labelled ``label`` in the (2·half_px + 1)² window at (v, u); the
    peak is taken within the
    window (the quadric's maximum clipped to it), so a smooth top is not cut down by
    neighbourhood averaging. Returns (peak m, σ m from ``sigma_m`` per point, points used);
    the least-squares variance of independent points is scaled by n / n_eff for depth noise
    correlated over ``correlation_px`` (:func:`effective_sample_count`), at most one
    point's σ² (unless the independent variance is already above it);
    NaN when fewer than 6 usable points or the fit is degenerate."""
    hgt, wid = height_m.shape
    v0, v1 = max(v - half_px, 0), min(v + half_px + 1, hgt)
    u0, u1 = max(u - half_px, 0), min(u + half_px + 1, wid)
    hw = height_m[v0:v1, u0:u1]
    ok = (labels[v0:v1, u0:u1] == label) & np.isfinite(hw)
    n = int(np.count_nonzero(ok))
    if n < _QUADRIC_TERMS:
        return float("nan"), float("nan"), n
    dv, du = np.nonzero(ok)
    du = (du + u0 - u).astype(float)
    dv = (dv + v0 - v).astype(float)
    A = np.stack([np.ones_like(du), du, dv, du * du, dv * dv, du * dv], axis=1)
    coef, *_ = np.linalg.lstsq(A, hw[ok].astype(float), rcond=None)
    _, b, c, d, e, f = coef
    M = np.array([[2 * d, f], [f, 2 * e]])
    if np.linalg.det(M) > 0 and d < 0:  # a proper maximum
        pu, pv = np.linalg.solve(M, [-b, -c])
    else:
        pu, pv = 0.0, 0.0
    pu = float(np.clip(pu, du.min(), du.max()))
    pv = float(np.clip(pv, dv.min(), dv.max()))
    x = np.array([1.0, pu, pv, pu * pu, pv * pv, pu * pv])
    try:
        cov = np.linalg.inv(A.T @ A)
    except np.linalg.LinAlgError:
        return float("nan"), float("nan"), n
    xcx = max(float(x @ cov @ x), 0.0)
    # correlated noise: n / n_eff times the independent variance, up to one pixel's σ²
    # (a fully correlated window shifts the whole quadric by one common error)
    var = max(xcx, min(1.0, xcx * n / effective_sample_count(n, correlation_px)))
    return float(x @ coef), float(sigma_m * np.sqrt(var)), n


#: parameters of the quadric fitted around a top
_QUADRIC_TERMS = 6


def support_levels(
    height_m: np.ndarray, objects: np.ndarray, n: int, config: HeightConfig
) -> np.ndarray:
    """(n + 1,) rim level (m above the bench) of each object 1..n of the ``objects`` (H, W)
    int32 labels (0 = none; entry 0 is NaN): its lowest flat level (the lowest histogram
    peak of its heights with ``min_rim_pixels_count`` pixels and ``rim_min_share_ratio``
    of the object within ± 1 bin), raised to the highest flat level within ``rim_search_m``
    above it (the rim above the soil, a box's frame above its top). What stands on a pot, a box or a
    trolley is measured from that level. NaN where no level qualifies."""
    out = np.full(n + 1, np.nan)
    inside = (objects > 0) & np.isfinite(height_m)
    lab = objects[inside].astype(np.int64)
    h = height_m[inside].astype(np.float64)
    order = np.lexsort((h, lab))
    lab, h = lab[order], h[order]
    count = np.bincount(lab, minlength=n + 1)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    b = config.rim_bin_m
    for i in np.flatnonzero(count[1:]) + 1:
        vals = h[start[i] : start[i] + count[i]]  # sorted
        need = max(config.min_rim_pixels_count, config.rim_min_share_ratio * vals.size)
        lo = float(vals[0]) - b
        nbins = int((float(vals[-1]) - lo) / b) + 2
        hist = np.bincount(((vals - lo) / b).astype(np.intp), minlength=nbins).astype(float)
        hist = np.convolve(hist, np.ones(3), mode="same")  # pixels within ± 1 bin
        peak = (hist >= need) & (hist >= np.roll(hist, 1)) & (hist >= np.roll(hist, -1))
        if not peak.any():
            continue
        lowest = lo + (int(np.flatnonzero(peak)[0]) + 0.5) * b
        out[i] = highest_flat_level(vals, lowest - 1.5 * b, config.rim_search_m + 3 * b, b,
                                    int(np.ceil(need)))
    return out
