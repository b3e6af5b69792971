"""All visible crop rows as image polylines: for each image row v, the columns u of the rows.

Parallel, equally spaced rows on flat ground cross every image row at
``u = W/2 + c(v) + k·d(v)`` (the CRBD model of Vidović, Cupec & Hocenski, "Crop row
detection by global energy minimization", Pattern Recognition 55, 2016), straight or
curved, with the spacing d linear in v for flat ground seen through an ideal lens.
:func:`detect_row_lines` follows that paper's scheme:

1. vegetation: excess green 2G − R − B of the RGB scaled to 0–1 (not of the chromatic
   coordinates, whose division by R + G + B turns dark shadow and soil pixels into noise),
   averaged over horizontal bands of ``band_px`` image rows → one (W,) profile per band,
   mean removed (the ExG itself, not its Otsu mask: the mask only decides which bands show
   both crop and soil; the graded signal keeps faint and partly covered plants and weighs
   row cores above leaf edges);
2. periodic energy: each band's profile is correlated with a comb of Gaussian bumps (σ a
   share of d) at ``c + k·d`` for every candidate spacing d (log-spaced) and phase c/d,
   written as a few Fourier harmonics, so one complex matrix product scores all
   (d, c) of all bands; the correlation is taken under a Gaussian window of ``σ =
   window_spacings·d`` round the image centre and normalised (Pearson-like, −1..1), so
   every spacing is judged on the same number of rows and wide rows cannot win by
   sharpness alone;
3. the globally best smooth path (d(b), c(b)) over all bands by dynamic programming
   from the bottom band up, with a quadratic penalty on the change of spacing and phase;
   the largest move per band is set in pixels per image row (``max_spacing_change_px``,
   ``max_row_shift_px``), as flat-ground perspective has it (d = α(v − v_horizon)
   changes by α px per row at every v), so near the horizon, where d is small, a band
   may move several log-spacing and phase bins (a fixed bin limit held the far rows back:
   in CRBD's ground truth 3.6 % of 4-row bands move the phase more than 2 bins of d/32,
   1 % more than 4); the cost separates into a spacing and a phase part, so each band takes the best
   phase move per spacing, then the best spacing move (two gathers per band); the
   spacing never grows from one band to the one above (``spacing_shrinks_upwards``:
   ground seen below the horizon is farther the higher its image row, and d ∝ 1/depth);
4. each band's (d, c) refined between grid states by a parabola through its score and
   the neighbouring states (the spacing grid is ~7 % per step, coarse for the 10 %-of-d
   CRBD tolerance);
5. c is unwrapped along the path (one physical row keeps its k), d(v) and c(v) fitted
   as weighted cubic smoothing splines (CRBD's spacing is not linear in v: lens
   distortion, uneven ground; and a global polynomial bends away from the per-band
   estimates at the far, top end, where the CRBD error was largest), or as polynomials
   with the smoothing set to 0, each band weighted by score^p / d² (residuals in units
   of the spacing, as CRDA judges them); the rows k nearest the centre are reported.

:func:`naive_row_lines` is the fair naive baseline: excess-green column profiles per
horizontal band, peaks tracked from the bottom band up (see its docstring).
"""

from __future__ import annotations

import dataclasses
import functools

import cv2
import numpy as np
from scipy.interpolate import make_smoothing_spline

from cropsight.errors import InputError
from cropsight.rows.config import RowLinesConfig
from cropsight.rows.edges import excess_green, vegetation_mask
from cropsight.vision.indices import check_rgb

__all__ = ["RowLines", "detect_row_lines", "naive_row_lines"]

#: strip height of the naive column-peak baseline, px
NAIVE_STRIP_PX = 10
#: box smoothing of the naive baseline's column sums, px
NAIVE_SMOOTH_PX = 9
#: a naive peak must reach this share of its strip's highest column sum
NAIVE_PEAK_RATIO = 0.3
#: a tracked naive row moves to the nearest peak within this share of the row spacing
NAIVE_TRACK_RATIO = 0.3
#: full scale of a uint8 RGB channel: the 'exg_rgb' profile index scales RGB to 0–1
RGB_FULL_SCALE = 255.0


@dataclasses.dataclass(frozen=True, eq=False)
class RowLines:
    """``u_px`` (H, m) float64 column of crop row j (left to right) on image row v, NaN
    where no crop was found; ``spacing_px`` (H,) d(v), ``offset_px`` (H,) c(v) of the
    central row (k = 0) from the image centre; ``first_row_index`` the first image row
    with crop; ``visible_u_px`` (H, K) every row k of the fitted pattern that lies in the
    image on some image row (NaN outside the image), left to right; ``ok`` False with a
    ``reason`` when the image shows no row pattern (then ``u_px`` is all NaN)."""

    u_px: np.ndarray
    spacing_px: np.ndarray
    offset_px: np.ndarray
    first_row_index: int
    visible_u_px: np.ndarray | None = None
    ok: bool = True
    reason: str = ""

    def polylines(self, visible: bool = False) -> list[np.ndarray]:
        """One (N, 2) float (u, v) polyline per row, where it is defined: the ``m``
        central rows, or every visible row with ``visible=True``."""
        u_all = self.visible_u_px if visible and self.visible_u_px is not None else self.u_px
        v = np.arange(u_all.shape[0], dtype=np.float64)
        out = []
        for j in range(u_all.shape[1]):
            ok = np.isfinite(u_all[:, j])
            out.append(np.stack([u_all[ok, j], v[ok]], axis=1))
        return out


def _failed(h: int, count: int, reason: str) -> RowLines:
    nan = np.full(h, np.nan)
    return RowLines(np.full((h, count), np.nan), nan, nan.copy(), h,
                    np.full((h, 0), np.nan), False, reason)


def _band_profiles(veg: np.ndarray, band_px: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(H, W) vegetation → (B, W) band means, (B,) band-centre rows v, first row used."""
    h, w = veg.shape
    n_bands = h // band_px
    top = h - n_bands * band_px
    prof = veg[top:].reshape(n_bands, band_px, w).mean(axis=1, dtype=np.float64)
    v_band = top + np.arange(n_bands) * band_px + (band_px - 1) / 2.0
    return prof, v_band, top


def _profile_index(rgb: np.ndarray, config: RowLinesConfig) -> np.ndarray:
    """(H, W, 3) uint8 → (H, W) float32 vegetation index of the band profiles (see
    ``RowLinesConfig.profile_index``): 2G − R − B on RGB/255 in [−2, 2], or on the
    chromatic coordinates."""
    if config.profile_index == "exg_chromatic":
        return excess_green(rgb).astype(np.float32)
    rgb01 = rgb.astype(np.float32) * np.float32(1.0 / RGB_FULL_SCALE)
    return 2.0 * rgb01[..., 1] - rgb01[..., 0] - rgb01[..., 2]


def _template_coefficients(config: RowLinesConfig) -> np.ndarray:
    """Fourier amplitudes a_n, n = 1..N, of a comb of Gaussian bumps (σ = β d): exp(−2π²n²β²)."""
    n = np.arange(1, config.template_harmonics + 1)
    return np.exp(-2.0 * np.pi ** 2 * n ** 2 * config.bump_width_ratio ** 2)


@functools.lru_cache(maxsize=8)
def _spectral_basis(width: int, config: RowLinesConfig) -> tuple[np.ndarray, ...]:
    """Per image width: candidate spacings (n_d,), windowed harmonic basis (W, n_d·N)
    real and imaginary parts (float32), window (W, n_d), its sum and the template norm
    (n_d,), phase factors (N, n_phi) real and imaginary, and the phases (n_phi,) as
    shares of d in [−0.5, 0.5)."""
    max_period = config.max_spacing_ratio * width
    if max_period <= config.min_spacing_px:
        raise InputError(f"image width {width} px is too small for row spacings ≥ "
                         f"{config.min_spacing_px} px; use a wider image or lower "
                         "min_spacing_px")
    d = np.geomspace(config.min_spacing_px, max_period, config.n_spacings)
    a = _template_coefficients(config)
    n = np.arange(1, a.size + 1)
    u = np.arange(width, dtype=np.float64) - width / 2.0
    window = np.exp(-0.5 * (u[:, None] / (config.window_spacings * d[None, :])) ** 2)
    basis = np.exp(2j * np.pi * u[:, None, None] * n[None, None, :] / d[None, :, None])
    basis = (basis * window[:, :, None] * a[None, None, :]).reshape(width, -1)
    template_norm = np.sqrt((window ** 2).sum(axis=0) * (a ** 2).sum() / 2.0)
    phase = np.arange(config.phase_bins) / config.phase_bins - 0.5
    phase_factor = np.exp(-2j * np.pi * n[:, None] * phase[None, :])
    return (d, np.ascontiguousarray(basis.real, np.float32),
            np.ascontiguousarray(basis.imag, np.float32), window, window.sum(axis=0),
            template_norm, np.ascontiguousarray(phase_factor.real, np.float32),
            np.ascontiguousarray(phase_factor.imag, np.float32), phase)


def _periodic_scores(prof: np.ndarray, width: int, config: RowLinesConfig
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(B, W) profiles → (B, n_d, n_phi) windowed normalised correlation with the comb at
    spacing d and phase c/d, plus the spacings (n_d,) and phases (n_phi,)."""
    (d, basis_re, basis_im, window, window_sum, template_norm, phase_re, phase_im,
     phase) = _spectral_basis(width, config)
    n_b = prof.shape[0]
    # real arithmetic, 2-D products: Re(Σ_n coef_n · phase_n), coef (B·n_d, N)
    prof32 = prof.astype(np.float32)
    coef_re = (prof32 @ basis_re).reshape(n_b * d.size, -1)
    coef_im = (prof32 @ basis_im).reshape(n_b * d.size, -1)
    corr = (coef_re @ phase_re - coef_im @ phase_im).reshape(n_b, d.size, -1)  # (B, n_d, n_phi)
    m1 = prof @ window
    m2 = (prof * prof) @ window
    spread = np.sqrt(np.maximum(m2 - m1 * m1 / window_sum, 1e-12))  # (B, n_d)
    return corr / (spread * template_norm)[:, :, None], d, phase


@dataclasses.dataclass(frozen=True, eq=False)
class _Moves:
    """DP moves between (spacing, phase) grid states, per source spacing index:
    ``d_steps`` (n_sd,) and ``phi_steps`` (n_sphi,) in bins, their costs ``d_cost``
    (n_sd, n_d) and ``phi_cost`` (n_d, n_sphi, 1), +inf beyond the source spacing's limit."""

    d_steps: np.ndarray
    phi_steps: np.ndarray
    d_cost: np.ndarray
    phi_cost: np.ndarray


def _step_limits(d: np.ndarray, config: RowLinesConfig) -> tuple[np.ndarray, np.ndarray]:
    """Largest move per band from each spacing d (n_d,) px, in spacing bins and in phase
    bins: what ``max_spacing_change_px`` and ``max_row_shift_px`` per image row allow (a
    fixed change in pixels is more bins where d is small, near the horizon), but at
    least what ``max_log_step`` and ``max_phase_step_bins`` allow → two (n_d,) float."""
    log_step = np.log(d[1] / d[0])
    band = config.band_px
    d_floor = config.max_log_step * band / log_step
    d_limit = np.maximum(d_floor, np.log1p(band * config.max_spacing_change_px / d) / log_step)
    phi_limit = np.maximum(config.max_phase_step_bins,
                           band * config.max_row_shift_px * config.phase_bins / d)
    return np.maximum(d_limit, 1.0), phi_limit


@functools.lru_cache(maxsize=8)
def _moves(d_key: tuple[float, ...], config: RowLinesConfig) -> _Moves:
    """The DP moves for the spacing grid ``d_key`` (n_d,) px: every step within the
    source spacing's limits (see :func:`_step_limits`), at ``transition_penalty`` per
    squared bin; with ``spacing_shrinks_upwards`` no step to a larger spacing in the band
    above."""
    d = np.asarray(d_key)
    d_limit, phi_limit = np.ceil(_step_limits(d, config))
    n_sd = int(d_limit.max())
    n_sphi = min(int(phi_limit.max()), (config.phase_bins - 1) // 2)
    d_steps, phi_steps = np.arange(-n_sd, n_sd + 1), np.arange(-n_sphi, n_sphi + 1)
    d_cost = np.broadcast_to(config.transition_penalty * d_steps[:, None] ** 2.0,
                             (d_steps.size, d.size)).copy()
    d_cost[np.abs(d_steps)[:, None] > d_limit[None, :]] = np.inf
    if config.spacing_shrinks_upwards:
        # source (the band below) − target (this band) = step: a negative step would
        # make the spacing grow towards the horizon
        d_cost[d_steps < 0] = np.inf
    phi_cost = np.broadcast_to(config.transition_penalty * phi_steps[None, :] ** 2.0,
                               (d.size, phi_steps.size)).copy()
    phi_cost[np.abs(phi_steps)[None, :] > phi_limit[:, None]] = np.inf
    return _Moves(d_steps, phi_steps, d_cost, phi_cost[:, :, None])


def _best_path(score: np.ndarray, moves: _Moves) -> np.ndarray:
    """Highest-total path through (B, n_d, n_phi) state scores from the last band
    (bottom) to the first, with the moves of :func:`_moves` → (B,) flat state index
    d·n_phi + phase. The move cost is a spacing part plus a phase part, so each band
    takes the best phase move from every source spacing first (n_d·n_sphi·n_phi), then
    the best spacing move (n_sd·n_d·n_phi), instead of all pairs of moves; the path is
    traced back by re-scoring the moves into its own state only."""
    n_b, n_d, n_phi = score.shape
    score = score.astype(np.float32, copy=False)
    phi_src = (np.arange(n_phi)[None, :] + moves.phi_steps[:, None]) % n_phi  # (n_sphi, n_phi)
    d_src = np.clip(np.arange(n_d)[None, :] + moves.d_steps[:, None], 0, n_d - 1)  # (n_sd, n_d)
    # the spacing cost is that of the source spacing's limits
    d_cost = np.take_along_axis(moves.d_cost, d_src, axis=1).astype(np.float32)
    phi_cost = moves.phi_cost.astype(np.float32)
    acc = np.empty((n_b, n_d, n_phi), dtype=np.float32)  # best total from the bottom band
    acc[-1] = score[-1]
    for b in range(n_b - 2, -1, -1):
        by_phase = (acc[b + 1][:, phi_src] - phi_cost).max(axis=1)  # (n_d, n_phi)
        acc[b] = (by_phase[d_src] - d_cost[:, :, None]).max(axis=0) + score[b]
    path = np.empty(n_b, dtype=np.intp)
    i_d, i_phi = np.unravel_index(int(np.argmax(acc[0])), (n_d, n_phi))
    path[0] = i_d * n_phi + i_phi
    for b in range(1, n_b):
        src_d, src_phi = d_src[:, i_d], phi_src[:, i_phi]  # (n_sd,), (n_sphi,)
        total = (acc[b][src_d[:, None], src_phi[None, :]] - d_cost[:, i_d, None]
                 - phi_cost[src_d, :, 0])  # (n_sd, n_sphi)
        j_d, j_phi = np.unravel_index(int(np.argmax(total)), total.shape)
        i_d, i_phi = src_d[j_d], src_phi[j_phi]
        path[b] = i_d * n_phi + i_phi
    return path


def _parabola_offset(left: np.ndarray, centre: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Vertex of the parabola through three equally spaced scores, in steps from the
    centre (−0.5..0.5; 0 where the centre is not a strict maximum)."""
    curvature = left - 2.0 * centre + right
    peak = (curvature < 0) & (centre >= left) & (centre >= right)
    offset = 0.5 * (left - right) / np.where(peak, curvature, -1.0)
    return np.where(peak, np.clip(offset, -0.5, 0.5), 0.0)


def _sub_bin_states(score: np.ndarray, path: np.ndarray, log_d: np.ndarray,
                    phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spacing d (B,) px and phase offset c (B,) px of the DP path refined between the
    grid states: a parabola through each band's score and its two neighbours in log d
    (not at the ends of the grid) and in phase (circular)."""
    n_b, n_d, n_phi = score.shape
    bands = np.arange(n_b)
    i_d, i_phi = path // n_phi, path % n_phi
    centre = score[bands, i_d, i_phi]
    inner = (i_d > 0) & (i_d < n_d - 1)
    d_lo, d_hi = np.maximum(i_d - 1, 0), np.minimum(i_d + 1, n_d - 1)
    d_step = _parabola_offset(score[bands, d_lo, i_phi], centre, score[bands, d_hi, i_phi])
    d_band = np.exp(log_d[i_d] + np.where(inner, d_step, 0.0) * (log_d[1] - log_d[0]))
    phi_step = _parabola_offset(score[bands, i_d, (i_phi - 1) % n_phi], centre,
                                score[bands, i_d, (i_phi + 1) % n_phi])
    return d_band, (phase[i_phi] + phi_step / n_phi) * d_band


def _smooth_fit(v_band: np.ndarray, y_band: np.ndarray, weight: np.ndarray, v_out: np.ndarray,
                height: int, smoothing: float, degree: int) -> np.ndarray:
    """Weighted smooth curve through the (B,) band values ``y_band`` at rows ``v_band``,
    evaluated at the rows ``v_out`` (px): a cubic smoothing spline over v/height with
    penalty ``smoothing·B·∫y''²`` (weights scaled to mean 1, so the smoothness does not
    depend on the image size or band count), or the polynomial of ``degree`` where
    ``smoothing`` is 0."""
    if smoothing <= 0:
        v_mean, v_scale = v_band.mean(), v_band.std() + 1.0
        poly = np.polyfit((v_band - v_mean) / v_scale, y_band, degree, w=weight)
        return np.polyval(poly, (v_out - v_mean) / v_scale)
    spline = make_smoothing_spline(v_band / height, y_band, w=weight / weight.mean(),
                                   lam=smoothing * v_band.size)
    return spline(v_out / height)


def detect_row_lines(rgb: np.ndarray, config: RowLinesConfig | None = None) -> RowLines:
    """Detect the crop rows of an (H, W, 3) uint8 RGB image (see the module docstring):
    the ``config.count`` rows nearest the image centre in ``u_px`` and every visible row
    in ``visible_u_px``; ok=False with a reason when there is no row pattern."""
    config = config or RowLinesConfig()
    rgb = check_rgb(rgb)
    if config.count % 2 == 0:
        raise InputError(f"count must be odd (rows centred on the central one), got "
                         f"{config.count}")
    h, w = rgb.shape[:2]
    _spectral_basis(w, config)  # the width check, before any scene-level verdict
    veg, contrast, veg_exg = vegetation_mask(rgb)
    share = veg.mean()
    if contrast < config.min_exg_contrast:
        what = ("vegetation covers the image" if veg_exg >= config.min_vegetation_exg
                else "no vegetation")
        return _failed(h, config.count, f"{what}: ExG contrast {contrast:.3f} below "
                       f"{config.min_exg_contrast}, no crop/soil split")
    if veg_exg < config.min_vegetation_exg:
        return _failed(h, config.count, f"no vegetation: mean ExG of the green class "
                       f"{veg_exg:.3f} below {config.min_vegetation_exg}")
    if share < config.min_profile_energy_ratio:
        return _failed(h, config.count, f"no vegetation: green share {share:.3f} below "
                       f"{config.min_profile_energy_ratio}")
    if share > 1.0 - config.min_profile_energy_ratio:
        return _failed(h, config.count, f"vegetation covers the image (share {share:.3f}): "
                       "no soil between rows")
    share_band, v_band, top = _band_profiles(veg.astype(np.float32), config.band_px)
    band_share = share_band.mean(axis=1)
    prof = (share_band if config.binarise_profile else
            _band_profiles(_profile_index(rgb, config), config.band_px)[0])
    crop_and_soil = ((band_share >= config.min_profile_energy_ratio) &
                     (band_share <= 1.0 - config.min_profile_energy_ratio))
    if crop_and_soil.sum() < config.smoothing_degree + 2:
        return _failed(h, config.count, f"only {int(crop_and_soil.sum())} image bands show "
                       "both crop and soil")
    first_band = int(np.argmax(crop_and_soil))
    active = ((band_share >= config.min_band_green_share) &
              (band_share <= 1.0 - config.min_profile_energy_ratio))
    prof = prof[first_band:] - prof[first_band:].mean(axis=1, keepdims=True)
    v_band, active = v_band[first_band:], active[first_band:]
    score, d, phase = _periodic_scores(prof, w, config)
    score[~active] = 0.0
    n_b, n_d, n_phi = score.shape
    flat = score.reshape(n_b, -1)
    path = _best_path(score, _moves(tuple(d.tolist()), config))
    path_score = flat[np.arange(n_b), path]
    mean_score = float(path_score[active].mean())
    if mean_score < config.min_mean_score:
        return _failed(h, config.count, f"no periodic row pattern: mean correlation "
                       f"{mean_score:.2f} below {config.min_mean_score}")
    d_band, c_band = _sub_bin_states(score, path, np.log(d), phase)
    # unwrap from the bottom up: the same physical row keeps its k
    for b in range(n_b - 2, -1, -1):
        c_band[b] += np.round((c_band[b + 1] - c_band[b]) / d_band[b]) * d_band[b]
    # CRDA-like: band residuals in units of d, and confident bands count more
    weight = np.maximum(path_score, 0.0) ** config.fit_score_power * active / d_band ** 2 + 1e-12
    v_all = np.arange(h, dtype=np.float64)
    first = int(np.floor(v_band[0] - (config.band_px - 1) / 2.0))
    v_out = v_all[first:]
    d_fit = np.maximum(_smooth_fit(v_band, d_band, weight, v_out, h, config.spacing_smoothing,
                                   config.spacing_degree), 1.0)
    c_fit = _smooth_fit(v_band, c_band, weight, v_out, h, config.offset_smoothing,
                        config.smoothing_degree)
    # the central row: the k whose bottom-row column is nearest the image centre
    c_centre = c_fit - np.round(c_fit[-1] / d_fit[-1]) * d_fit
    ks = np.arange(config.count) - (config.count - 1) // 2
    u_rows = np.full((h, config.count), np.nan)
    u_rows[first:] = w / 2.0 + c_centre[:, None] + ks[None, :] * d_fit[:, None]
    k_lo = int(np.floor(np.min((-w / 2.0 - c_centre) / d_fit)))
    k_hi = int(np.ceil(np.max((w / 2.0 - c_centre) / d_fit)))
    k_all = np.arange(k_lo, k_hi + 1)
    u_all = w / 2.0 + c_centre[:, None] + k_all[None, :] * d_fit[:, None]
    u_all[(u_all < 0) | (u_all > w - 1)] = np.nan
    seen = np.isfinite(u_all).any(axis=0)
    visible = np.full((h, int(seen.sum())), np.nan)
    visible[first:] = u_all[:, seen]
    spacing = np.full(h, np.nan)
    offset = np.full(h, np.nan)
    spacing[first:], offset[first:] = d_fit, c_centre
    return RowLines(u_rows, spacing, offset, first, visible, True, "")


def _strip_peaks(prof: np.ndarray) -> np.ndarray:
    """Local maxima of a (W,) column profile above NAIVE_PEAK_RATIO of its maximum → (P,)."""
    inner = prof[1:-1]
    return np.flatnonzero((inner > prof[:-2]) & (inner >= prof[2:]) &
                          (inner > NAIVE_PEAK_RATIO * max(prof.max(), 1e-9))) + 1


def naive_row_lines(rgb: np.ndarray, count: int = 3) -> RowLines:
    """Naive baseline: excess-green–Otsu mask; per horizontal strip of NAIVE_STRIP_PX rows
    its box-smoothed column sums and their peaks; in the bottom strip the ``count`` peaks
    nearest the image centre start the rows, and going up each row moves to the peak
    nearest its last position within NAIVE_TRACK_RATIO of the row spacing (else it
    stays); columns are linearly interpolated between strip centres."""
    rgb = check_rgb(rgb)
    h, w = rgb.shape[:2]
    veg = vegetation_mask(rgb)[0].astype(np.float32)
    n_strips = max(1, h // NAIVE_STRIP_PX)
    sums = veg[h - n_strips * NAIVE_STRIP_PX:].reshape(n_strips, NAIVE_STRIP_PX, w).sum(axis=1)
    profiles = cv2.blur(sums, (NAIVE_SMOOTH_PX, 1))
    centres = h - n_strips * NAIVE_STRIP_PX + NAIVE_STRIP_PX * (np.arange(n_strips) + 0.5)
    track = None
    cols = np.full((n_strips, count), np.nan)
    for s in range(n_strips - 1, -1, -1):
        peaks = _strip_peaks(profiles[s])
        if track is None:
            if peaks.size < count:
                continue
            mid = int(np.argmin(np.abs(peaks - w / 2.0)))
            lo = int(np.clip(mid - (count - 1) // 2, 0, peaks.size - count))
            track = peaks[lo:lo + count].astype(np.float64)
        elif peaks.size:
            spacing = np.median(np.diff(track)) if count > 1 else w / 4.0
            dist = np.abs(peaks[None, :] - track[:, None])
            near = np.argmin(dist, axis=1)
            move = dist[np.arange(count), near] <= NAIVE_TRACK_RATIO * abs(spacing)
            track = np.where(move, peaks[near], track)
        cols[s] = track
    u = np.full((h, count), np.nan)
    seen = np.isfinite(cols[:, 0])
    if not seen.any():
        return _failed(h, count, "no strip with enough column peaks")
    v = np.arange(h, dtype=np.float64)
    first = int(centres[seen][0] - NAIVE_STRIP_PX / 2.0)
    for j in range(count):
        u[first:, j] = np.interp(v[first:], centres[seen], cols[seen, j])
    spacing = np.nanmean(np.diff(u, axis=1), axis=1) if count > 1 else np.full(h, np.nan)
    return RowLines(u, spacing, u[:, (count - 1) // 2] - w / 2.0, first)
