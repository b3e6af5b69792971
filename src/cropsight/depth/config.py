"""Configuration of dense (SGBM) and sparse (feature) stereo matching, with named presets.

Wen et al. 2023 (001_ §2.3) match with OpenCV's SGBM and its 8-neighbour P1/P2 smoothness
energy but publish no parameter values; the defaults here are the Middlebury Cones
reference configuration shipped with the data (64 disparities, 5 px window, P1 = 8 and
P2 = 32 per pixel of the window, cross-check threshold 1 px) in OpenCV's convention
``P = factor · channels · block_size²``. The ``quality`` preset was tuned on Middlebury
Cones (see ``benchmarks/bench_stereo.py``).
"""

from __future__ import annotations

from typing import Literal

import cv2
from pydantic import Field, field_validator, model_validator

from cropsight.config import StageConfig
from cropsight.errors import ConfigError

__all__ = ["StereoConfig", "SparseStereoConfig", "STEREO_PRESETS", "SGBM_MODES"]

#: SGBM variants by name → OpenCV's mode constant
SGBM_MODES: dict[str, int] = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}


class StereoConfig(StageConfig):
    """Dense stereo on a rectified pair: OpenCV SGBM plus left-border padding and filters."""

    min_disparity_px: int = Field(0, description="smallest disparity searched, pixels")
    num_disparities: int = Field(
        64, ge=16, description="number of disparities searched (multiple of 16), pixels"
    )
    block_size_px: int = Field(
        5, ge=1, le=11, description="side of the matching window (odd), pixels"
    )
    p1_per_pixel: float = Field(
        8.0, gt=0, description="SGM penalty for a 1 px disparity step, per channel and window pixel"
    )
    p2_per_pixel: float = Field(
        32.0, gt=0,
        description="SGM penalty for a larger disparity jump, per channel and window pixel "
        "(must exceed p1_per_pixel)",
    )
    mode: Literal["sgbm", "hh", "3way", "hh4"] = Field(
        "3way", description="SGBM variant: sgbm (5 paths), hh (8 paths), 3way (fast), hh4"
    )
    use_color: bool = Field(
        False, description="match on the RGB images (when given) instead of grey"
    )
    prefilter_cap: int = Field(
        63, ge=1, le=63, description="clip of the x-derivative prefilter, grey levels"
    )
    uniqueness_ratio_pct: int = Field(
        10, ge=0, le=100,
        description="best cost must beat the second best by this margin, percent",
    )
    lr_max_diff_px: int = Field(
        1, ge=-1,
        description="SGBM's internal left-right consistency check: largest allowed "
        "difference, pixels (-1 disables)",
    )
    min_texture: float = Field(
        0.5, ge=0,
        description="pixels whose mean |horizontal gradient| over the matching window is "
        "below this stay unmatched (featureless areas), grey levels per pixel (0 = off)",
    )
    speckle_window_px: int = Field(
        100, ge=0, description="connected blobs smaller than this are removed, pixels (0 = off)"
    )
    speckle_range_px: int = Field(
        2, ge=0, description="largest disparity step inside one speckle blob, pixels"
    )
    pad_left_border: bool = Field(
        True,
        description="pad both images on the left (by pad_left_fraction of the search "
        "range) so the left band that a plain SGBM run leaves unmatched gets matched",
    )
    pad_left_fraction: float = Field(
        0.75, ge=0, le=1,
        description="left padding as a fraction of min_disparity_px + num_disparities "
        "(unitless). SGBM costs grow with the padded width; the leftmost (1 − fraction) · "
        "(search range) columns stay unmatched, and the only pixels that could be matched "
        "there have disparity below that width, i.e. lie farther than 1 / (1 − fraction) "
        "times the nearest searched range (4× at 0.75). 1 = match the whole band",
    )
    wls_filter: bool = Field(
        False,
        description="edge-aware weighted-least-squares filtering with a full right-view "
        "left-right check (cv2.ximgproc, costs a second SGBM run)",
    )
    wls_lambda: float = Field(8000.0, gt=0, description="WLS smoothness weight (unitless)")
    wls_sigma_color: float = Field(
        1.5, gt=0, description="WLS sensitivity to guide-image edges (unitless)"
    )
    wls_lr_threshold_px: float = Field(
        1.5, ge=0, description="WLS left-right check threshold for its confidence, pixels"
    )
    wls_color_guide: bool = Field(
        True, description="guide WLS with the RGB left image (when given) instead of grey"
    )
    wls_right_grey: bool = Field(
        True,
        description="match the right view (used only for WLS's left-right confidence) on "
        "grey even when the left view is matched in colour: about a third cheaper",
    )
    fill_holes: bool = Field(
        False,
        description="fill the remaining invalid pixels row-wise from the nearer-background "
        "(smaller-disparity) valid neighbour",
    )
    median_filter_px: Literal[0, 3, 5] = Field(
        0, description="median post-filter aperture on the final disparity, pixels (0 = off)"
    )

    @field_validator("num_disparities")
    @classmethod
    def _multiple_of_16(cls, v: int) -> int:
        if v % 16:
            raise ValueError(f"num_disparities must be a multiple of 16, got {v}")
        return v

    @field_validator("block_size_px")
    @classmethod
    def _odd(cls, v: int) -> int:
        if v % 2 == 0:
            raise ValueError(f"block_size_px must be odd, got {v}")
        return v

    @model_validator(mode="after")
    def _p2_above_p1(self) -> StereoConfig:
        if self.p2_per_pixel <= self.p1_per_pixel:
            raise ValueError(
                f"p2_per_pixel ({self.p2_per_pixel}) must exceed p1_per_pixel "
                f"({self.p1_per_pixel}), as SGM requires"
            )
        return self

    @classmethod
    def preset(cls, name: str) -> StereoConfig:
        """A named preset: ``fast`` (one SGBM run, real time; the leftmost quarter of the
        search range stays invalid) or ``quality`` (colour, whole band, WLS, filled)."""
        if name not in STEREO_PRESETS:
            raise ConfigError(
                f"unknown stereo preset {name!r}; choose one of {sorted(STEREO_PRESETS)}"
            )
        return cls.from_dict(STEREO_PRESETS[name])

    def sgbm_penalties(self, channels: int) -> tuple[int, int]:
        """(P1, P2) in OpenCV's units for images with ``channels`` channels."""
        area = channels * self.block_size_px**2
        return int(round(self.p1_per_pixel * area)), int(round(self.p2_per_pixel * area))


#: overrides of the defaults for each named preset
STEREO_PRESETS: dict[str, dict[str, object]] = {
    # the real-time preset: one SGBM run with SGBM's own left-right check and speckle
    # filter, padded by 3/4 of the search range (≈ 1.13× a plain run's cost instead of
    # ≈ 1.17× on 450 px wide Cones): the leftmost quarter of the search range stays
    # unmatched, losing only far pixels (beyond 4× the nearest searched range) there
    "fast": {},
    # colour matching with a 3 px window, the whole left band padded, full right-view
    # left-right check + colour-guided WLS, holes filled: 100 % density (bad-2.0 ≈ 2.5 %
    # on Middlebury Cones, non-occluded pixels)
    "quality": {
        "pad_left_fraction": 1.0,
        "block_size_px": 3,
        "use_color": True,
        "speckle_window_px": 0,
        "wls_filter": True,
        "fill_holes": True,
    },
}


class SparseStereoConfig(StageConfig):
    """Sparse stereo: feature matching along rows of a rectified pair (for 002_).

    002_ used SURF; SURF is patented and absent from OpenCV's pip builds, so SIFT (default)
    or ORB stand in.
    """

    detector: Literal["sift", "orb"] = Field("sift", description="feature detector/descriptor")
    max_features: int = Field(
        4000, ge=1, description="most features detected per image (strongest kept), count"
    )
    ratio: float = Field(
        0.75, gt=0, le=1,
        description="Lowe's ratio test: best descriptor distance < ratio · second best",
    )
    row_tolerance_px: float = Field(
        1.0, ge=0, description="epipolar-row constraint |v_left − v_right|, pixels"
    )
    min_disparity_px: float = Field(
        0.0, ge=0, description="matches need disparity u_left − u_right above this, pixels"
    )
    max_disparity_px: float = Field(
        256.0, gt=0, description="largest disparity accepted, pixels"
    )
    mutual: bool = Field(
        True, description="keep a match only when each feature is the other's best candidate"
    )
