"""Dense stereo on a rectified pair: OpenCV SGBM with border padding, LR check, WLS, filling.

001_ (Wen et al. 2023, §2.3) computes its parallax map with SGBM; this wraps it with the
steps a plain ``cv2.StereoSGBM`` run lacks: the left band of width ``num_disparities``
(which a plain run leaves unmatched) is matched by padding both images on the left (all of
it, or with ``pad_left_fraction`` < 1 all but its far-range leftmost part, for speed), a
full left-right check and colour-guided WLS filtering are optional, and holes can be
filled. Subpixel disparity is SGBM's parabolic cost interpolation (1/16 px steps).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from cropsight.camera.frame import Frame
from cropsight.camera.stereo import StereoRig
from cropsight.depth.config import SGBM_MODES, StereoConfig
from cropsight.depth.holes import fill_disparity_holes
from cropsight.depth.pair import check_stereo_pair
from cropsight.errors import CalibrationError, InputError

__all__ = ["DisparityResult", "match_stereo", "match_frame", "create_sgbm", "left_padding_px"]

#: OpenCV's disparities are fixed-point with 4 fractional bits
SGBM_DISPARITY_SCALE = 16.0
#: OpenCV's WLS confidence map runs from 0 to this value
WLS_CONFIDENCE_MAX = 255.0


@dataclasses.dataclass(frozen=True, eq=False)
class DisparityResult:
    """Dense disparity of the left image of a rectified pair.

    ``disparity``: (H, W) float32, pixels (u_left − u_right), NaN = invalid.
    ``matched``: (H, W) bool, pixels SGBM matched that passed its checks (uniqueness,
    left-right, speckle). ``filled``: (H, W) bool, valid pixels whose value was
    interpolated (WLS or hole filling) rather than matched. ``confidence``: (H, W) float32
    in [0, 1] from the WLS left-right check, or None without WLS.
    """

    disparity: np.ndarray
    matched: np.ndarray
    filled: np.ndarray
    confidence: np.ndarray | None
    config: StereoConfig

    @property
    def valid(self) -> np.ndarray:
        """(H, W) bool: pixels with a disparity."""
        return np.isfinite(self.disparity)

    @property
    def density(self) -> float:
        """Fraction of pixels with a disparity, in [0, 1]."""
        return float(np.count_nonzero(self.valid)) / self.disparity.size


def create_sgbm(config: StereoConfig, channels: int) -> cv2.StereoSGBM:
    """The ``cv2.StereoSGBM`` that ``config`` describes, for images with ``channels`` channels."""
    p1, p2 = config.sgbm_penalties(channels)
    return cv2.StereoSGBM_create(
        minDisparity=config.min_disparity_px,
        numDisparities=config.num_disparities,
        blockSize=config.block_size_px,
        P1=p1,
        P2=p2,
        disp12MaxDiff=config.lr_max_diff_px,
        preFilterCap=config.prefilter_cap,
        uniquenessRatio=config.uniqueness_ratio_pct,
        speckleWindowSize=config.speckle_window_px,
        speckleRange=config.speckle_range_px,
        mode=SGBM_MODES[config.mode],
    )


def left_padding_px(config: StereoConfig) -> int:
    """Columns of left padding ``config`` asks for: ``pad_left_fraction`` of the band
    ``min_disparity_px + num_disparities`` that a plain SGBM run leaves unmatched (0 when
    ``pad_left_border`` is off). The leftmost ``band − padding`` columns stay unmatched."""
    if not config.pad_left_border:
        return 0
    band = max(0, config.min_disparity_px + config.num_disparities)
    return int(round(config.pad_left_fraction * band))


def _pad_left(image: np.ndarray, pad: int) -> np.ndarray:
    if pad == 0:
        return image
    return cv2.copyMakeBorder(image, 0, 0, pad, 0, cv2.BORDER_REPLICATE)


def _resolve_config(config: StereoConfig | str | None) -> StereoConfig:
    if config is None:
        return StereoConfig()
    if isinstance(config, str):
        return StereoConfig.preset(config)
    if not isinstance(config, StereoConfig):
        raise InputError(f"config must be a StereoConfig or a preset name, got {type(config)}")
    return config


def match_stereo(
    left: np.ndarray,
    right: np.ndarray,
    config: StereoConfig | str | None = None,
    rig: StereoRig | None = None,
) -> DisparityResult:
    """Dense disparity of a rectified pair with SGBM (001_), padded, checked and filtered.

    ``left``, ``right``: both (H, W) grey or both (H, W, 3) RGB uint8, rectified (rows
    agree). ``config``: a :class:`StereoConfig` or a preset name (``"fast"``,
    ``"quality"``); default ``fast``. ``rig``: optional; when given it must be rectified
    for this image size (else CalibrationError). With ``fast`` (padding 3/4 of the search
    range) the leftmost ``num_disparities − left_padding_px(config)`` columns (16 at the
    defaults) are NaN: only far pixels could be matched there.

    >>> rng = np.random.default_rng(0)
    >>> left = cv2.GaussianBlur(rng.integers(0, 255, (60, 120), dtype=np.uint8), (3, 3), 0)
    >>> right = np.roll(left, -8, axis=1)
    >>> res = match_stereo(left, right, "fast")
    >>> float(np.nanmedian(res.disparity))
    8.0
    """
    config = _resolve_config(config)
    pair = check_stereo_pair(left, right, rig, min_size_px=config.block_size_px)
    use_color = config.use_color and pair.color_left is not None
    img_l, img_r = (pair.color_left, pair.color_right) if use_color else (
        pair.grey_left, pair.grey_right
    )
    sgbm = create_sgbm(config, 3 if use_color else 1)
    pad = left_padding_px(config)
    raw_padded = sgbm.compute(_pad_left(img_l, pad), _pad_left(img_r, pad))
    raw = raw_padded[:, pad:]  # a view: SGBM's fixed-point disparity of the original columns
    invalid_raw = int(config.min_disparity_px * SGBM_DISPARITY_SCALE) - 1
    unmatched = raw <= invalid_raw  # SGBM's own invalid value is (min_disparity − 1)·16
    if config.min_texture > 0:
        flat = _untextured_mask(pair.grey_left, config)
        np.logical_or(unmatched, flat, out=unmatched)
    confidence = None
    if config.wls_filter:
        np.copyto(raw, np.int16(invalid_raw), where=unmatched)
        raw_padded[:, :pad] = invalid_raw
        fixed, confidence = _wls(raw_padded, img_l, img_r, pair, pad, config)
        fixed = fixed[:, pad:]
        confidence = np.ascontiguousarray(confidence[:, pad:])
        # WLS smoothing can pull values onto the search floor: those are holes, not matches
        disparity = _fixed_to_pixels(fixed, fixed <= invalid_raw + 1)
    else:
        disparity = _fixed_to_pixels(raw, unmatched)
    matched = np.logical_not(unmatched)
    if config.median_filter_px:
        disparity = _median_keep_nan(disparity, config.median_filter_px)
    if config.fill_holes:
        disparity = fill_disparity_holes(disparity)
    if config.wls_filter or config.median_filter_px or config.fill_holes:
        valid = np.isfinite(disparity)
        np.logical_and(matched, valid, out=matched)
        filled = valid & ~matched
    else:  # every valid pixel is a matched one
        filled = np.zeros(matched.shape, np.bool_)
    return DisparityResult(
        disparity=disparity, matched=matched, filled=filled, confidence=confidence, config=config,
    )


def _fixed_to_pixels(fixed: np.ndarray, invalid: np.ndarray) -> np.ndarray:
    """(H, W) int16 fixed-point disparity (maybe a strided view) → float32 pixels, NaN where
    ``invalid``; one pass for the scale, one for the mask."""
    disparity = np.multiply(fixed, np.float32(1.0 / SGBM_DISPARITY_SCALE), dtype=np.float32)
    np.copyto(disparity, np.float32(np.nan), where=invalid)
    return disparity


def _wls(
    raw_left: np.ndarray,
    img_l: np.ndarray,
    img_r: np.ndarray,
    pair,
    pad: int,
    config: StereoConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """WLS-filtered fixed-point disparity and its confidence in [0, 1], both of the padded
    width of ``raw_left`` (the left disparity of the border-padded pair).

    The right view, used only for WLS's left-right check, is matched unpadded (its
    unmatched band is on its right side) and, with ``wls_right_grey``, on grey (cheaper
    than colour); its disparity is padded with SGBM's invalid value to the left width.
    """
    left_sgbm = create_sgbm(config, 3 if img_l.ndim == 3 else 1)
    if config.wls_right_grey and img_r.ndim == 3:
        right_matcher = cv2.ximgproc.createRightMatcher(create_sgbm(config, 1))
        raw_right = right_matcher.compute(pair.grey_right, pair.grey_left)
    else:
        right_matcher = cv2.ximgproc.createRightMatcher(left_sgbm)
        raw_right = right_matcher.compute(img_r, img_l)
    if pad:
        invalid_right = int((right_matcher.getMinDisparity() - 1) * SGBM_DISPARITY_SCALE)
        raw_right = cv2.copyMakeBorder(
            raw_right, 0, 0, pad, 0, cv2.BORDER_CONSTANT, value=invalid_right
        )
    wls = cv2.ximgproc.createDisparityWLSFilter(left_sgbm)
    wls.setLambda(config.wls_lambda)
    wls.setSigmaColor(config.wls_sigma_color)
    wls.setLRCthresh(int(round(config.wls_lr_threshold_px * SGBM_DISPARITY_SCALE)))
    use_color_guide = config.wls_color_guide and pair.color_left is not None
    guide = _pad_left(pair.color_left if use_color_guide else pair.grey_left, pad)
    filtered = wls.filter(raw_left, guide, disparity_map_right=raw_right)
    confidence = np.multiply(wls.getConfidenceMap(), np.float32(1.0 / WLS_CONFIDENCE_MAX),
                             dtype=np.float32)
    return filtered, confidence


def _untextured_mask(grey: np.ndarray, config: StereoConfig) -> np.ndarray:
    """(H, W) bool: the mean |∂I/∂x| (central difference) over the matching window is below
    ``min_texture`` (featureless areas SGBM cannot match reliably)."""
    gradient = np.zeros(grey.shape, np.uint8)  # border columns: 0, as Sobel's reflect-101
    gradient[:, 1:-1] = cv2.absdiff(grey[:, 2:], grey[:, :-2])
    window = (config.block_size_px, config.block_size_px)
    return cv2.blur(gradient, window) < config.min_texture


def _median_keep_nan(disparity: np.ndarray, aperture: int) -> np.ndarray:
    invalid = np.isnan(disparity)
    out = cv2.medianBlur(np.where(invalid, np.float32(0), disparity), aperture)
    out[invalid] = np.nan
    return out


def match_frame(frame: Frame, config: StereoConfig | str | None = None) -> DisparityResult:
    """:func:`match_stereo` on a stereo :class:`Frame`; its rig must be rectified."""
    if not isinstance(frame, Frame):
        raise InputError(f"expected a Frame, got {type(frame).__name__}")
    if not frame.is_stereo:
        raise InputError("this frame holds colour/depth, not a stereo pair: nothing to match")
    if not frame.camera.is_rectified:
        raise CalibrationError(
            "the frame's stereo rig is not rectified: rectify the pair first (cropsight.camera "
            "rectification) and match the rectified images"
        )
    return match_stereo(frame.left, frame.right, config, rig=frame.camera)
