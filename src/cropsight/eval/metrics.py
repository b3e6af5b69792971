"""Metrics used by every benchmark: binary masks, regressions, angles, disparity, crop rows.

All functions check their inputs at the door and raise :class:`cropsight.errors.InputError`
for mismatched shapes, empty input, wrong dtypes or NaN where none is allowed. Each
zero-division case has one documented answer (see the individual docstrings).

Crop rows use the Crop Row Benchmark Dataset (CRBD) conventions of Vidović, Cupec &
Hocenski, "Crop row detection by global energy minimization", Pattern Recognition 60
(2016): image rows ``v`` count from the top (0-based here), ``u`` is the column in pixels
from the left image edge, and GT crop rows cross image row ``v`` at
``u = c_v + k * d_v + W / 2`` for integer ``k`` (``W = 320`` in CRBD). CRBD's ``u`` is
continuous from the left image *edge* (the authors' ``createGTImage.m`` draws ``u`` on
0-based pixel ``floor(u)``), while cropsight's columns put pixel centres on integers:
convert detections with :func:`crbd_u_from_columns` before scoring them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cropsight.errors import InputError

__all__ = [
    "PRF",
    "precision_recall_f1",
    "iou",
    "mae",
    "rmse",
    "r2",
    "angle_error_deg",
    "bad_pixel_rate",
    "disparity_density",
    "CrbdGroundTruth",
    "read_crbd_gt",
    "crbd_gt_rows",
    "crda",
    "crda_crbd",
    "crbd_u_from_columns",
    "CRBD_PIXEL_CENTRE_U",
    "CRBD_IMAGE_WIDTH_PX",
    "CRBD_IMAGE_HEIGHT_PX",
    "CRDA_SIGMA",
    "CRDA_ADJACENT_GT_ROWS",
]

#: CRBD image size (pixels); the authors' createGTImage.m and CRDA.m hard-code it.
CRBD_IMAGE_WIDTH_PX = 320
CRBD_IMAGE_HEIGHT_PX = 240
#: CRBD's u of the centre of 0-based pixel column i is i + 0.5: createGTImage.m draws u on
#: pixel floor(u), so pixel i spans u in [i, i + 1).
CRBD_PIXEL_CENTRE_U = 0.5
#: CRDA tolerance as a fraction of the row spacing (Vidović et al. 2016, CRDA.m default).
CRDA_SIGMA = 0.1
#: Number of adjacent GT rows over which CRDA.m slides the m-row group (its default 9).
CRDA_ADJACENT_GT_ROWS = 9


# --------------------------------------------------------------------------- helpers


def _as_array(x, what: str) -> np.ndarray:
    arr = np.asarray(x)
    if arr.dtype == object:
        raise InputError(f"{what} must be a numeric array, got dtype object")
    if arr.size == 0:
        raise InputError(f"{what} is empty; pass at least one element")
    return arr


def _same_shape(a: np.ndarray, b: np.ndarray, what_a: str, what_b: str) -> None:
    if a.shape != b.shape:
        raise InputError(f"{what_a} has shape {a.shape} but {what_b} has shape {b.shape}")


def _as_binary(x, what: str) -> np.ndarray:
    arr = _as_array(x, what)
    if arr.dtype == bool:
        return arr
    if np.issubdtype(arr.dtype, np.integer):
        if np.any((arr != 0) & (arr != 1)):
            raise InputError(
                f"{what} is an integer array with values other than 0 and 1; "
                "pass a boolean mask (e.g. `labels > 0` or `labels == class_id`)"
            )
        return arr.astype(bool)
    raise InputError(
        f"{what} must be a boolean array (or integer 0/1), got {arr.dtype}; "
        "threshold it first, e.g. `prob > 0.5`"
    )


def _eval_mask(mask, shape: tuple[int, ...]) -> np.ndarray:
    if mask is None:
        return np.ones(shape, dtype=bool)
    m = _as_binary(mask, "mask")
    if m.shape != shape:
        raise InputError(f"mask has shape {m.shape} but the data have shape {shape}")
    return m


def _as_float_pair(pred, truth, ignore_nan: bool) -> tuple[np.ndarray, np.ndarray]:
    p = _as_array(pred, "pred").astype(np.float64, copy=False)
    t = _as_array(truth, "truth").astype(np.float64, copy=False)
    _same_shape(p, t, "pred", "truth")
    p, t = p.ravel(), t.ravel()
    if np.isinf(p).any() or np.isinf(t).any():
        raise InputError("pred/truth contain ±inf; use NaN for 'missing' and ignore_nan=True")
    bad = np.isnan(p) | np.isnan(t)
    if bad.any():
        if not ignore_nan:
            raise InputError(
                f"pred/truth contain {int(bad.sum())} NaN value(s); pass ignore_nan=True to "
                "drop those pairs"
            )
        p, t = p[~bad], t[~bad]
        if p.size == 0:
            raise InputError("every pred/truth pair has a NaN: nothing left to compare")
    return p, t


# --------------------------------------------------------------------------- binary masks


@dataclass(frozen=True)
class PRF:
    """Precision, recall and F1 (fractions in [0, 1]) with the pixel/element counts."""

    precision: float
    recall: float
    f1: float
    tp: int
    fp: int
    fn: int


def _ratio(num: int, den: int, zero_division: float) -> float:
    return float(num) / float(den) if den > 0 else float(zero_division)


def precision_recall_f1(pred, truth, mask=None, *, zero_division: float = 1.0) -> PRF:
    """Precision, recall and F1 of a binary prediction against binary truth.

    Args:
        pred, truth: boolean arrays of equal shape (any, e.g. (H, W) masks); integer 0/1
            arrays are accepted too.
        mask: optional boolean array of the same shape; only True elements are counted.
        zero_division: the value of a ratio whose denominator is 0, as scikit-learn's
            ``zero_division`` argument. Default 1.0: predicting nothing has precision 1
            (no false alarm), an empty truth has recall 1 (nothing missed), and when pred and
            truth are both empty all three scores are 1.

    F1 is computed from the counts, ``2 tp / (2 tp + fp + fn)`` (scikit-learn >= 1.3 does the
    same), so it is 0 whenever tp = 0 and anything was predicted or missed.
    """
    if not 0.0 <= zero_division <= 1.0:
        raise InputError(f"zero_division must be in [0, 1], got {zero_division}")
    p = _as_binary(pred, "pred")
    t = _as_binary(truth, "truth")
    _same_shape(p, t, "pred", "truth")
    m = _eval_mask(mask, p.shape)
    tp = int(np.count_nonzero(p & t & m))
    fp = int(np.count_nonzero(p & ~t & m))
    fn = int(np.count_nonzero(~p & t & m))
    return PRF(
        precision=_ratio(tp, tp + fp, zero_division),
        recall=_ratio(tp, tp + fn, zero_division),
        f1=_ratio(2 * tp, 2 * tp + fp + fn, zero_division),
        tp=tp,
        fp=fp,
        fn=fn,
    )


def iou(pred, truth, mask=None) -> float:
    """Intersection over union |pred ∧ truth| / |pred ∨ truth| of two boolean arrays.

    ``mask`` (same shape) restricts the elements counted. When the union is empty (both
    masks empty) the prediction is exactly right and the result is 1.0.
    """
    p = _as_binary(pred, "pred")
    t = _as_binary(truth, "truth")
    _same_shape(p, t, "pred", "truth")
    m = _eval_mask(mask, p.shape)
    inter = int(np.count_nonzero(p & t & m))
    union = int(np.count_nonzero((p | t) & m))
    return _ratio(inter, union, 1.0)


# --------------------------------------------------------------------------- regression


def mae(pred, truth, *, ignore_nan: bool = False) -> float:
    """Mean absolute error, in the units of the input.

    ``pred`` and ``truth`` are arrays of equal shape (normally (N,); others are flattened).
    With ``ignore_nan`` pairs where either value is NaN are dropped; otherwise NaN raises.
    """
    p, t = _as_float_pair(pred, truth, ignore_nan)
    return float(np.mean(np.abs(p - t)))


def rmse(pred, truth, *, ignore_nan: bool = False) -> float:
    """Root mean square error, in the units of the input (shapes and NaN as :func:`mae`)."""
    p, t = _as_float_pair(pred, truth, ignore_nan)
    return float(np.sqrt(np.mean((p - t) ** 2)))


def r2(pred, truth, *, ignore_nan: bool = False) -> float:
    """Coefficient of determination 1 − SS_res / SS_tot of ``pred`` as a model of ``truth``.

    Shapes and NaN as :func:`mae`. When ``truth`` is constant (SS_tot = 0) the result is 1.0
    for a perfect prediction and 0.0 otherwise (scikit-learn's ``force_finite`` rule).
    Can be negative for predictions worse than the mean.
    """
    p, t = _as_float_pair(pred, truth, ignore_nan)
    ss_res = float(np.sum((t - p) ** 2))
    ss_tot = float(np.sum((t - t.mean()) ** 2))
    if ss_tot == 0.0:
        return 1.0 if ss_res == 0.0 else 0.0
    return 1.0 - ss_res / ss_tot


def angle_error_deg(a_deg, b_deg, period_deg: float = 360.0):
    """Absolute angular difference in degrees, wrapped to [0, period/2].

    Use ``period_deg=360`` for headings and ``period_deg=180`` for undirected lines (a row
    at 179° and one at 1° differ by 2°). Inputs broadcast; a scalar pair gives a float,
    arrays give a float64 array. NaN inputs give NaN.
    """
    if not (np.isfinite(period_deg) and period_deg > 0):
        raise InputError(f"period_deg must be a positive number of degrees, got {period_deg}")
    a = _as_array(a_deg, "a_deg").astype(np.float64, copy=False)
    b = _as_array(b_deg, "b_deg").astype(np.float64, copy=False)
    try:
        diff = np.abs(np.mod(a - b, period_deg))
    except ValueError as exc:
        raise InputError(f"a_deg {a.shape} and b_deg {b.shape} do not broadcast") from exc
    err = np.minimum(diff, period_deg - diff)
    return float(err) if err.ndim == 0 else err


# --------------------------------------------------------------------------- disparity


def _disparity_inputs(disparity, gt=None):
    d = _as_array(disparity, "disparity")
    numeric = np.issubdtype(d.dtype, np.floating) or np.issubdtype(d.dtype, np.integer)
    if d.ndim != 2 or not numeric:
        raise InputError(f"disparity must be a numeric (H, W) array, got {d.dtype} {d.shape}")
    d = d.astype(np.float64, copy=False)
    if gt is None:
        return d
    g = _as_array(gt, "gt").astype(np.float64, copy=False)
    _same_shape(d, g, "disparity", "gt")
    return d, g


def _valid_disparity(d: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.isfinite(d) & (d > 0)


def bad_pixel_rate(
    disparity, gt, threshold_px: float, mask=None, invalid_is_bad: bool = True
) -> float:
    """Fraction of evaluated pixels whose disparity error |d − gt| exceeds ``threshold_px``.

    Args:
        disparity: (H, W) predicted disparity in pixels; NaN or ≤ 0 means "no match".
        gt: (H, W) ground-truth disparity in pixels; 0 or NaN means unknown, and those
            pixels are never evaluated (Middlebury convention).
        threshold_px: error tolerance in pixels (≥ 0); an error equal to it is not bad.
        mask: optional (H, W) boolean, e.g. Middlebury's non-occluded region.
        invalid_is_bad: if True (default) a pixel with known GT and no predicted disparity
            counts as bad; if False such pixels are left out of the count.

    Returns the fraction in [0, 1]. Raises InputError if no pixel has known GT inside the
    mask; returns NaN if ``invalid_is_bad`` is False and no evaluated pixel has a prediction.
    """
    if not (np.isfinite(threshold_px) and threshold_px >= 0):
        raise InputError(f"threshold_px must be a finite number ≥ 0, got {threshold_px}")
    d, g = _disparity_inputs(disparity, gt)
    m = _eval_mask(mask, d.shape)
    known = _valid_disparity(g) & m
    n_known = int(np.count_nonzero(known))
    if n_known == 0:
        raise InputError("no pixel has ground-truth disparity (> 0, finite) inside the mask")
    valid = _valid_disparity(d) & known
    with np.errstate(invalid="ignore"):
        wrong = valid & (np.abs(d - g) > threshold_px)
    n_wrong = int(np.count_nonzero(wrong))
    if invalid_is_bad:
        return (n_wrong + n_known - int(np.count_nonzero(valid))) / n_known
    n_valid = int(np.count_nonzero(valid))
    return n_wrong / n_valid if n_valid else float("nan")


def disparity_density(disparity, mask=None) -> float:
    """Fraction of evaluated pixels with a valid (finite, > 0) disparity.

    ``disparity`` is (H, W) in pixels; ``mask`` (H, W) boolean selects the evaluated pixels
    (all when None). Raises InputError when the mask selects nothing.
    """
    d = _disparity_inputs(disparity)
    m = _eval_mask(mask, d.shape)
    n = int(np.count_nonzero(m))
    if n == 0:
        raise InputError("mask selects no pixel: nothing to evaluate")
    return int(np.count_nonzero(_valid_disparity(d) & m)) / n


# --------------------------------------------------------------------------- crop rows (CRBD)


class CrbdGroundTruth(NamedTuple):
    """CRBD ground truth of one image.

    ``first_row``: 0-based index of the first image row with crops; ``c`` and ``d``: (V,)
    float64 arrays in pixels for image rows ``first_row .. first_row + V - 1``, the offset of
    the central crop row from the image centre and the spacing between adjacent rows.
    """

    first_row: int
    c: np.ndarray
    d: np.ndarray

    @property
    def rows(self) -> np.ndarray:
        """(V,) int 0-based image-row indices that the GT covers."""
        return np.arange(self.first_row, self.first_row + self.c.size)


def read_crbd_gt(path: str | Path, image_height_px: int = CRBD_IMAGE_HEIGHT_PX) -> CrbdGroundTruth:
    """Read a CRBD ``.crp`` file: one ``c d`` line per image row, last line = bottom row.

    The file covers the image from the first row with crops down to the bottom row, so
    ``first_row = image_height_px − number_of_lines`` (0-based), as the authors'
    ``createGTImage.m`` computes it. Unpack as ``first_row, c, d = read_crbd_gt(path)``.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"CRBD ground-truth file not found: {path}")
    try:
        data = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path}: not a CRBD .crp file of 'c d' lines ({exc})") from exc
    if data.shape[0] == 0 or data.shape[1] != 2:
        raise InputError(f"{path}: expected lines of two numbers 'c d', got shape {data.shape}")
    if data.shape[0] > image_height_px:
        raise InputError(
            f"{path}: {data.shape[0]} lines but the image has {image_height_px} rows; "
            "pass the right image_height_px"
        )
    c, d = data[:, 0].copy(), data[:, 1].copy()
    if not (np.all(np.isfinite(data)) and np.all(d > 0)):
        raise InputError(f"{path}: every line needs finite c and a positive spacing d")
    return CrbdGroundTruth(first_row=image_height_px - data.shape[0], c=c, d=d)


def crbd_gt_rows(
    c, d, m: int = 3, shift: int = 0, image_width_px: int = CRBD_IMAGE_WIDTH_PX
) -> np.ndarray:
    """GT column u (pixels) of ``m`` adjacent crop rows in each image row.

    Row ``j`` (0-based, left to right) is GT row ``k = shift + j − (m − 1) // 2``, at
    ``u = c + k d + image_width_px / 2``. With ``shift = 0`` and odd ``m`` these are the
    central GT row (``k = 0``, the one ``c`` refers to, nearest the image centre) and the
    ``(m − 1) / 2`` rows on either side. ``c``, ``d``: (V,) pixels. Returns (V, m) float64.
    """
    c = _as_array(c, "c").astype(np.float64, copy=False)
    d = _as_array(d, "d").astype(np.float64, copy=False)
    if c.ndim != 1 or c.shape != d.shape:
        raise InputError(f"c and d must be (V,) arrays of one shape, got {c.shape}, {d.shape}")
    if m < 1:
        raise InputError(f"m (number of crop rows) must be ≥ 1, got {m}")
    k = shift + np.arange(m) - (m - 1) // 2
    return c[:, None] + k[None, :] * d[:, None] + image_width_px / 2.0


def crbd_u_from_columns(columns_px) -> np.ndarray:
    """CRBD ``u`` (pixels from the left image edge) of cropsight image columns (pixel centres
    at integers): ``u = column + 0.5``. ``columns_px``: any shape, NaN kept. Returns float64."""
    return _as_array(columns_px, "columns_px").astype(np.float64) + CRBD_PIXEL_CENTRE_U


def crda(pred_u, gt_u, spacing_px, sigma: float = CRDA_SIGMA) -> float:
    """Crop row detection accuracy of detections already paired with GT rows.

    Vidović, Cupec & Hocenski (Pattern Recognition 2016), the CRBD score:
    ``s(u*, u, d) = max(1 − ((u − u*) / (σ d))², 0)`` for each image row ``v`` and each crop
    row ``j``, averaged over all V·m entries. It is 1 for a perfect detection and 0 once a
    row is off by σ·d or more (σ = 0.1: a tenth of the row spacing).

    Args:
        pred_u: (V, m) detected column of crop row j in image row v, pixels; NaN = not
            detected there (scores 0).
        gt_u: (V, m) GT column of the same rows (see :func:`crbd_gt_rows`), pixels.
        spacing_px: (V,) GT spacing d_v between adjacent crop rows, pixels, > 0.
        sigma: tolerance as a fraction of the spacing, > 0.

    Returns the score in [0, 1]. For the benchmark's own rule, which also chooses which GT
    rows the detections are paired with, use :func:`crda_crbd`.
    """
    if not (np.isfinite(sigma) and sigma > 0):
        raise InputError(f"sigma must be a positive fraction of the row spacing, got {sigma}")
    u = _as_array(pred_u, "pred_u").astype(np.float64, copy=False)
    g = _as_array(gt_u, "gt_u").astype(np.float64, copy=False)
    d = _as_array(spacing_px, "spacing_px").astype(np.float64, copy=False)
    if u.ndim != 2:
        raise InputError(f"pred_u must be (V, m), got shape {u.shape}")
    _same_shape(u, g, "pred_u", "gt_u")
    if d.shape != (u.shape[0],):
        raise InputError(f"spacing_px must be (V,) = ({u.shape[0]},), got shape {d.shape}")
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(d)) and np.all(d > 0)):
        raise InputError("gt_u must be finite and spacing_px finite and > 0")
    if np.isinf(u).any():
        raise InputError("pred_u contains ±inf; use NaN for 'not detected in this image row'")
    z = (u - g) / (sigma * d[:, None])
    score = np.where(np.isnan(z), 0.0, np.maximum(1.0 - z * z, 0.0))
    return float(score.mean())


def crda_crbd(
    pred_u,
    gt: CrbdGroundTruth,
    sigma: float = CRDA_SIGMA,
    adjacent_gt_rows: int = CRDA_ADJACENT_GT_ROWS,
    image_width_px: int = CRBD_IMAGE_WIDTH_PX,
) -> float:
    """CRDA of one CRBD image, as the authors' reference ``CRDA.m`` computes it.

    The m detected rows (columns of ``pred_u``, left to right, adjacent) are scored with
    :func:`crda` against m adjacent GT rows shifted by ``s = −n..n`` rows with
    ``n = adjacent_gt_rows // m`` (CRDA.m's ``iShift``), and the best shift is kept: the
    detections are matched, as a group, to the adjacent GT rows they fit best.

    Args:
        pred_u: (H, m) detected CRBD ``u`` for every image row (H = ``gt.first_row + V``,
            rows above the crop are ignored) or (V, m) for the GT rows only; pixels from the
            left image edge (see :func:`crbd_u_from_columns`), NaN = none.
            ``m`` must be odd (CRDA.m's rule).
        gt: from :func:`read_crbd_gt`.

    Returns the score in [0, 1].
    """
    u = _as_array(pred_u, "pred_u")
    if u.ndim != 2:
        raise InputError(f"pred_u must be (H, m) or (V, m), got shape {u.shape}")
    n_gt = gt.c.size
    if u.shape[0] == gt.first_row + n_gt:
        u = u[gt.first_row :]
    elif u.shape[0] != n_gt:
        raise InputError(
            f"pred_u has {u.shape[0]} rows; expected {gt.first_row + n_gt} (whole image) or "
            f"{n_gt} (GT rows from row {gt.first_row})"
        )
    m = u.shape[1]
    if m % 2 == 0:
        raise InputError(f"CRBD scores an odd number of crop rows, got m = {m}")
    if adjacent_gt_rows < m:
        raise InputError(f"adjacent_gt_rows ({adjacent_gt_rows}) must be ≥ m ({m})")
    n = adjacent_gt_rows // m
    return max(
        crda(u, crbd_gt_rows(gt.c, gt.d, m, s, image_width_px), gt.d, sigma)
        for s in range(-n, n + 1)
    )
