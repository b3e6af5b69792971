"""Configuration of the weeding pipeline (defaults from Gai, Tang & Steward 2020, 003_)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from cropsight.cloud import GroundConfig, NeighbourCountConfig, UsableAreaConfig
from cropsight.config import StageConfig
from cropsight.threads import ThreadLimits
from cropsight.vision.colour_logistic import ColourLogisticConfig

__all__ = [
    "PreprocessConfig",
    "SegmentationConfig",
    "ExtractionConfig",
    "LeafConfig",
    "VeinConfig",
    "StemRefineConfig",
    "ClassifierConfig",
    "PlantingPriorConfig",
    "ToolConfig",
    "StemTrackingConfig",
    "WeedingConfig",
    "SegmentationMode",
]

SegmentationMode = Literal["fusion", "colour", "depth", "auto"]


class PreprocessConfig(StageConfig):
    """003_ §3.1: usable-area circle (Eq. 1), depth cut-off (Eq. 2), neighbour count (Eq. 3)."""

    sensor_height_m: float | None = Field(
        None, gt=0,
        description="sensor height above the ground, m (h of 003_ Eq. 2); None = estimated "
        "per frame as the ground_depth_quantile of the valid depths",
    )
    ground_depth_quantile: float = Field(
        0.9, gt=0, lt=1,
        description="depth quantile taken as the sensor height when sensor_height_m is None",
    )
    min_depth_m: float = Field(0.5, ge=0, description="lower depth cut-off, m (003_ Eq. 2: 500 mm)")
    depth_margin_m: float = Field(
        0.2, ge=0, description="upper cut-off above the sensor height, m (003_ Eq. 2: 200 mm)"
    )
    use_usable_area: bool = Field(
        True, description="apply the usable-area circle (003_ Eq. 1; Kinect v2 corner noise)"
    )
    usable_area: UsableAreaConfig = Field(
        default_factory=UsableAreaConfig, description="circle of 003_ Eq. 1 (px at 512x424)"
    )
    use_neighbour_count: bool = Field(True, description="drop flying pixels (003_ Eq. 3)")
    neighbour_count: NeighbourCountConfig = Field(
        default_factory=NeighbourCountConfig, description="5x5 window, 15 mm, > 15 (003_ Eq. 3)"
    )
    min_valid_ratio: float = Field(
        0.05, ge=0, le=1, description="share of valid depth pixels below which the frame fails"
    )
    max_saturated_ratio: float = Field(
        0.5, ge=0, le=1,
        description="share of saturated colour pixels (all channels ≥ saturation_level) above "
        "which the frame fails",
    )
    saturation_level: int = Field(250, ge=1, le=255, description="saturated channel value, counts")


def _ground_default() -> GroundConfig:
    return GroundConfig(
        inlier_distance_m=0.01, max_normal_angle_deg=30.0, score_sample_size=2000,
        batch_size=32, refine_sample_size=20000, refine_iterations=2,
        forward_axis="image_up",  # a downward camera: y = image up whatever the bed's slope
    )


class SegmentationConfig(StageConfig):
    """003_ §3.2: colour-weighted RANSAC ground; vegetation = distance / weight > threshold."""

    mode: SegmentationMode = Field(
        "auto",
        description="fusion (003_), colour (Eq. 6 at 0.5), depth (plain RANSAC), or auto: "
        "fusion with the colour-only fallback at early growth that 003_ §5.1 recommends",
    )
    colour: ColourLogisticConfig = Field(
        default_factory=ColourLogisticConfig, description="Eq. 6 colour model settings"
    )
    ground: GroundConfig = Field(
        default_factory=_ground_default,
        description="RANSAC ground fit (inlier band 10 mm: twice the Kinect v2 5 mm σ, 003_ §2.1)",
    )
    height_threshold_m: float = Field(
        0.02, gt=0,
        description="distance to the ground / weight above which a point is vegetation, m "
        "(003_ gives no value; 20 mm, 4x the Kinect v2 5 mm uncertainty of 003_ §2.1, was "
        "best of 10/15/20/25 mm on five synthetic beds with 15 mm ridges)",
    )
    roughness_sigmas: float = Field(
        2.0, gt=0,
        description="soil roughness = this many robust σ (1.4826 · median |distance|) of the "
        "colour-ground points' distance to the plane (those within envelope_depth_m of it: "
        "farther ones are another surface, such as a floor beside the bed)",
    )
    plant_height_quantile: float = Field(
        0.98, gt=0, lt=1,
        description="quantile of colour-vegetation heights taken as plant height (the crop "
        "is the tallest vegetation but may be under 10 % of it among dense low weeds and "
        "mixed weed/soil edge pixels: 0.9 read the weeds' height in sunny 40 %-weed beds)",
    )
    early_growth_ratio: float = Field(
        2.0, gt=0,
        description="auto mode falls back to colour-only when plant height < this × roughness",
    )
    min_plant_height_m: float = Field(
        0.02, ge=0,
        description="auto mode falls back to colour-only when plant height is below this, m",
    )
    fill_missing_depth_px: int = Field(
        3, ge=0,
        description="fusion: pixels without depth (drop-outs at leaf edges and thin lobes, "
        "points removed by the neighbour count) within this of depth vegetation take the "
        "colour rule, px; 0 = depth pixels only (003_)",
    )
    fill_from_unfiltered_depth: bool = Field(
        True,
        description="fusion: pixels near depth vegetation whose depth the neighbour count "
        "removed (depth edges of lobed, overlapping leaves, not only flying pixels) take the "
        "fusion rule on their unfiltered depth, unless colour calls them ground with "
        "P ≥ fill_max_p_ground; False = only the colour rule fills them",
    )
    fill_max_p_ground: float = Field(
        0.9, gt=0, le=1,
        description="unfiltered-depth fill: pixels with P(ground | colour) at or above this "
        "stay ground (flying pixels on the soil side of a leaf edge)",
    )
    ground_stride_px: int = Field(
        2, ge=1, description="the ground is fitted on every n-th row and column (speed), px"
    )
    lower_envelope: bool = Field(
        False,
        description="refit the ground on the lowest points of each tile (below the tile's "
        "envelope_quantile of height, no deeper than envelope_depth_m): where plants cover "
        "most of the view and the colour model calls them ground (red lettuce on white "
        "rafts), the first plane runs through their tops; the soil is what lies lowest",
    )
    envelope_tile_px: int = Field(
        32, ge=4, description="lower envelope: tile size, px (a gap between plants per tile)"
    )
    envelope_quantile: float = Field(
        0.15, gt=0, lt=1, description="lower envelope: share of each tile's points kept"
    )
    envelope_depth_m: float = Field(
        0.15, gt=0,
        description="lower envelope: points farther than this below the first plane are "
        "another surface (a floor beside the bed) and are left out, m",
    )
    seed: int = Field(0, description="seed of the RANSAC sampling")


class ExtractionConfig(StageConfig):
    """003_ §3.3: connected components and the multiscale Mexican hat (Eq. 7) via FFT."""

    canopy_radii_m: tuple[float, ...] = Field(
        (0.02, 0.03, 0.045, 0.065, 0.09, 0.13),
        description="canopy radii probed, m; each gives a wavelet scale s = radius / sqrt(2)",
    )
    min_component_area_m2: float = Field(
        2e-4, ge=0, description="vegetation components smaller than this are dropped, m²"
    )
    min_scale_px: float = Field(
        3.0, gt=0, description="the map is shrunk for the wavelet until the smallest scale "
        "s has this many pixels, px",
    )
    min_response_m: float = Field(
        0.01, ge=0,
        description="smallest normalised wavelet response (Eq. 7 / 2π on the height map, m) "
        "of a stem candidate",
    )
    scale_bias_exponent: float = Field(
        1.0, ge=0,
        description="responses are multiplied by (s / s_min)^this before the peaks are "
        "picked, so a plant whose leaves part at thin petioles (broccoli) is found at its "
        "canopy scale rather than as one peak per leaf (10 synthetic broccoli beds: 214 -> 59 "
        "crop pieces for 36 plants); 0 = Eq. 7 as normalised (003_)",
    )
    min_separation_ratio: float = Field(
        1.0, gt=0,
        description="two candidates closer than this × the larger canopy radius are merged",
    )
    stem_from: Literal["peak", "centroid", "footprint", "canopy_top"] = Field(
        "canopy_top",
        description="stem at the wavelet peak (003_), at the image centroid of the pixels "
        "assigned to that peak, (footprint) at the centroid of those pixels' 3D points "
        "dropped onto the ground plane, or (canopy_top) at the footprint centroid of the "
        "plant's highest top_share of points: a rosette's crown stands over its stem while "
        "the long low outer leaves spread unevenly (10 synthetic beds per crop, crops not "
        "cut by the view: lettuce 4.0 mm vs footprint 9.2, image centroid 11.2, wavelet "
        "peak at the canopy scale 13.2; see benchmarks/bench_weeding.py stems)",
    )
    stem_top_share: float = Field(
        0.5, gt=0, le=1,
        description="canopy_top stems: share of each plant's points, highest above the "
        "ground, whose (height-weighted, stem_height_power) footprint centroid is the stem "
        "(ratio; unweighted, 0.15 / 0.3 / 0.5 gave lettuce 6.2 / 4.0 / 5.2 mm on 10 "
        "synthetic beds; chosen with stem_height_power, see there)",
    )
    stem_height_power: float = Field(
        3.0, ge=0,
        description="canopy_top stems: each point of the top share also weighs its height "
        "above the ground (floored at 1 mm) to this power, so the youngest, highest leaves, "
        "nearest the stem, count most and the ring of older leaf peaks around them less; 0 "
        "= the plain footprint centroid of the top share. Chosen with stem_top_share on "
        "synthetic training beds (seeds 940 000+, shipped classifier, view-truncated fit): "
        "broccoli (100 beds) / lettuce (50) stem MAE 17.8 / 7.1 mm at top 30 %, power 0 "
        "(the former default); top 50 %, power 3: 15.0 / 6.5; top 100 %, power 4: 14.5 / "
        "7.0. On the 20 evaluation beds per crop (benchmarks/bench_weeding.py): broccoli "
        "15.3 -> 12.4 mm, lettuce 6.8 -> 6.7 mm",
    )
    view_edge_px: int = Field(
        3, ge=0, description="footprint stems: a plant with pixels within this of the image "
        "border or the usable-area circle is cut by the view and keeps its image-centroid "
        "stem, px",
    )
    stem_view_truncation: bool = Field(
        True,
        description="canopy_top stems of crowns that the view cuts: maximum-likelihood centre "
        "of an isotropic normal crown truncated at each point's distance to the edge of the "
        "view at its depth (stems.truncated_crown_stems), for every plant, instead of the "
        "image centroid for the plants that touch the view's edge (20 synthetic beds per "
        "crop, shipped classifier, crops cut by the view: broccoli 37.7 -> 21.8 mm, lettuce "
        "24.5 -> 11.6 mm; benchmarks/bench_weeding.py --stem-truncation)",
    )
    stem_spread_from_whole: bool = Field(
        True,
        description="truncated crown fit of the crops the view cuts: their crown σ is at "
        "least the median crown spread of the frame's crops seen whole (stems.crown_spreads;"
        " crops of one bed grow alike): the inner side of a compact crown cut near its "
        "middle is narrower along the edge than the crown, and the fit with that σ moved "
        "the stem too little (needs a classifier)",
    )
    stem_row_ends: bool = Field(
        True,
        description="stems of the first and last crop of each row in view (planting prior "
        "rows, when enabled) leave out their pixels nearer to where the next plant stands "
        "(a median stem gap beyond, planting.beyond_row_ends): the leaves of a neighbour "
        "whose stem is out of view (needs a classifier)",
    )
    stem_truncation_reach_sigmas: float = Field(
        3.0, gt=0,
        description="truncated crown fit: only crowns with points closer to the view's edge "
        "than this × their spread are fitted (farther, the fit equals the centroid), ratio",
    )
    crop_spacing_m: float | None = Field(
        0.2, gt=0,
        description="pieces the classifier calls crop whose stems lie closer than this on "
        "the ground are one plant (a crop's leaves part at thin, low petioles, and the "
        "planting grid puts crops farther apart: 0.3 m in 003_'s beds), m; the biggest piece "
        "seeds each plant, the others join the nearest seed; None = no merging",
    )
    crown_regroup: bool = Field(
        True,
        description="the pixels of the plants called crop are regrouped around crowns "
        "(smoothed-height maxima at least crop_spacing_m apart), one plant per crown: the "
        "pieces of a crop whose leaves part at thin petioles join, touching crops part "
        "(instead of joining pieces closer than crop_spacing_m); only in frames where crops "
        "touch (one vegetation component holds two crop plants at least crop_spacing_m "
        "apart, pipeline.crops_touch), else the pieces join by crop_spacing_m (20 synthetic "
        "beds per crop, shipped classifier: regrouping every frame / only where crops touch "
        "broccoli 15.8 / 15.3 mm, lettuce 8.3 / 6.8 mm); needs crop_spacing_m and a "
        "classifier",
    )
    crown_iterations: int = Field(
        2, ge=0, description="crown regrouping: times each crown seed moves to the centroid "
        "of the highest crown_top_share of its pixels before the final assignment",
    )
    crown_row_join: bool = Field(
        True,
        description="after the crown regrouping, a crown off every row fitted to the "
        "crowns' stems (planting prior, when enabled) joins the nearest on-row crown of its "
        "vegetation component: a tall rosette's outer leaf bulge, not a plant "
        "(pipeline.off_row_crowns_join)",
    )
    crown_top_share: float = Field(
        0.3, gt=0, le=1,
        description="crown regrouping: share of the pixels nearest a crown seed, highest "
        "first, whose centroid the seed moves to (ratio)",
    )
    crown_reach_m: float = Field(
        0.3, gt=0, description="crop pixels farther than this from every crown keep their "
        "own plant, m (the largest canopy radius expected: 003_ broccoli at 23-27 DAT)",
    )
    crown_sigma_m: float = Field(
        0.03, gt=0, description="crown seeds: Gaussian σ smoothing the height map, m"
    )
    crown_height_share: float = Field(
        0.6, gt=0, le=1,
        description="crown seeds: a maximum must reach this share of every higher crown "
        "within crown_share_reach_ratio × crop_spacing_m (the outer leaves of a rosette "
        "bulge at about half its height; 0.7 within 2 spacings lost short lettuce between "
        "tall neighbours)",
    )
    crown_share_reach_ratio: float = Field(
        1.5, ge=1, description="crown seeds: the height-share test reaches this many "
        "crop_spacing_m (ratio)",
    )
    assign_radius_ratio: float = Field(
        1.6, gt=0,
        description="vegetation farther than this × canopy radius from every stem becomes its "
        "own plant (ratio)",
    )


class LeafConfig(StageConfig):
    """003_ §3.4.2: marker-controlled watershed on the depth + hue gradient magnitude."""

    depth_gradient_weight_per_m: float = Field(
        60.0, ge=0, description="weight of the Sobel depth gradient (per m of height step)"
    )
    hue_gradient_weight_per_deg: float = Field(
        0.02, ge=0, description="weight of the Sobel hue gradient (per degree of hue)"
    )
    edge_threshold: float = Field(
        0.35, gt=0, description="combined gradient magnitude above which a pixel is a leaf edge"
    )
    seed_distance_px: float = Field(
        3.0, gt=0, description="distance to the nearest edge above which a pixel seeds a leaf, px"
    )
    min_leaf_area_px: int = Field(25, ge=1, description="leaves smaller than this are dropped, px")


class VeinConfig(StageConfig):
    """003_ §3.4.3: Hessian ridges, thinning, joints, branches."""

    sigma_px: float = Field(1.5, gt=0, description="Gaussian scale of the Hessian, px")
    ridge_threshold: float = Field(
        1.5, gt=0, description="−(lower Hessian eigenvalue) above which a pixel is ridge, 1/px²"
    )
    min_branch_px: int = Field(5, ge=2, description="shortest vein branch kept, px")
    prune_px: int = Field(
        0, ge=0, description="skeleton end pixels stripped this many times before the joints "
        "are found: side-vein spurs up to this long vanish, so a midrib is not cut into "
        "short pieces at every side vein (ends of all branches shorten by as much), px",
    )


class StemRefineConfig(StageConfig):
    """003_ §3.5: weighted line segments (Eq. 8) and IRLS centre (Eq. 9)."""

    joint_distance_px: float = Field(
        5.0, gt=0, description="joints closer than this to a segment count on it (003_: 5 px)"
    )
    outlier_sigmas: float = Field(
        1.0, gt=0, description="segments farther than mean + this × std from the centre drop out"
    )
    max_iterations: int = Field(20, ge=1, description="IRLS iterations at most")
    tolerance_px: float = Field(0.05, gt=0, description="centre change that ends the iteration, px")
    min_segments: int = Field(2, ge=2, description="fewest active segments to locate a centre")
    primary_lines: bool = Field(
        True, description="one primary-vein line per leaf, grown from its best Eq. 8 branch "
        "through the collinear skeleton pixels (the midrib is cut at every side-vein joint); "
        "False = every branch segment takes part, as 003_ wrote it",
    )
    primary_distance_px: float = Field(
        2.0, gt=0, description="skeleton pixels within this of a primary-vein line join it, px"
    )
    primary_rounds: int = Field(
        2, ge=1, description="primary-vein selection about the current centre, then IRLS, "
        "this many times (the first round starts at the footprint centroid)",
    )
    radial_angle_deg: float = Field(
        30.0, gt=0, le=90,
        description="a vein segment takes part only if it points at the start centre (the "
        "footprint centroid) within this angle, deg (primary veins radiate from the stem; "
        "90 = all segments, as 003_ wrote it)",
    )
    midrib_axis_angle_deg: float = Field(
        20.0, gt=0, le=90,
        description="primary lines: a vein line is a midrib only if it lies within this angle "
        "of its leaf's principal axis (the leaf is symmetric about its midrib; side veins "
        "leave it at 50-60 deg), deg; 90 = no check",
    )
    min_radial_distance_px: float = Field(
        3.0, ge=0, description="segments whose centre is nearer than this to the start "
        "centre are skipped (no direction to judge), px",
    )


class ClassifierConfig(StageConfig):
    """003_ §3.6: PCA and a crop / non-crop classifier."""

    model: Literal["lr", "knn", "mlp", "lda", "qda", "svm", "rf", "adaboost"] = Field(
        "adaboost", description="classifier (003_ Tables 3-5: AdaBoost had the lowest CV "
        "error; on a training set one tree separates it stops after that tree and P(crop) "
        "takes two values: the shipped synthetic models use svm, default_model.DEFAULT_MODEL)"
    )
    pca_variance: float = Field(
        0.99, gt=0, le=1, description="share of feature variance kept by the PCA"
    )
    crop_threshold: float = Field(
        0.5, gt=0, lt=1, description="P(crop) above which a plant is crop"
    )
    cv_folds: int = Field(10, ge=2, description="cross-validation folds (003_: 10)")
    forest_trees: int = Field(500, ge=1, description="random-forest trees (003_: N = 500)")
    boosting_rounds: int = Field(100, ge=1, description="AdaBoost rounds (003_ Table 3: 100)")
    boosting_depth: int = Field(4, ge=1, description="AdaBoost tree depth (003_: 4)")
    boosting_rate: float = Field(0.2, gt=0, description="AdaBoost learning rate ν (003_: 0.2)")
    knn_neighbours: int = Field(5, ge=1, description="k of the KNN classifier (003_: 5)")
    svm_gamma: float = Field(0.01, gt=0, description="RBF SVM γ, 1/feature² (003_: 0.01)")
    svm_cost: float = Field(100.0, gt=0, description="RBF SVM cost C (003_: 100)")
    seed: int = Field(0, description="seed of the classifier and the CV split")


class PlantingPriorConfig(StageConfig):
    """Crops are planted on straight rows: "crop" plants far from every row are weeds."""

    enabled: bool = Field(
        True, description="reject crop detections farther than row_tolerance_m from every "
        "row fitted to the frame's crop stems (20 synthetic beds per crop, one row in view: "
        "FDR lettuce 2.9 -> 0.0 %, broccoli 5.3 -> 1.4 %, recall unchanged); turn off where "
        "crops are not planted in rows, or where a row shows fewer than min_row_crops crops "
        "beside a row that shows more (those would be called weeds)",
    )
    row_tolerance_m: float = Field(
        0.06, gt=0, description="largest distance of a crop stem from its row line, m "
        "(planting jitter plus stem error)",
    )
    min_row_crops: int = Field(
        3, ge=3, description="crop stems a line needs to be a row (fewer crops in a frame: "
        "no rows, nothing rejected)",
    )
    max_rows: int = Field(4, ge=1, description="rows fitted per frame at most")
    plant_spacing_m: float | None = Field(
        None, gt=0,
        description="in-row planting distance of the crop, m (003_ §2: 0.3 m; the "
        "intra-row weeder 003_ cites, Tillett et al. 2008, matches plants to their planting "
        "grid), as the machine's operator knows it; with it, each "
        "row's crop stems are fused with their planting grid (planting.planting_grid_stems; "
        "rows whose stems keep another spacing are left alone). None = no grid: there is "
        "no default, because a frame's three or four crops cannot tell a 10 % wrong "
        "spacing from jitter (synthetic broccoli beds planted at 0.33 m: stem MAE 14.5 mm "
        "without the grid, 13.5 with 0.33 m, 19.3 with 0.3 m)",
    )
    plant_jitter_m: float = Field(
        0.025, gt=0,
        description="planting grid: standard deviation of a crop's stem about its grid place,"
        " m (transplanting error; the synthetic beds draw 0.01 m, so the default trusts the "
        "grid less than they would allow)",
    )
    stem_sigma_m: tuple[float, float] = Field(
        (0.01, 0.02),
        description="planting grid: standard error of a stem estimate for a crop seen whole "
        "and for one the view cuts, m (1.25 × the MAE is a normal error's σ; synthetic "
        "training beds, seeds 940 000+, without the grid: broccoli 9.8 / 19.2 mm, lettuce "
        "4.3 / 10.0 mm, so between the two crops)",
    )
    grid_spacing_tolerance: float = Field(
        0.1, gt=0,
        description="planting grid: a row whose inlier stems keep a gap (fitted freely) "
        "further than this share of plant_spacing_m from it is left alone (ratio; beds "
        "planted at 0.35 m with a 0.3 m grid: broccoli stem MAE 25.2 mm without this test, "
        "18.4 with it, 17.0 without the grid)",
    )
    grid_outlier_sigmas: float = Field(
        3.0, gt=0,
        description="planting grid: Tukey biweight constant on stem residuals in units of "
        "sqrt(jitter² + σ²); a stem beyond it is placed by its row's other crops",
    )


class ToolConfig(StageConfig):
    """The weeding tool: where it sits and how far the machine moves before it acts."""

    tool_offset_m: tuple[float, float, float] = Field(
        (0.0, -0.5, 0.0),
        description="tool origin in the ground frame (x right, y forward, z up), m",
    )
    latency_s: float = Field(0.1, ge=0, description="time from image to tool action, s")
    speed_mps: float = Field(
        0.9, ge=0, description="travel speed along +y, m/s (003_ §5.3: about 2 mph)"
    )


class StemTrackingConfig(StageConfig):
    """Plants tracked over frames (:class:`cropsight.weeding.StemTracker`): each plant's
    stem fused from every frame that saw it, whole views weighted above cut ones."""

    gate_m: float = Field(
        0.06, gt=0, description="a detection joins a track whose stem lies within this "
        "distance on the ground (less than half the planting distance; more than the stem "
        "error of a cut view, 22 mm mean on the broccoli beds), m",
    )
    cut_view_weight: float = Field(
        0.05, gt=0, le=1, description="weight of a view that cuts the plant against a whole "
        "one: a cut view's stem is biased, not only noisier (broccoli cut 22.2 mm vs whole "
        "10.7 mm per frame), so a whole view should all but replace it. bench_weeding "
        "tracked, 20 passes of 5 frames 0.1 m apart per crop, plants seen whole at least "
        "once: broccoli 10.7 / 10.3 / 10.3 mm and lettuce 5.1 / 4.4 mm with 0.25 / 0.05 / "
        "0.01, ratio",
    )
    max_missed: int = Field(
        2, ge=0, description="updates a track may go unmatched before it is finished (the "
        "plant has left the view), count",
    )


class WeedingConfig(ThreadLimits):
    """The whole weeding pipeline."""

    preprocess: PreprocessConfig = Field(default_factory=PreprocessConfig, description="§3.1")
    segmentation: SegmentationConfig = Field(
        default_factory=SegmentationConfig, description="§3.2"
    )
    extraction: ExtractionConfig = Field(default_factory=ExtractionConfig, description="§3.3")
    leaves: LeafConfig = Field(default_factory=LeafConfig, description="§3.4.2")
    veins: VeinConfig = Field(default_factory=VeinConfig, description="§3.4.3")
    refine: StemRefineConfig = Field(default_factory=StemRefineConfig, description="§3.5")
    classifier: ClassifierConfig = Field(default_factory=ClassifierConfig, description="§3.6")
    planting: PlantingPriorConfig = Field(
        default_factory=PlantingPriorConfig, description="crop-row prior (crops off the rows "
        "are weeds)",
    )
    tool: ToolConfig = Field(default_factory=ToolConfig, description="tool frame and latency")
    tracking: StemTrackingConfig = Field(
        default_factory=StemTrackingConfig, description="plants tracked over frames")
    refine_stems: bool = Field(
        False, description="move stems by the vein IRLS of 003_ §3.5 (off: on the synthetic "
        "beds it did not beat the wavelet peaks, see the benchmark)",
    )
    default_crop: Literal["lettuce", "broccoli"] | None = Field(
        None, description="crop whose shipped default classifier (synthetic beds, canopy "
        "features) labels the plants when the pipeline is given no classifier; None = "
        "plants unclassified",
    )
    extract_leaves: bool = Field(
        False, description="segment leaves and veins (the two-layer scheme); off = canopy only"
    )
