"""Configuration of every harvest stage: segmentation, route, height, lodging, set-point, map."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from cropsight.config import StageConfig
from cropsight.threads import ThreadLimits

__all__ = [
    "MASK_HARVESTED",
    "MASK_UNHARVESTED",
    "MASK_LODGED",
    "MASK_IGNORE",
    "SegmentationConfig",
    "RouteConfig",
    "RouteTrackerConfig",
    "RouteRefineConfig",
    "MountConfig",
    "HeightConfig",
    "LodgingConfig",
    "SetpointConfig",
    "FieldMapConfig",
    "HarvestConfig",
]

#: training-mask PNG values (single channel, uint8)
MASK_HARVESTED = 0
MASK_UNHARVESTED = 1
#: lodged crop: its own class in a 3-class model, merged into "unharvested" in the 2-class one
MASK_LODGED = 2
MASK_IGNORE = 255


class SegmentationConfig(StageConfig):
    """Superpixel segmentation and boosted-tree classification of harvested / unharvested."""

    equalize: bool = Field(
        True, description="histogram-equalise the V channel before superpixels (000_ §3.2)"
    )
    work_width_px: int = Field(
        320, ge=32,
        description="width (px) the frame is resized to for superpixels and features (000_: "
        "960 of 960×540); the default is a third of it for speed at the same ~260 segments "
        "(held-out superpixel F1 on 25 960×540 frames, 24 training scenes: 0.958 at 320 px, "
        "0.957 at 480 px, at a third of the SLIC time), see "
        "benchmarks/bench_harvest_segmentation.py",
    )
    n_segments_count: int = Field(
        260, ge=4, description="target number of SLIC superpixels per frame (000_: 259)"
    )
    slic_algorithm: Literal["slic", "slico", "mslic"] = Field(
        "slico", description="OpenCV ximgproc SLIC variant (chosen by benchmark)"
    )
    slic_iterations_count: int = Field(3, ge=1, description="SLIC iterations")
    slic_ruler: float = Field(
        10.0, gt=0, description="SLIC compactness (ruler) for slic/mslic; SLICO adapts its own"
    )
    min_element_size_pct: int = Field(
        25, ge=0, le=100,
        description="superpixels smaller than this percent of the region size are merged",
    )
    min_label_purity_ratio: float = Field(
        0.5, ge=0.0, le=1.0,
        description="training: a superpixel is labelled by its mask majority only when that "
        "class covers more than this share of its labelled pixels",
    )
    n_estimators_count: int = Field(15, ge=1, description="AdaBoost weak learners (000_: 15)")
    max_depth_count: int = Field(15, ge=1, description="depth of each decision tree (000_: 15)")
    cv_folds_count: int = Field(10, ge=2, description="folds of the cross-validation (000_: 10)")
    cv_candidates: list[tuple[int, int] | tuple[int, int, float]] = Field(
        default_factory=lambda: [(15, 15, 1.0), (15, 6, 1.0), (30, 4, 0.5), (50, 3, 0.5)],
        description="(n_estimators, max_depth[, learning_rate]) settings compared by CV in "
        "`train harvest` and for the default model; the first is the paper's (on separable "
        "data its depth-15 tree fits everything and AdaBoost stops after one tree, so the "
        "shallower candidates give CV a real ensemble to choose)",
    )
    lodged_class: bool = Field(
        False, description="train a 3-class model (harvested / unharvested / lodged)"
    )
    frame_relative_features: bool = Field(
        True,
        description="append to 000_'s 16-D feature its first 7 (HSV means and spreads, mean "
        "gradient magnitude) minus their median over the frame's superpixels (23-D): the "
        "contrast against the rest of the view, which light, white balance and crop colour "
        "shift together (unitless feature units). Default model, superpixel F1 on cropsight "
        "bench's 20 frames / bench_harvest's 50: 0.862 / 0.954 with 16-D, 0.976 / 0.976 with "
        "23-D (160 training scenes, 15 × depth 6). A model saved without this field was made "
        "with 16-D features and loads with it off",
    )
    seed: int = Field(0, description="seed of the CV split and the trees")


class RouteConfig(StageConfig):
    """Route (cut edge) from the classification map: Otsu, small regions, Canny, RANSAC."""

    min_region_area_ratio: float = Field(
        0.01, ge=0.0, lt=1.0,
        description="connected regions smaller than this share of the image are flipped to "
        "the surrounding class",
    )
    largest_regions_only: bool = Field(
        True,
        description="after the small regions, keep only the largest connected region of each "
        "class within the route range (islands such as shaded stubble classified as crop "
        "would otherwise add edges off the cut line)",
    )
    min_class_area_ratio: float = Field(
        0.03, ge=0.0, lt=0.5,
        description="no edge is visible when either class covers less than this share",
    )
    canny_low: float = Field(50.0, ge=0, description="Canny low threshold (on a 0/255 map)")
    canny_high: float = Field(150.0, ge=0, description="Canny high threshold (on a 0/255 map)")
    ransac_threshold_px: float = Field(
        6.0, gt=0, description="RANSAC inlier distance in frame pixels (px)"
    )
    ransac_iterations_count: int = Field(300, ge=1, description="RANSAC hypotheses")
    min_inlier_ratio: float = Field(
        0.15, ge=0.0, le=1.0,
        description="the fitted line must explain at least this share of the edge pixels",
    )
    min_inliers_count: int = Field(20, ge=2, description="fewest inlier edge pixels for a route")
    seed: int = Field(0, description="RANSAC seed")
    ground_samples_count: int = Field(
        64, ge=2, description="points along the image line intersected with the ground plane"
    )
    reference_x_m: float = Field(
        0.0,
        description="ground-frame x (m, right of the camera) of the reference the lateral "
        "offset is measured from, e.g. the header end on the crop side",
    )
    reference_y_m: float = Field(
        2.0, description="ground-frame y (m, ahead) at which the lateral offset is measured"
    )
    max_ground_range_m: float = Field(
        12.0, gt=0,
        description="only image pixels whose ray meets the ground plane within this distance "
        "(m) take part in the route (sky, horizon and far field are left out)",
    )
    mask_erosion_px: int = Field(
        3, ge=0, description="edges this close (work px) to the border of that region are dropped"
    )
    max_route_angle_deg: float = Field(
        45.0, gt=0, le=90,
        description="a ground route turned further than this from the direction of travel "
        "(deg) is not a cut edge to follow (e.g. the far end of a misclassified patch): "
        "ok=False",
    )
    depth_window_px: int = Field(
        2, ge=0,
        description="with depth, each edge pixel takes the nearest depth within this many "
        "pixels (px) before it is taken to the ground",
    )
    ground_ransac_threshold_m: float = Field(
        0.15, gt=0, description="inlier distance (m) of the ground-frame RANSAC route line"
    )


class RouteRefineConfig(StageConfig):
    """Moving the ground route onto the crop's height step (needs depth; off = image route)."""

    enabled: bool = Field(True, description="refine the ground route with the height step")
    half_width_m: float = Field(0.8, gt=0, description="points this close to the route (m)")
    coarse_half_width_m: float = Field(
        3.0, ge=0,
        description="a first, sparse pass takes points this close to the route (m), so a "
        "segmentation route that is off by tens of degrees (shaded stubble classified as "
        "crop next to the edge) still lands on the height step; ≤ half_width_m = no such pass",
    )
    coarse_stride_px: int = Field(4, ge=1, description="pixel stride of the first pass")
    y_range_m: tuple[float, float] = Field(
        (1.5, 6.0), description="ground y band (m ahead) the edge is measured in"
    )
    bin_m: float = Field(0.2, gt=0, description="length of a band along y (m)")
    stride_px: int = Field(2, ge=1, description="every n-th pixel row/column is used")
    height_band_m: tuple[float, float] = Field(
        (-0.3, 1.5), description="ground heights (m) the edge window must see (stubble to crop)"
    )
    canopy_percentile_pct: float = Field(
        80.0, ge=50, le=100, description="crop top / stubble top percentiles (crop side, %)"
    )
    min_step_m: float = Field(
        0.3, gt=0, description="no refinement when crop and stubble differ by less (m)"
    )
    min_points_count: int = Field(200, ge=1, description="fewest points per side")
    min_band_points_count: int = Field(20, ge=1, description="fewest points in a band")
    min_bands_count: int = Field(6, ge=2, description="fewest bands with an edge")
    ransac_threshold_m: float = Field(0.08, gt=0, description="band edge inlier distance (m)")
    min_band_inlier_ratio: float = Field(
        0.5, ge=0, le=1,
        description="the refined line must pass through at least this share of the band "
        "edges, else the route is left as it was",
    )
    ransac_iterations_count: int = Field(200, ge=1, description="RANSAC hypotheses")
    seed: int = Field(0, description="RANSAC seed")


class RouteTrackerConfig(StageConfig):
    """Alpha-beta smoothing of route angle and offset with jump rejection."""

    alpha_ratio: float = Field(0.5, gt=0.0, le=1.0, description="position gain of the filter")
    beta_ratio: float = Field(0.1, ge=0.0, le=2.0, description="rate gain of the filter")
    jump_angle_deg: float = Field(
        8.0, gt=0, description="a measurement this far from the prediction is a jump (deg)"
    )
    jump_offset_m: float = Field(
        0.3, gt=0, description="a ground offset this far from the prediction is a jump (m)"
    )
    jump_offset_px: float = Field(
        40.0, gt=0, description="an image offset this far from the prediction is a jump (px)"
    )
    max_rejected_count: int = Field(
        5, ge=1,
        description="after this many consecutive rejected jumps the tracker resets to the "
        "measurement (the edge really moved)",
    )
    max_coast_s: float = Field(
        2.0, gt=0, description="without accepted measurements for this long the track is lost (s)"
    )


class MountConfig(StageConfig):
    """Where the camera sits on the machine (000_ Eq. 8's measured translation t)."""

    camera_x_m: float = Field(0.0, description="camera right of the ground origin (m)")
    camera_y_m: float = Field(0.0, description="camera ahead of the ground origin (m)")
    camera_height_m: float = Field(
        2.4, gt=0, description="camera optical centre above the ground (m; 000_: 2.4 m)"
    )
    pitch_deg: float = Field(
        18.0, ge=-90, le=90,
        description="nominal optical axis below the horizon (deg; 000_: 18°), used when a "
        "frame has no IMU attitude or use_imu is off",
    )
    roll_deg: float = Field(0.0, ge=-45, le=45, description="nominal camera roll (deg)")
    use_imu: bool = Field(
        True, description="correct the attitude with the frame's IMU attitude (000_ §3.6.1)"
    )


class HeightConfig(StageConfig):
    """Crop height ahead of the header on a ground grid (000_ §3.6, 001_ §2.3)."""

    header_width_m: float = Field(
        2.0, gt=0, description="header working width taken from the cut edge into the crop (m)"
    )
    look_ahead_m: tuple[float, float] = Field(
        (2.0, 3.5), description="ground y band (m ahead of the origin) of the ROI (000_ Eq. 9)"
    )
    height_band_m: tuple[float, float] = Field(
        (0.0, 1.5), description="points with heights outside this band are noise (m; 000_)"
    )
    cell_m: float = Field(0.1, gt=0, description="grid cell side (m; 000_: 10 cm)")
    edge_margin_m: float = Field(
        0.1, ge=0, description="cells closer than this to the cut edge are left out (m)"
    )
    min_points_count: int = Field(
        3, ge=1, description="a cell needs this many points for a height"
    )
    min_covered_ratio: float = Field(
        0.2, ge=0, le=1,
        description="ok=False when fewer of the ROI cells than this share have a height",
    )
    disparity_resolution_px: float = Field(
        0.25, gt=0,
        description="disparity uncertainty behind the per-point range σ (px; 000_ Eq. 1 "
        "uses 0.5 px for integer disparities, SGBM's subpixel output is finer)",
    )
    rgbd_depth_sigma_ratio: float = Field(
        0.01, gt=0, description="RGB-D depth σ as a share of the depth (000_'s ZED 2: 1 % to 3 m)"
    )
    confidence_height_m: float = Field(
        0.05, gt=0,
        description="summary σ at which the confidence falls to half of the covered share (m)",
    )
    surface_filter: bool = Field(
        False,
        description="run 001_'s chain (voxel, statistical, MLS, statistical) before the "
        "grid-max surface (slower; the default uses a robust per-cell high percentile)",
    )
    surface_percentile_pct: float = Field(
        90.0, ge=50, le=100,
        description="per-cell percentile taken as the canopy surface when surface_filter is "
        "off (100 = 001_'s grid max of the raw points). The raw max of a cell's stereo points "
        "rides on their upper noise tail, which grows with the cell's point count; the 90th "
        "percentile is a steadier estimate of the same surface: share error (upright, "
        "inclined) with the scene's H on 25 SGBM frames 2.2/2.2 points at 90, 3.2/3.1 at 100, "
        "2.6/2.6 with 001_'s filter chain + grid max",
    )
    stereo_preset: str = Field(
        "fast", description="depth.StereoConfig preset used when a stereo frame has no disparity"
    )
    stereo_scale: float = Field(
        0.75, gt=0, le=1,
        description="a stereo pair without a given disparity is matched at this share of its "
        "resolution (area-downsampled; the preset's disparity range scaled with it) and the "
        "disparity brought back to full size (unitless; 1 = full resolution). On 20 "
        "bench_harvest frames at 960×540 (seeds 20000+): 1.0 → SGBM 69 ms, route angle error "
        "0.54°, cell height error 3.25 cm; 0.75 → 39 ms, 0.62°, 3.49 cm; 0.5 → 14 ms, 0.81°, "
        "4.08 cm",
    )
    stride_px: int = Field(
        2, ge=1,
        description="every n-th pixel row/column of the ROI window is back-projected (a 10 cm "
        "cell at 3.5 m is ~10 px wide at 960×540, so 2 keeps ≥ 20 points per cell); the "
        "surface_filter chain always uses every pixel",
    )
    terrain_slope: bool = Field(
        True,
        description="measure heights above a terrain plane through the ground origin whose "
        "slope is fitted to the harvested side (stubble/soil), per frame (terrain_gain_ratio), "
        "instead of above the level (gravity) plane: the ROI lies 2-3.5 m ahead, where a 1 % "
        "slope alone lifts the ground by 2-3.5 cm",
    )
    terrain_across_m: tuple[float, float] = Field(
        (0.3, 10.0),
        description="terrain fit: harvested-side band, distance from the cut edge (m)",
    )
    terrain_y_m: tuple[float, float] = Field(
        (0.5, 15.0),
        description="terrain fit: ground y band ahead of the origin (m). Wide, so that one "
        "frame's plane averages over many undulation bumps (3 cm over 1.5-3 m on the "
        "synthetic fields) and follows the field's slope and the IMU's pitch error; the far "
        "stubble's larger stereo σ (∝ Z²) is left to the Tukey weights. Cold-start cell "
        "height error on 47 bench frames (SGBM at 0.75, IMU noise): 3.72 cm with (1.5, 5) × "
        "(0.3, 3) and 4 prior frames, 2.98 cm with these bands and no prior",
    )
    terrain_height_band_m: tuple[float, float] = Field(
        (-0.3, 0.6), description="terrain fit: points with level heights in this band (m)"
    )
    terrain_stride_px: int = Field(
        6, ge=1, description="terrain fit: every n-th pixel row/column of its window"
    )
    terrain_min_points_count: int = Field(
        500, ge=3, description="terrain fit: fewest harvested-side points for a slope"
    )
    terrain_max_slope_ratio: float = Field(
        0.15, gt=0, description="terrain fit: steeper fits (rise/run) are rejected as wrong"
    )
    terrain_irls_iterations_count: int = Field(
        5, ge=1, description="terrain fit: reweighted least-squares passes (Tukey biweight)"
    )
    terrain_tukey_scale: float = Field(
        5.0, gt=0,
        description="terrain fit: Tukey biweight cut-off in robust σ (1.4826·MAD) of the "
        "residuals; crop tops misclassified as stubble and mismatches get weight 0",
    )
    terrain_gain_ratio: float = Field(
        1.0, gt=0, le=1,
        description="least weight of a new frame's slope in the run's estimate (a running "
        "mean until its weight falls to this, then an exponential average; 1 = each frame's "
        "own fit, the run's last good fit only where a frame's fit fails). The fit is made "
        "in the IMU-levelled frame, so it holds the frame's attitude error (IMU noise, "
        "bumps) besides the terrain, and that changes from frame to frame: on 3 synthetic "
        "recordings × 8 frames (SGBM 0.75) the cell height error is 3.96 cm with 1 and "
        "4.41 cm with 0.1 (the slope averaged over the run)",
    )
    terrain_prior_frames_count: int = Field(
        0, ge=0,
        description="the run's slope starts level (gravity) with the weight of this many "
        "frames, so one frame's undulation does not tilt the first heights (0 = the first "
        "frame's fit as is: the wide fit bands average the undulation out already; "
        "one prior frame with them: 3.23 cm cold-start error against 2.98 cm on those frames)",
    )


class LodgingConfig(StageConfig):
    """Lodging state per cell from canopy surface height z and upright height H (001_ §2.2)."""

    upright_height_m: float | None = Field(
        None, gt=0,
        description="upright crop height H (m); None = estimated on-line from the surface",
    )
    upright_angle_deg: float = Field(
        30.0, gt=0, lt=90, description="upright if z ≥ H·cos(this) (deg; 001_ Table 2: 30°)"
    )
    lodged_angle_deg: float = Field(
        45.0, gt=0, lt=90, description="lodged if z < H·cos(this) (deg; 001_ Table 2: 45°)"
    )
    estimate_percentile_pct: float = Field(
        98.0, ge=50, le=100,
        description="on-line H: the first guess is this percentile of a frame's cell surface "
        "heights (%); high, so that a view with only a few % upright cells still starts on "
        "them (share errors from a cold start on 50 bench_harvest frames, upright/inclined/"
        "lodged: 1.7/1.8/0.4 points at 90, 1.0/1.1/0.4 at 98)",
    )
    estimate_iterations_count: int = Field(
        3, ge=1,
        description="on-line H: times H is replaced by the median surface of the cells with "
        "z ≥ H·cos(upright angle)",
    )
    estimate_gain_ratio: float = Field(
        0.3, gt=0, le=1, description="on-line H: weight of a new frame's estimate"
    )
    estimate_min_cells_count: int = Field(
        20, ge=1, description="on-line H: fewest cells a frame needs to update the estimate"
    )
    estimate_across_m: tuple[float, float] | None = Field(
        (0.1, 4.0),
        description="on-line H: read the crop's surface on this band from the cut edge into "
        "the crop (m), wider than the header's strip, so that a strip that is all inclined "
        "or all lodged still shows upright crop to learn H from (None = the header's ROI "
        "cells only)",
    )
    estimate_y_m: tuple[float, float] = Field(
        (2.0, 5.0), description="on-line H: ground y band of that wider view (m ahead)"
    )
    estimate_stride_px: int = Field(
        3, ge=1, description="on-line H: every n-th pixel row/column of that wider view"
    )
    min_polygon_area_m2: float = Field(
        0.04, ge=0, description="lodged / inclined regions smaller than this are not reported (m²)"
    )


class SetpointConfig(StageConfig):
    """Header-height recommendation (not a controller) from the height grid and lodging."""

    header_y_m: float = Field(
        1.5, description="cutter bar ahead of the ground origin now (m)"
    )
    latency_s: float = Field(
        0.5, ge=0, description="actuator latency: the header reaches its set-point after this (s)"
    )
    default_speed_mps: float = Field(
        1.2, ge=0, description="travel speed when the frame gives none (m/s; 000_: 1.2 m/s)"
    )
    strip_length_m: float = Field(
        0.3, gt=0, description="length along travel of the strip the set-point is for (m)"
    )
    upright_cut_ratio: float = Field(
        0.3, gt=0, lt=1, description="cut upright and inclined crop at this share of H"
    )
    lodged_cut_ratio: float = Field(
        0.5, gt=0, lt=1, description="cut lodged crop at this share of its surface height z"
    )
    low_percentile_pct: float = Field(
        10.0, ge=0, le=100,
        description="the set-point is this percentile of the strip's cell targets (the header "
        "spans the strip, so it follows its low crop)",
    )
    floor_m: float = Field(0.08, ge=0, description="never recommend below this (m)")
    ceiling_m: float = Field(0.6, gt=0, description="never recommend above this (m)")


class FieldMapConfig(StageConfig):
    """Ground-fixed map of height and lodging fused over the run."""

    enabled: bool = Field(True, description="fuse frames with a pose into the field map")
    cell_m: float = Field(0.2, gt=0, description="map cell side (m)")
    grow_margin_m: float = Field(10.0, gt=0, description="the map grows by this much at a time (m)")


class HarvestConfig(ThreadLimits):
    """cropsight.harvest: segmentation, route, height, lodging, set-point, field map."""

    segmentation: SegmentationConfig = Field(
        default_factory=SegmentationConfig, description="superpixel segmentation (000_ §3.2–3.4)"
    )
    route: RouteConfig = Field(default_factory=RouteConfig, description="route line (000_ §3.5)")
    tracker: RouteTrackerConfig = Field(
        default_factory=RouteTrackerConfig, description="temporal route tracker"
    )
    refine: RouteRefineConfig = Field(
        default_factory=RouteRefineConfig, description="route refinement on the height step"
    )
    mount: MountConfig = Field(default_factory=MountConfig, description="camera mount and IMU")
    height: HeightConfig = Field(
        default_factory=HeightConfig, description="crop height ahead (000_ §3.6)"
    )
    lodging: LodgingConfig = Field(
        default_factory=LodgingConfig, description="lodging grades (001_ §2.2)"
    )
    setpoint: SetpointConfig = Field(
        default_factory=SetpointConfig, description="header set-point recommendation"
    )
    field_map: FieldMapConfig = Field(default_factory=FieldMapConfig, description="field map")
