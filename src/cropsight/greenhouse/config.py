"""Greenhouse stage configuration (defaults: 004_ Bahman 2019, §3.3–3.7 and §4.2)."""

from __future__ import annotations

from pydantic import Field

from cropsight.cloud.filters import RoiConfig
from cropsight.cloud.ground import GroundConfig
from cropsight.cloud.outliers import StatisticalOutlierConfig
from cropsight.config import StageConfig
from cropsight.threads import ThreadLimits

__all__ = [
    "SegmentationConfig",
    "HeightConfig",
    "PotConfig",
    "GrowthConfig",
    "GreenhouseConfig",
    "LettuceRaftsConfig",
    "REFERENCES",
    "SEGMENTATION_MODES",
]

#: what a plant height is measured from (Eq. 22 generalised)
REFERENCES = ("pot", "rim", "bench", "soil", "local")
#: how plant pixels are found
SEGMENTATION_MODES = ("auto", "colour", "depth_only")


def _greenhouse_ground() -> GroundConfig:
    # 004_ §4.2 used 5° for a levelled camera; a 3° bench slope plus 5° misalignment reach 8°
    return GroundConfig(max_normal_angle_deg=10.0)


class SegmentationConfig(StageConfig):
    """Plant pixels: HSV hue band and the depth band above the reference (004_ §3.6)."""

    mode: str = Field(
        "auto",
        pattern="^(auto|colour|depth_only)$",
        description="'colour': hue band AND depth band (004_); 'depth_only': what stands above "
        "the reference; 'auto': colour when the frame has colour, else depth only",
    )
    hue_min_ratio: float = Field(
        0.25, ge=0.0, le=1.0, description="lower hue, fraction of the circle (004_ Fig. 29: 0.25)"
    )
    hue_max_ratio: float = Field(
        0.45, ge=0.0, le=1.0, description="upper hue, fraction of the circle (004_ Fig. 29: 0.45)"
    )
    saturation_min_ratio: float = Field(
        0.15,
        ge=0.0,
        le=1.0,
        description="least HSV saturation of a plant pixel (grey bench, white pots have less)",
    )
    value_min_ratio: float = Field(
        0.08,
        ge=0.0,
        le=1.0,
        description="least HSV value of a plant pixel (darker is unreliable hue)",
    )
    min_height_m: float = Field(
        0.005,
        ge=0.0,
        description="plants start this far above the reference, m (rejects rim and soil noise)",
    )
    max_height_m: float = Field(
        0.30,
        gt=0.0,
        description="plants end this far above the reference, m (004_ §3.6.3: basil ≤ 30 cm)",
    )
    noise_sigmas: float = Field(
        2.0,
        ge=0.0,
        description="depth-only mode: plants start at least this many depth σ above the reference",
    )
    opening_px: int = Field(
        3, ge=1, description="morphological opening of the plant mask, px (odd; 1 = none)"
    )
    learn_bins_count: int = Field(
        90, ge=8, description="hue histogram bins when learning the band from a training image"
    )
    learn_search_min_ratio: float = Field(
        0.12, ge=0.0, le=1.0, description="learnt band: peak searched from this hue (yellow-green)"
    )
    learn_search_max_ratio: float = Field(
        0.55, ge=0.0, le=1.0, description="learnt band: peak searched up to this hue (cyan)"
    )
    learn_tail_ratio: float = Field(
        0.05,
        gt=0.0,
        lt=1.0,
        description="learnt band ends where the histogram falls below this share of its peak",
    )


class HeightConfig(StageConfig):
    """Plant height (Eq. 22 generalised), its robust maximum and its uncertainty."""

    reference: str = Field(
        "pot",
        pattern="^(pot|rim|bench|soil|local)$",
        description="height measured from: 'pot' bench + pot height (004_ Eq. 22), 'rim' the "
        "detected rim level, 'bench' the fitted plane (rafts, trays), 'soil' bench + soil "
        "level, 'local' the median of the non-plant ring around each plant (floating rafts)",
    )
    local_ring_gap_m: float = Field(
        0.01, ge=0.0, description="reference 'local': ring starts this far outside the plant, m"
    )
    local_ring_width_m: float = Field(
        0.04, gt=0.0, description="reference 'local': ring width, m"
    )
    local_min_ring_pixels_count: int = Field(
        20, ge=1, description="reference 'local': fewest ring pixels (else the bench plane)"
    )
    local_search_below_m: float = Field(
        0.10,
        ge=0.0,
        description="reference 'local': plants searched from this far below the fitted plane, m "
        "(rafts float at different levels)",
    )
    local_ground_window_m: float = Field(
        0.30,
        gt=0.0,
        description="reference 'local', depth-only: local ground = grey opening of the height "
        "map by a square of this side, m (wider than a plant)",
    )
    pot_height_m: float = Field(
        0.09, ge=0.0, description="pot height above the bench, m (004_: 4-inch pots)"
    )
    soil_height_m: float = Field(
        0.08, ge=0.0, description="soil surface above the bench, m (reference 'soil')"
    )
    rim_search_m: float = Field(
        0.02, gt=0.0, description="rim level searched within ± this of the pot height, m"
    )
    min_rim_pixels_count: int = Field(50, ge=1, description="fewest rim pixels for reference 'rim'")
    rim_detection: str = Field(
        "pot_height",
        pattern="^(pot_height|around_plant)$",
        description="reference 'rim': 'pot_height' the highest flat level within ± rim_search_m "
        "of pot_height_m over the frame; 'around_plant' per object standing on the bench "
        "(pot, box, trolley of unknown height), its lowest flat level raised to the highest "
        "flat level within rim_search_m above it, and its plant is what stands above that",
    )
    rim_min_share_ratio: float = Field(
        0.02,
        ge=0.0,
        le=1.0,
        description="'around_plant': a flat level holds at least this share of its object's "
        "pixels in one rim_bin_m bin (walls seen edge-on do not)",
    )
    rim_bin_m: float = Field(
        0.002, gt=0.0, description="height histogram bin of the rim search, m"
    )
    robust_window_px: int = Field(
        5,
        ge=1,
        description="neighbourhood of the robust maximum at the working resolution, px (odd)",
    )
    refine_full_resolution: bool = Field(
        True,
        description="decimated frames: each plant's raw and robust maxima are re-read at the "
        "input resolution inside its bounding box (the robust window scaled to keep its "
        "size in metres)",
    )
    robust_min_fill_ratio: float = Field(
        0.6, gt=0.0, le=1.0, description="a neighbourhood counts when this share of it is plant"
    )
    depth_noise_per_m: float = Field(
        0.004, ge=0.0, description="depth σ = c·z², c in 1/m (D435-like: 0.004 → 2.6 mm at 0.8 m)"
    )
    depth_correlation_px: float | None = Field(
        None,
        ge=0.0,
        description="correlation length ℓ of the depth noise at the working resolution, px "
        "(Gaussian ρ(r) = exp(−r²/2ℓ²); a window of A px holds A / 2πℓ² independent "
        "samples); None = measured per frame from the semivariogram of the bench residuals "
        "with the sill c·z² (stereo matching windows correlate neighbours: PEESE D435 at "
        "2 m ≈ 4 px); 0 = independent pixels",
    )
    correlation_max_px: float = Field(
        20.0, gt=0.0, description="a measured correlation length is capped at this, px"
    )
    levelling: bool = Field(
        True,
        description="heights along the bench normal (004_ §3.5); False: along the optical axis "
        "(no correction)",
    )


class PotConfig(StageConfig):
    """Pots/plants as clusters of the plant mask, and group height (004_ §1.2)."""

    min_area_m2: float = Field(4e-4, ge=0.0, description="smallest plant cluster, m² (2 cm × 2 cm)")
    max_single_area_m2: float = Field(
        0.03,
        gt=0.0,
        description="a cluster larger than this is a group of plants grown together, m²",
    )
    group_cell_m: float = Field(
        0.10,
        gt=0.0,
        description="group height: canopy sampled in square cells of this side, m (one pot)",
    )
    group_min_fill_ratio: float = Field(
        0.25, gt=0.0, le=1.0, description="a group cell counts when this share of it is canopy"
    )
    join_gap_m: float = Field(
        0.02,
        ge=0.0,
        description="plant pixels separated by gaps narrower than this are one plant, m "
        "(leaves parted by depth holes or by the band's lower edge; 0 = plain connectivity)",
    )
    split_touching: bool = Field(
        False,
        description="split touching plants by a distance-transform watershed (one seed per "
        "distance maximum)",
    )
    split_min_distance_m: float = Field(
        0.06, gt=0.0, description="watershed seeds at least this far apart, m (≈ plant radius)"
    )
    split_min_radius_m: float = Field(
        0.02, gt=0.0, description="a watershed seed lies at least this deep inside the mask, m"
    )
    cell_count_stride_px: int = Field(
        4, ge=1, description="pixels per group cell counted on every n-th row and column, px"
    )
    split_plant_ratio: float | None = Field(
        None,
        gt=0.0,
        description="watershed seeds at least this share of the frame's typical plant "
        "diameter apart (median equivalent diameter of the unsplit single-plant clusters), "
        "so lobes of one big plant stay one; None = split_min_distance_m only",
    )
    fragment_area_ratio: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="a cluster smaller than this share of the frame's median single-plant "
        "area is a fragment, merged into the nearest cluster within merge_gap_m (0 = off)",
    )
    merge_gap_m: float = Field(
        0.03, ge=0.0, description="a fragment joins a cluster at most this far away, m"
    )
    min_half_width_m: float = Field(
        0.0,
        ge=0.0,
        description="a cluster reaches at least this deep inside its mask (half its width), m: "
        "drops thin strips along bench walls and raft edges (0 = off)",
    )
    border_margin_px: int = Field(
        2,
        ge=0,
        description="a cluster within this of the image edge (or the image ROI's edge) is "
        "cut by it: touches_border, excluded from growth rates and stress flags, px",
    )


class GrowthConfig(StageConfig):
    """Pots matched across dates and growth rates (issue 8 item 3)."""

    max_match_distance_m: float = Field(
        0.06, gt=0.0, description="a pot keeps its identity when it moved less than this, m"
    )
    match_in: str = Field(
        "ground",
        pattern="^(ground|image)$",
        description="'ground': match by bench position (m); 'image': by image centroid (px), "
        "for a fixed camera whose fitted ground origin shifts between dates",
    )
    max_match_distance_px: float = Field(
        30.0, gt=0.0, description="'image' matching: a plant keeps its identity within this, px"
    )
    register_shift: bool = Field(
        True,
        description="before matching, shift the new positions by the global translation "
        "(camera or bench moved) that brings most of them within half the gate of a track",
    )
    max_shift_m: float = Field(
        0.15, ge=0.0, description="'ground' registration: largest shift searched, m"
    )
    max_shift_px: float = Field(
        60.0, ge=0.0, description="'image' registration: largest shift searched, px"
    )
    min_area_ratio: float = Field(
        0.4,
        ge=0.0,
        le=1.0,
        description="a match is refused when the canopy area shrank below this share of the "
        "track's last area (a fragment or a neighbour, not the same plant)",
    )
    neighbours_count: int = Field(6, ge=1, description="pots compared with for the stress flag")
    stress_sigmas: float = Field(
        2.0,
        ge=0.0,
        description="flag only when the deficit below the neighbours' median rate exceeds "
        "this many σ of the pot's rate (fit σ scaled by its residual scatter)",
    )
    stress_ratio: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="flag a pot growing slower than this share of its neighbours' median rate",
    )
    min_dates_count: int = Field(
        2, ge=2, description="a growth rate needs heights on this many dates"
    )
    stress_min_dates_count: int = Field(
        3,
        ge=2,
        description="a stress flag needs a rate from at least this many uncut dates (a line "
        "through two heights cannot show that one of them jumped)",
    )


class GreenhouseConfig(ThreadLimits):
    """The greenhouse pipeline (004_ §3.1–3.7): cut-off, ROI, SOR, MSAC bench, levelling,
    hue + depth segmentation, per-pot and group heights."""

    min_depth_m: float = Field(
        0.2, ge=0.0, description="depth cut-off lower limit, m (004_ Eq. 2: 200 mm, D435 minimum)"
    )
    sensor_height_m: float | None = Field(
        None,
        gt=0.0,
        description="camera height above the bench, m; None = calibration, else bench depth",
    )
    cutoff_margin_m: float = Field(
        0.2,
        ge=0.0,
        description="depth cut-off upper limit above the sensor height, m (004_ Eq. 2: 200 mm)",
    )
    max_working_width_px: int = Field(
        1280,
        ge=64,
        description="wider frames are decimated by an integer factor to at most this width, px",
    )
    min_valid_ratio: float = Field(
        0.05, ge=0.0, le=1.0, description="ok needs this share of pixels with depth"
    )
    image_roi_ratio: tuple[float, float, float, float] = Field(
        (0.0, 0.0, 1.0, 1.0),
        description="plants are clustered only inside this image rectangle (u0, v0, u1, v1), "
        "fractions of the width and height (objects at the image edges, bed frames)",
    )
    roi: RoiConfig = Field(
        default_factory=RoiConfig, description="ROI cuboid in the camera frame, m (004_ Eq. 3)"
    )
    outliers: StatisticalOutlierConfig = Field(
        default_factory=StatisticalOutlierConfig,
        description="statistical outlier removal (004_: k = 30, α = 1)",
    )
    remove_outliers: bool = Field(
        True, description="apply statistical outlier removal (004_ §3.3.3)"
    )
    outliers_band_only: bool = Field(
        True,
        description="judge outliers only in the candidate plant band (the points a height is "
        "read from; the MSAC bench fit is robust to them); False: the whole frame as 004_",
    )
    outlier_statistics_stride_px: int = Field(
        4,
        ge=1,
        description="SOR μ and σ from the valid points on every n-th row and column, px",
    )
    plane_sample_count: int = Field(
        8000,
        ge=100,
        description="bench plane fitted (MSAC + least-squares refinement) on a strided grid of "
        "about this many pixels",
    )
    ground: GroundConfig = Field(
        default_factory=_greenhouse_ground,
        description="bench plane MSAC (004_: 2 cm, 1000 trials, 0.99; normal within 10°)",
    )
    segmentation: SegmentationConfig = Field(
        default_factory=SegmentationConfig, description="plant pixels"
    )
    height: HeightConfig = Field(default_factory=HeightConfig, description="plant height")
    pots: PotConfig = Field(default_factory=PotConfig, description="pots and groups")
    growth: GrowthConfig = Field(default_factory=GrowthConfig, description="growth over days")
    seed: int = Field(0, description="seed of the bench-plane MSAC sampling")


class LettuceRaftsConfig(GreenhouseConfig):
    """Preset for lettuce on floating rafts seen top-down from about 2 m (a RealSense D4xx,
    as in the PEESE lettuce series): red and green varieties (a wide hue band with a
    saturation floor), heights above the local raft surface (rafts are not one plane),
    plants up to 0.15 m² that touch their neighbours (split at seeds half a plant apart;
    fragments under 30 % of the median plant merged), matching across dates in the image,
    and the frame's top and bottom strips (raft frames, walkways) left out.
    ``cropsight config dump greenhouse-lettuce-rafts`` prints it.
    """

    segmentation: SegmentationConfig = Field(
        default_factory=lambda: SegmentationConfig(
            hue_min_ratio=0.9, hue_max_ratio=0.45, saturation_min_ratio=0.3, max_height_m=0.4),
        description="plant pixels: hue band wrapping through red (0.9 → 0.45) for red and "
        "green lettuce",
    )
    height: HeightConfig = Field(
        default_factory=lambda: HeightConfig(reference="local"),
        description="plant height above the local raft surface",
    )
    pots: PotConfig = Field(
        default_factory=lambda: PotConfig(
            min_area_m2=0.002, max_single_area_m2=0.15, split_touching=True,
            split_min_distance_m=0.07, split_plant_ratio=0.5, fragment_area_ratio=0.3,
            merge_gap_m=0.03, min_half_width_m=0.015),
        description="touching lettuces split, fragments merged",
    )
    growth: GrowthConfig = Field(
        default_factory=lambda: GrowthConfig(match_in="image"),
        description="plants matched across dates in the image (fixed camera)",
    )
    image_roi_ratio: tuple[float, float, float, float] = Field(
        (0.0, 0.16, 1.0, 0.9),
        description="plants are clustered only inside this image rectangle (u0, v0, u1, v1), "
        "fractions of the width and height (raft frames at the top and bottom)",
    )
