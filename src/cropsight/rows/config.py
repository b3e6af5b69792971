"""Configuration of the crop-row navigation stage (002_), one nested model per step.

Defaults are 002_'s values where the paper gives them; where its printed value cannot be
used as printed (Eq. 3's h_c, Eq. 12's coefficients) the field says why and what it does.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from cropsight.config import StageConfig

__all__ = [
    "GroundConfig",
    "ElevationConfig",
    "EdgeConfig",
    "NavigationConfig",
    "FollowConfig",
    "InstructionConfig",
    "SteeringConfig",
    "RowLinesConfig",
    "TrackingConfig",
    "RowsConfig",
]


class GroundConfig(StageConfig):
    """Where the ground is: ``T_ground_camera`` from the soil or from the mount."""

    source: Literal["soil_fit", "mount"] = Field(
        "soil_fit",
        description="'soil_fit': plane fitted to the 3D points of non-vegetation pixels "
        "(falls back to the mount when too few); 'mount': camera_height_m, camera_pitch_deg "
        "(or the frame's IMU attitude)",
    )
    camera_height_m: float = Field(1.0, gt=0, description="mount height of the camera, m")
    camera_pitch_deg: float = Field(
        35.0, ge=0, le=90, description="mount pitch below the horizon, deg (used without IMU)"
    )
    min_soil_points: int = Field(
        200, ge=3, description="fewest soil points for a plane fit, count"
    )
    soil_sample_stride_px: int = Field(
        4, ge=1, description="use every n-th pixel (rows and columns) for the soil fit, px"
    )
    robust_iterations: int = Field(
        3, ge=0, description="re-fits keeping points within robust_inlier_m of the plane, count"
    )
    robust_inlier_m: float = Field(
        0.03, gt=0, description="inlier distance of the robust soil re-fit, m"
    )
    origin_along: Literal["vertical", "normal"] = Field(
        "vertical", description="the fitted ground frame's origin lies below the camera "
        "along the vehicle's vertical (IMU attitude, else the mount pitch) or along the "
        "fitted soil normal. The soil in view is not the soil under the robot: the "
        "synthetic fields' 2 cm undulations tilt the fitted plane so that the normal's foot "
        "moves up to 3 cm sideways (bench_closedloop S seeds 2002, 2003), which ψ, e and the "
        "goal took for the robot's offset and the cell history carried from frame to "
        "frame. bench_closedloop steering error / mean |e|, normal -> vertical: S 1.16° / "
        "1.85 cm -> 1.09° / 1.88 cm, O 1.12° / 1.15 -> 1.00° / 1.09, held-out seeds "
        "2001-2006 S 1.68° / 2.27 -> 1.44° / 2.05, O 0.85° / 0.97 -> 0.79° / 0.96",
    )


class ElevationConfig(StageConfig):
    """002_ §3.1: heights above the ground → 0–255 (Eq. 2), band filter (Eq. 3), dilation.

    Eq. 3 keeps points whose grey value f lies in (h_c/2, 3h_c/2). Taken literally (h_c =
    16 grey levels on a 0–25 cm scale = 1.57 cm) it keeps only points 0.8–2.4 cm high and
    deletes real plants. We keep its form with h_c in metres (``crop_height_m``) and make
    the two factors fields: the lower factor stays 1/2; the upper one defaults to 3 so that
    canopies of 5–30 cm survive (with h_c = 10 cm). The band's purpose in 002_ is to drop
    soil clutter and low weeds below, and stray tall points above, the crop; a 1:6 band
    does that for a crop whose height varies along the row, the printed 1:3 one does not.
    ``crop_height_m = 0.0157, band_high_factor = 1.5`` reproduces the literal reading.
    """

    max_height_m: float = Field(
        0.25, gt=0, description="height mapped to grey 255 in Eq. 2 (002_: 0–25 cm), m"
    )
    scaling: Literal["fixed", "frame_minmax"] = Field(
        "fixed",
        description="Eq. 2 scale: 'fixed' maps 0..max_height_m to 0..255; 'frame_minmax' "
        "uses the frame's own min and max height (Eq. 2 literally; changes frame to frame)",
    )
    crop_height_m: float = Field(0.10, gt=0, description="h_c of Eq. 3: expected canopy height, m")
    band_low_factor: float = Field(
        0.5, ge=0, description="Eq. 3 lower bound as a multiple of h_c (002_: 1/2), ratio"
    )
    band_high_factor: float = Field(
        3.0, gt=0, description="Eq. 3 upper bound as a multiple of h_c (002_ prints 3/2), ratio"
    )
    dilation_px: int = Field(
        4, ge=1, description="square dilation element (002_ §3.1: 4×4, kept as the paper's "
        "parameter). An even element has no centre pixel (OpenCV anchors it at k/2: a blob "
        "grows k/2 − 1 px left and up, k/2 right and down: 4×4 1 and 2), so a frame and its mirror "
        "image give 002_'s O one pixel apart; an odd size (5) is mirror-symmetric, px",
    )


class EdgeConfig(StageConfig):
    """002_ §3.2: ExG binarisation, median, LoG edges, dilate, fill, erode, outer contours."""

    median_px: int = Field(5, ge=1, description="median filter aperture (002_: 5×5), px")
    log_sigma_px: float = Field(1.0, gt=0, description="Gaussian σ of the LoG operator, px")
    morph_px: int = Field(
        5, ge=1, description="dilation and erosion element (002_: 5×5, the same for both), px"
    )
    min_vegetation_ratio: float = Field(
        0.01, ge=0, le=1, description="below this vegetation share the frame has no crop, ratio"
    )
    max_vegetation_ratio: float = Field(
        0.92, ge=0, le=1,
        description="above this share the frame is all canopy (no furrow to steer by), ratio",
    )
    min_vegetation_exg: float = Field(
        0.1, description="mean ExG the vegetation class must reach to be plants (soil ≈ 0)",
    )
    min_exg_contrast: float = Field(
        0.05, ge=0,
        description="smallest ExG gap between vegetation and soil means for a split to be real",
    )


class NavigationConfig(StageConfig):
    """002_ §3.4: reference point O, edge points A, B, tangents L_l, L_r, θ (Eq. 5), d (Eq. 6)."""

    confidence_weight: float = Field(
        1.0, ge=0, description="w of Eq. 4 (1: elevation where no edge region, 255 inside), ratio"
    )
    reference_row_ratio: float = Field(
        0.75, ge=0, le=1,
        description="image row of O, A and B as a fraction of the height from the top, ratio",
    )
    tangent_half_window_px: int = Field(
        20, ge=2, description="the tangents fit the contour over ±this many image rows, px"
    )
    density_smoothing_px: int = Field(
        9, ge=1,
        description="half-width of the triangular smoothing of the elevated-point column "
        "density, px",
    )
    min_elevated_points: int = Field(
        30, ge=1, description="fewest elevated pixels for O to exist, count"
    )
    theta_plane: Literal["ground", "image"] = Field(
        "ground",
        description="where α, β are measured: 'image' as Fig. 8b (a pitched camera makes "
        "parallel edges converge, so θ ≠ 0 on a straight row) or 'ground' (bird's-eye)",
    )
    centre_fit_degree: int = Field(
        2, ge=1, le=3, description="degree of the ground centre-line fit x(y) of the row"
    )
    robot_offset_forward_m: float = Field(
        0.0, description="robot centre behind (−) or ahead (+) of the camera foot along y, m"
    )
    robot_offset_right_m: float = Field(
        0.0, description="robot centre right (+) of the camera foot, m"
    )
    min_centre_points: int = Field(
        8, ge=3, description="fewest image rows with both edges for the centre-line fit, count"
    )


class FollowConfig(StageConfig):
    """ψ and e of the followed row, fitted on the ground plane (bird's-eye).

    Crop points (vegetation ∩ higher than ``min_crop_height_m``) are placed on a coarse
    ground grid; a sheared-histogram search over headings finds the rows' direction, the
    peak nearest the robot is the followed row (the robot straddles it), and a robust
    (IRLS, Tukey) polynomial x(y) through its cells gives ψ, e and the curvature.
    """

    min_crop_height_m: float = Field(
        0.03, ge=0, description="crop points must be higher than this above the soil, m"
    )
    sample_stride_px: int = Field(
        2, ge=1, description="use every n-th pixel (rows and columns) of the crop, px"
    )
    window_near_m: float = Field(
        0.0, description="look-ahead window start, ahead of the camera foot along y, m"
    )
    window_far_m: float = Field(
        4.5, gt=0, description="look-ahead window end, ahead of the camera foot along y, m"
    )
    window_half_width_m: float = Field(
        1.5, gt=0, description="half-width of the window across the rows (x), m"
    )
    cell_m: float = Field(0.02, gt=0, description="ground grid cell size, m")
    max_heading_deg: float = Field(
        35.0, gt=0, lt=90, description="largest |ψ| searched by the heading histogram, deg"
    )
    heading_step_deg: float = Field(1.0, gt=0, description="heading search step, deg")
    peak_ratio: float = Field(
        0.3, gt=0, le=1, description="row peaks must reach this share of the highest, ratio"
    )
    followed_peak_ratio: float = Field(
        0.1, gt=0, le=1, description="the peak nearest the robot reference point (the row "
        "it straddles) is a row from this share of the highest (the others from peak_ratio), "
        "after the suppression within min_row_spacing_m: a gap of a few plants in the "
        "followed row must not hand the choice to a neighbour (S-path field seed 2001, frame "
        "0: the followed row's peak 0.23–0.29 of its right neighbour's; with 0.3 the robot "
        "followed the neighbour and left the field after 17 steps, with 0.1: 100 steps, |e| "
        "max 6.3 cm), ratio",
    )
    min_row_spacing_m: float = Field(
        0.3, gt=0, description="histogram peaks closer than this are one row, m"
    )
    band_half_width_m: float = Field(
        0.2, gt=0, description="cells within this lateral distance of the row line are its "
        "plants (less than half the row spacing), m",
    )
    fit_degree: int = Field(
        2, ge=1, le=3, description="degree of the centre lines x(y) (3 over-fits the few "
        "plants of one frame: measured ψ error 1.5° → 3° on synthetic S/O rows)",
    )
    min_curvature_t: float = Field(
        15.0, ge=0, description="the curvature (the parabola's y² term or the circles' A) "
        "is kept only when |coefficient| / its standard error reaches this (else the rows "
        "are fitted as lines); the standard error is cluster-robust over "
        "curvature_cluster_m blocks (cells of one plant are not independent). Cluster-"
        "robust |t| of the kept model on bench_rows' open loop, its held-out half and "
        "test_follow's 320x240 frames, exact and SGBM: straight rows ≤ 10.6 (systematic "
        "effects, not scatter: a quadratic's ψ error there up to 2.8°, a line's ≤ 0.6°), "
        "S and O rows 40–110; the demo recording's straight rows (seed 7, 480x360, 4 "
        "frames) ≤ 14.2; gentle O rows (R 16–80 m, 16 frames, seeds 500+) 1–51, where a "
        "line costs ~3° at R 40 m (their mean ψ / e error, exact / SGBM: 2.37° / 4.69 cm, "
        "2.10° / 4.45 with 12.5; 2.39° / 4.64, 2.29° / 4.79 with 15; 2.64° / 4.74, 2.60° / "
        "5.27 with 20). Demo frame 0 before -> after (i.i.d. cells -> cluster-robust): |t| "
        "20.3 -> 14.2, ψ −7.0° -> −1.9° (true −2.9°), e −1.7 -> 4.2 cm (true 9.4), ratio",
    )
    curvature_cluster_m: float = Field(
        0.25, ge=0, description="the curvature test's standard error treats the cells of "
        "each row in blocks of this length along y as one sample (about a plant: the "
        "synthetic rows' plant spacing 0.25 m; for the parabolas 0.5 and 1.0 m give the same "
        "split of bench_rows' frames: straight ≤ 11.1, curved ≥ 36.2); 0: every cell "
        "independent (|t| 1.2–1.6× higher there), m",
    )
    concentric_arcs: bool = Field(
        True, description="a curved fit (degree 2, the parabolas' curvature kept by "
        "min_curvature_t) also tries the rows as concentric circles, A(x² + y²) − x + c·y + "
        "D_k = 0 (shared centre, D_k = d_0 + d_1 k + d_2 k² "
        "with equal_spacing: equally spaced radii; parallel lines as A → 0), and keeps the "
        "model of the two (as many parameters) with the lower robust loss: the circles fit "
        "O rows and rows planted as offsets of one another, where the parabolas x = a_k + "
        "b y + (c + c′k) y² miss y⁴/8R³ (noise-free O rows of R 8 m: ψ −0.8° to −3.1° at the "
        "robot, the circles 0.0°); the parabolas fit rows shifted sideways. Mean ψ / e "
        "error, parabolas -> both: bench_rows open loop, 12 frames 640x480, exact 1.52° / "
        "2.04 cm -> 1.22° / 1.99, SGBM 1.53° / 1.85 -> 1.21° / 1.52; its held-out half "
        "(mirrored poses, seeds 300+) exact 2.08° / 2.55 -> 2.00° / 2.47, SGBM 2.81° / "
        "3.93 -> 2.62° / 3.67; test_follow's six 320x240 frames exact 2.82° / 3.69 -> "
        "2.63° / 3.41, SGBM 2.50° / 3.25 -> 2.52° / 3.12; gentle O rows (min_curvature_t) "
        "exact 2.36° / 4.53 -> 2.39° / 4.64, SGBM 2.26° / 4.66 -> 2.29° / 4.79. CPU of the "
        "fit on curved rows +1.2–1.7 ms (bench_rows' 12 frames 4.9 -> 6.2 ms), straight "
        "rows unchanged (speed frame 4.6 ms); flag",
    )
    curve_against_lines: bool = Field(
        True, description="a curved fit (degree ≥ 2 after min_curvature_t) is kept only when "
        "it explains every crop cell of the window (Σ height-weighted Tukey loss to the "
        "nearest fitted row, cells outside the bands included) no worse than the rows found "
        "again as lines: the growing windows assign their cells by the last window's fit, "
        "so a curvature fitted to a few near plants takes the far plants out of its bands "
        "and then confirms itself (cropsight demo rows recording with the cell history, "
        "frames 2-3: ψ −15.2° / −14.5°, true −2.9°, the carried cells within 0.3 / 1.8 cm of "
        "an exact carry; with it −1.8° / −1.6°). bench_closedloop 6 + 6 default and 6 + 6 "
        "held-out runs unchanged (the lines lose on S and O rows); CPU +2 ms on a curved "
        "frame's fit (4.7 -> 6.7 ms), flag",
    )
    equal_spacing: bool = Field(
        True, description="row intercepts a_k = a_0 + kΔ (equally spaced rows, Δ fitted), so "
        "every row's plants inform e; False: a free intercept per row",
    )
    curvature_per_row: bool = Field(
        True, description="curvature varies linearly across rows (concentric, O-shaped rows)"
    )
    neighbour_rows: int = Field(
        2, ge=0, description="rows each side of the followed one fitted jointly with it, count"
    )
    min_span_for_curve_m: float = Field(
        1.2, gt=0, description="degree k + 1 of the centre line needs the row's cells to span "
        "k times this in y (degree 2 from 1.2 m, 3 from 2.4 m), m"
    )
    near_weight_length_m: float = Field(
        3.0, gt=0, description="cells are weighted by exp(−y/length): ψ and e are wanted at "
        "the robot, so near plants count more than far ones, m",
    )
    initial_window_m: float = Field(
        1.5, gt=0, description="the rows are first found within this distance ahead (where "
        "a curve is still nearly straight); the fit then grows by window_growth_m, m",
    )
    initial_window_from_view: bool = Field(
        True, description="the first window starts at the nearest crop cell where that lies "
        "ahead of the robot reference point (a camera ahead of the robot centre, without cell "
        "history: the closed loop's first frames see the ground from ~1 m ahead of the "
        "centre, so a window measured from the centre held 0.5 m of view, two plants a row, "
        "and a gap of three plants took the followed row out of the row search). "
        "bench_closedloop S seed 2001 with followed_peak_ratio: |e| max 6.80 -> 6.33 cm, "
        "steering error 2.59° -> 2.53°; bench_rows open loop ψ / e error, exact 1.22° / "
        "1.99 cm -> 1.25° / 1.92, SGBM 1.21° / 1.52 -> 1.30° / 1.62, held-out exact 2.00° / "
        "2.47 -> 1.95° / 2.39, SGBM 2.62° / 3.67 -> 2.63° / 3.61, flag",
    )
    window_growth_m: float = Field(
        1.0, gt=0, description="growth of the fitted window per re-assignment of cells, m"
    )
    robust_iterations: int = Field(4, ge=0, description="IRLS re-weightings, count")
    robust_scale_m: float = Field(
        0.08, gt=0, description="Tukey biweight cut-off of the lateral residual, m"
    )
    min_cells: int = Field(12, ge=3, description="fewest occupied cells for a row fit, count")
    headland_m: float = Field(
        1.2, gt=0,
        description="the followed row must have crop within this distance ahead of the "
        "robot reference point, else the frame is a headland (no crop ahead), m",
    )
    history_frames: int = Field(
        40, ge=0, description="frames with an odometry pose keep the crop cells of this "
        "many earlier frames, carried into the current ground frame by the vehicle's motion "
        "(a local map: fills the ground the camera has passed, under the pure-pursuit goal; "
        "0 = off). bench_closedloop, 6 seeds: steering error S 1.66° / O 1.60° with 10, "
        "S 1.61° with 20 (cells near the goal were seen from farther, with the neighbour "
        "rows in view); 40 with history_behind_m 1.5 and the local re-fit along the row: "
        "S 1.20° / O 1.35°, count",
    )
    camera_yaw_on_vehicle_deg: float = Field(
        0.0, ge=-90, le=90, description="the camera's yaw on the vehicle, + turned right of "
        "the vehicle's forward axis (the mount; frames' poses are T_world_vehicle, the "
        "ground frame's y is the camera's level forward axis): the cell history carries "
        "cells with the pose turned by it, deg",
    )
    history_ground_heading: bool = Field(
        True, description="the cell history turns each frame's cells by that frame's fitted "
        "ground heading on the vehicle (from the mount, ground.camera_pitch_deg and "
        "camera_yaw_on_vehicle_deg, and the frame's T_ground_camera: the fitted ground's y "
        "is the camera's level forward axis, which turns with the vehicle's roll on a "
        "pitched camera), not by the fixed mount yaw. Demo recording poses, true ground "
        "frames, 0 -> 3 frames: carried cells 0.82 -> 0.07 cm off (mean), the mount pitch "
        "3° off; a mount yaw 3° off costs 1.6 cm (the fixed yaw, as wrong: 0.8); flag",
    )
    history_behind_m: float = Field(
        1.5, ge=0, description="carried-over cells are kept down to this distance behind "
        "the camera foot, m",
    )
    local_fit_joint: bool = Field(
        True, description="the local re-fit around the pure-pursuit goal "
        "(steering.goal_local_width_m) fits every fitted row jointly (own intercepts, shared "
        "shape) instead of the followed row alone: a row's few plants near the goal scatter "
        "about its centre line (synthetic rows: 3 cm), its neighbours' plants average that "
        "out (bench_closedloop with history_frames 20: S 1.61° → 1.42° steering error)",
    )
    local_min_width_m: float = Field(
        0.6, gt=0, description="the local re-fit's σ (steering.goal_local_width_m) shrinks "
        "to the distance the followed row's cells reach behind the goal, down to this (a "
        "fresh start without cell history: S-path test loop, 30 steps, 160×120: steering "
        "error 2.02° with a fixed σ of 1 m, 1.42° with 0.6 m), m",
    )
    local_fit_along_row: bool = Field(
        True, description="the joint local re-fit is repeated in a frame turned to the "
        "followed row's tangent at the goal: rows are equally spaced along its normal, not "
        "along the vehicle's x axis (exact plant positions of bench_closedloop's 6 S / 6 O "
        "fields: steering error against the true path S 1.11° → 0.99°, O 0.80° → 0.74°; "
        "noise-free rows: O 0.68° → 0.09°)",
    )
    local_equal_spacing: bool = Field(
        True, description="the joint local re-fit ties the rows' intercepts to a lattice "
        "a_k = a_0 + kΔ (True) or gives each row its own (False: the neighbours inform only "
        "the shape). The camera sees the near side of a neighbour row's plants, so its crop "
        "cells lie 2–4 cm toward the robot (measured on a bench_closedloop S field), unequally "
        "left and right; through the lattice that moves the followed row, flag",
    )
    goal_circles: bool = Field(
        True, description="the pure-pursuit goal (with steering.goal_local_width_m > 0) lies "
        "on concentric circles fitted to every cell of the fitted rows (history and view) "
        "where they fit better than sideways-shifted cubics (goal_circle_loss_ratio), on "
        "curved rows only: O rows are concentric circles, and the plants of every row over "
        "the few metres of history and view pin the followed row better than the local "
        "window around the goal. bench_closedloop (6 + 6 runs) steering error S 1.19° -> "
        "1.19°, O 1.35° -> 1.11°; |e| mean / max / SD S 2.04 / 5.00 / 1.26 -> 2.05 / 5.00 / "
        "1.26 cm, O 1.28 / 5.31 / 1.11 -> 1.15 / 5.44 / 1.09 cm. CPU +2–4 ms on a curved "
        "640x480 frame (straight rows skip it), flag",
    )
    goal_circle_loss_ratio: float = Field(
        0.97, gt=0, description="the circles (4 parameters) are kept when their mean Tukey "
        "loss is below this × the rival's (rows as sideways-shifted copies of a cubic with "
        "slope and curvature changing across rows, 7 parameters) on the same cells. Loss "
        "ratio, 5th–95th percentile over logged bench_closedloop steps (seeds 1001–1003): O "
        "rows 0.93–1.01, S rows 0.95–1.09; replayed on the 6 + 6 logged runs, 0.96 and 0.98 "
        "gave the S steering error of the local fit alone (1.19°) and O 1.35° -> 1.09–1.10°, "
        "ratio",
    )
    local_interpolation_degree: int = Field(
        4, ge=2, le=4, description="degree of the local re-fit around the pure-pursuit goal "
        "(steering.goal_local_width_m) once the followed row's cells reach "
        "local_interpolation_reach_m ahead of the robot reference point (the cell history "
        "has filled the ground under the robot: the goal is interpolated); before, a "
        "quadratic. A quadratic with Gaussian weights of σ 1 m is biased at its centre by the "
        "row's y⁴ term (one noise-free S row of 002_'s shape, cells from 1 m behind the "
        "robot: goal up to 0.96 cm off, quartic 0.17). bench_closedloop steering error / "
        "mean |e| / SD |e|, 2 -> 4: S 1.19° / 2.05 / 1.27 cm -> 1.16° / 1.85 / 1.24 cm, "
        "held-out seeds 2001-2006 S 1.76° / 2.46 / 1.56 -> 1.68° / 2.27 / 1.52 (mean |e| "
        "lower on all 12 S runs, the steering error on 7), O 1.11° -> 1.12° and held-out "
        "0.85° -> 0.85° (|e| unchanged: the O goal is mostly on the concentric circles); a "
        "cubic (S seeds 1001-1003): 1.13° -> 1.17°, count",
    )
    local_interpolation_reach_m: float = Field(
        0.2, description="the followed row's cells reach the robot when the nearest lies "
        "within this distance ahead of the reference point (or behind it), m",
    )
    local_reassign_iterations: int = Field(
        2, ge=0, description="the joint local re-fit re-assigns every crop cell within 3σ "
        "of the goal to the nearest row of its own model this many times (the far part of "
        "the joint fit assigns the cells first; on O rows of radius 4 m its quadratic has "
        "left the rows 3 m ahead), count",
    )


class InstructionConfig(StageConfig):
    """002_ Eq. 7–11 thresholds."""

    theta_t_deg: float = Field(35.0, gt=0, description="θ_t: turn vs turn-then-straight, deg")
    d_t_m: float = Field(0.15, gt=0, description="d_t: straight while |d| < d_t, m")


class SteeringConfig(StageConfig):
    """Steering law: pure pursuit on (ψ, e) (default) or a curve fitted to logged (θ, σ)."""

    model: Literal["pure_pursuit", "fitted_curve"] = Field(
        "pure_pursuit", description="which steering model turns the estimate into σ"
    )
    lookahead_m: float = Field(1.0, gt=0, description="pure pursuit look-ahead distance, m")
    wheelbase_m: float = Field(
        1.07, gt=0, description="length L of the robot (002_: 107 cm), used as wheelbase, m"
    )
    max_steer_deg: float = Field(30.0, gt=0, le=89, description="steering angle limit, deg")
    goal_on_curve: bool = Field(
        True, description="pure pursuit's goal point lookahead_m from the robot is taken on "
        "the fitted centre curve (exact on arcs; needs no extrapolation of ψ, e back to a "
        "robot centre the camera does not see); False: on the line through (ψ, e)")
    goal_local_width_m: float = Field(
        1.0, ge=0, description="> 0: the goal point lies on a quadratic re-fitted to the "
        "rows' cells with Gaussian weights of this σ around it (0: the joint fit; σ shrinks "
        "to follow.local_min_width_m where the cells do not reach behind the goal). With 40 "
        "history frames, 1.5 m behind, 2 + 2 recorded bench_closedloop runs: steering error "
        "S 1.07° / O 1.23° with 0.6, S 0.95° / O 1.17° with 1.0, m")
    curvature_feedforward: bool = Field(
        True, description="the line form (ψ, e; also used while a track is held) adds the "
        "row's fitted curvature: κ = 2 x_goal / L_d² + κ_row (a plain line law settles "
        "≈ L_d²/2R off an arc of radius R)")


class RowLinesConfig(StageConfig):
    """All visible rows as image polylines: a periodic-energy fit of the green profile of
    each horizontal band, the best smooth (spacing, phase) path by dynamic programming
    (after Vidović, Cupec & Hocenski 2016)."""

    min_spacing_px: float = Field(8.0, gt=1, description="smallest row spacing searched, px")
    max_spacing_ratio: float = Field(
        0.7, gt=0, le=1, description="largest row spacing searched, as a share of the width"
    )
    n_spacings: int = Field(48, ge=8, description="log-spaced spacing candidates, count")
    max_log_step: float = Field(
        0.017, gt=0, description="change of log spacing from one image row to the next that "
        "the DP always allows (more where max_spacing_change_px needs it)"
    )
    max_spacing_change_px: float = Field(
        0.8, ge=0, description="largest change of the row spacing from one image row to the "
        "next (flat ground: d = α(v − v_horizon), so a fixed α in px per row; CRBD ground "
        "truth: 99th percentile 0.81), px per image row"
    )
    max_row_shift_px: float = Field(
        0.75, ge=0, description="largest sideways move of the row pattern (phase times "
        "spacing) from one image row to the next (CRBD ground truth: 99th percentile "
        "0.71); near the horizon, where d is small, this is several phase bins per band, "
        "px per image row"
    )
    smoothing_degree: int = Field(
        3, ge=1, le=5,
        description="polynomial degree of the row-centre fit c(v) where offset_smoothing is 0"
    )
    spacing_degree: int = Field(
        2, ge=1, le=3, description="polynomial degree of the row-spacing fit d(v) where "
        "spacing_smoothing is 0 (1 = flat ground and an ideal lens; 2 absorbs lens "
        "distortion and uneven ground: CRBD first half CRDA 0.798 with 1, 0.814 with 2), count"
    )
    offset_smoothing: float = Field(
        1.2e-5, ge=0, description="smoothing-spline penalty of the central-row offset c(v): "
        "λ·bands·∫c''² over v/H, against weighted squared px residuals (0 = polynomial of "
        "smoothing_degree), px² per unit curvature²"
    )
    fit_score_power: float = Field(
        3.0, ge=0, description="each band's weight in the c(v), d(v) fits is its path "
        "correlation to this power over d² (CRBD first half CRDA 0.831 with power 1 and no "
        "1/d², 0.839 with 3 and 1/d²), exponent"
    )
    spacing_smoothing: float = Field(
        3.6e-5, ge=0, description="smoothing-spline penalty of the row spacing d(v), as "
        "offset_smoothing (0 = polynomial of spacing_degree), px² per unit curvature²"
    )
    profile_index: Literal["exg_rgb", "exg_chromatic"] = Field(
        "exg_rgb", description="vegetation index of the band profiles: 'exg_rgb' = 2G − R − B "
        "of the RGB scaled to 0–1, which weighs each pixel by its brightness so that dark "
        "shadow and soil pixels, whose chromatic coordinates are mostly noise, count little "
        "(CRBD CRDA, first/second half: 0.853/0.834, against 0.853/0.812 with "
        "'exg_chromatic'); 'exg_chromatic' = 2g − r − b on chromatic coordinates "
        "(Woebbecke et al. 1995, the Otsu mask's index)"
    )
    binarise_profile: bool = Field(
        False, description="correlate the Otsu vegetation mask instead of the graded excess "
        "green (CRBD first half CRDA with min_band_green_share 0: 0.838 with the mask, 0.853 "
        "with ExG), flag"
    )
    min_band_green_share: float = Field(
        0.0, ge=0, le=1, description="below the first band that shows both crop and soil, "
        "a band whose Otsu-green share is under this is not scored (0: every band is, since "
        "the graded ExG still shows sparse seedlings the mask misses: CRBD first half CRDA "
        "0.841 with 0.02, 0.853 with 0), ratio"
    )
    min_profile_energy_ratio: float = Field(
        0.02, ge=0, description="rows whose green share is below this carry no row, ratio"
    )
    count: int = Field(3, ge=1, description="rows reported, centred on the image centre, count")
    band_px: int = Field(
        4, ge=1, description="image rows averaged into one profile (one DP stage), px"
    )
    phase_bins: int = Field(
        32, ge=8, description="candidate row phases c/d per spacing (c resolution d/bins), count"
    )
    spacing_shrinks_upwards: bool = Field(
        True, description="the DP never lets the row spacing grow from one band to the band "
        "above: flat ground below the horizon is farther the higher its image row and d ∝ "
        "1/depth (CRBD ground truth: d shrinks downwards in 0.02 % of image rows, one image, by "
        "≤ 0.032 px per row; CRDA first/second half 0.857/0.841 without, 0.862/0.842 with), "
        "flag"
    )
    max_phase_step_bins: int = Field(
        2, ge=1, description="change of the phase from one band to the next that the DP "
        "always allows (more where max_row_shift_px needs it), bins"
    )
    transition_penalty: float = Field(
        0.02, ge=0, description="DP cost per squared bin of spacing or phase change between "
        "bands, in units of the per-band normalised correlation (−1..1)"
    )
    bump_width_ratio: float = Field(
        0.12, gt=0, le=0.5, description="Gaussian σ of each row bump of the periodic "
        "template, as a share of the spacing"
    )
    template_harmonics: int = Field(
        3, ge=1, le=8, description="Fourier harmonics of the periodic template, count"
    )
    window_spacings: float = Field(
        1.5, gt=0, description="Gaussian σ of the window centred on the image centre over "
        "which a band is correlated, in row spacings (the central rows decide; lens "
        "distortion and uneven ground at the image sides do not)"
    )
    min_mean_score: float = Field(
        0.39, ge=0, le=1, description="mean normalised correlation along the best path below "
        "which there is no periodic row pattern (ok=False; all 141 CRBD images 0.45-0.9; "
        "30 % random green pixels or blobs at 160×120, 30 images: 0.13-0.32, mean 0.22), "
        "ratio"
    )
    min_exg_contrast: float = Field(
        0.03, ge=0, description="smallest ExG gap between the vegetation and soil means for "
        "the split to be real (else the image is all soil or all canopy; faint CRBD "
        "seedlings ≈ 0.047), ExG units"
    )
    min_vegetation_exg: float = Field(
        0.03, description="mean ExG the vegetation class must reach to be plants (soil ≈ 0; "
        "pale CRBD seedlings ≈ 0.039), ExG units"
    )


class TrackingConfig(StageConfig):
    """Temporal smoothing, outlier gate, hold-last-good and end-of-row."""

    smoothing: float = Field(
        0.5, gt=0, le=1, description="exponential smoothing gain of ψ, e (1 = no smoothing)"
    )
    max_jump_e_m: float = Field(0.15, gt=0, description="a jump in e above this is an outlier, m")
    max_jump_psi_deg: float = Field(
        15.0, gt=0, description="a jump in ψ above this is an outlier, deg"
    )
    goal_smoothing: float = Field(
        1.0, gt=0, le=1, description="smoothing gain of the pure-pursuit goal's lateral offset "
        "(1 = none: the default, since smoothing lags the goal on curves — measured ~1° of "
        "steering error at 0.5 — and with odometry poses the follow.history_frames carry-over "
        "filters the row itself; 0.5 was the earlier default), ratio")
    max_jump_goal_m: float = Field(
        0.08, gt=0, description="a jump of the goal's lateral offset above this is an outlier, m")
    hold_frames: int = Field(
        5, ge=0, description="frames the last good estimate is held after failures, count"
    )
    end_of_row_frames: int = Field(
        3, ge=1, description="consecutive no-crop frames after good ones = end of row, count"
    )


class RowsConfig(StageConfig):
    """Crop-row navigation from stereo or RGB-D (002_: confidence dense image, θ, d)."""

    ground: GroundConfig = Field(default_factory=GroundConfig, description="ground transform")
    elevation: ElevationConfig = Field(
        default_factory=ElevationConfig, description="elevation image (002_ §3.1)"
    )
    edges: EdgeConfig = Field(default_factory=EdgeConfig, description="edge contours (§3.2)")
    navigation: NavigationConfig = Field(
        default_factory=NavigationConfig, description="navigation parameters (§3.3–3.4)"
    )
    follow: FollowConfig = Field(
        default_factory=FollowConfig, description="ψ, e of the followed row on the ground"
    )
    instructions: InstructionConfig = Field(
        default_factory=InstructionConfig, description="five instructions (Eq. 7–11)"
    )
    steering: SteeringConfig = Field(default_factory=SteeringConfig, description="steering law")
    row_lines: RowLinesConfig = Field(
        default_factory=RowLinesConfig, description="all visible rows as polylines"
    )
    tracking: TrackingConfig = Field(default_factory=TrackingConfig, description="tracking")
    stereo_preset: Literal["fast", "quality"] = Field(
        "fast", description="SGBM preset used when a stereo frame comes without disparity"
    )
