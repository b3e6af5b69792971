"""ψ and e of the followed crop row, fitted on the ground plane from the 3D crop points.

002_'s θ and d (Eq. 5–6) are measured on image tangents at one image row; a controller
needs the robot's heading error and lateral offset, which this module measures where
they are defined, on the ground (bird's-eye, frame of :mod:`cropsight.rows.ground`: x
right, y forward, z up, origin below the camera):

1. crop points = vegetation pixels higher than ``min_crop_height_m`` above the soil,
   strided, inside the look-ahead window; each is binned onto a ``cell_m`` grid and a
   cell's weight is the mean height of its points (plant centres are highest; binning also
   removes the image's bias toward near, densely sampled ground);
2. the rows' heading: for every candidate slope s = tan ψ the cells are sheared,
   x' = x − s (y − y_r), and histogrammed across the rows; the slope whose histogram is
   sharpest (largest Σ bin²) wins (a Hough transform over parallel lines, one bincount);
3. the followed row is the histogram peak nearest the robot (it straddles the row);
4. its centre line x(y) is a polynomial fitted to the cells within ``band_half_width_m``
   of it by iteratively re-weighted least squares (Tukey biweight), so gaps between
   plants, a neighbour's leaves or a weed do not pull it; curved, the rows are parabolas
   or concentric circles, whichever fits with the lower robust loss; the curvature is
   kept only when its t statistic, with a standard error that takes the cells of a
   plant-sized block as one sample (cluster-robust), reaches ``min_curvature_t``
   (extrapolated to the robot, a curvature fitted to plant scatter turns into ψ and e
   errors);
5. ψ (deg) = atan x'(y_r), positive when the robot points left of the row direction;
   e (m) = x_r − x(y_r), positive when the robot reference point is right of the row.

ψ and e at a robot centre behind the camera are extrapolations: with the closed loop's
mount (camera 0.535 m ahead of the centre, 1 m high, 38° pitch) the nearest visible
ground is ~1 m ahead of the centre, and on S rows the curve there is not the curve under
the robot (measured: 26 cm, 20° mean error). The steering therefore does not use them
while tracking: pure pursuit takes its goal point on the fitted curve itself,
:meth:`FollowedRow.goal_point_m`, where the camera sees the row.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from cropsight.errors import InputError
from cropsight.rows.config import FollowConfig
from cropsight.rows.ground import mirror_symmetric_columns
from cropsight.units import deg_to_rad, rad_to_deg

__all__ = ["FollowedRow", "GroundCellHistory", "crop_ground_cells", "fit_followed_row",
           "ground_yaw_on_vehicle", "mount_rotation"]

#: smoothing kernel of the heading histogram (bins): a row's leaves spread over a few
HISTOGRAM_KERNEL = np.array([1.0, 2.0, 3.0, 2.0, 1.0]) / 9.0
#: samples of the curve searched for the pure-pursuit goal point (1 mm steps over 1 m)
GOAL_SAMPLES = 1001
#: the local re-fit around the goal: a quadratic (config.local_interpolation_degree where
#: the cell history reaches the robot), from at least this many cells
LOCAL_FIT_DEGREE = 2
LOCAL_FIT_MIN_CELLS = 12
#: cells farther than this many σ of the local window from its centre are not re-assigned
LOCAL_WINDOW_SIGMAS = 3.0
#: the local fit is returned as a polynomial of this degree fitted over ±LOCAL_POLY_SIGMAS σ
LOCAL_POLY_DEGREE = 4
LOCAL_POLY_SIGMAS = 1.5
LOCAL_POLY_SAMPLES = 61
#: the concentric-circle rows returned as polynomials of this degree, sampled over the fit
CONIC_POLY_DEGREE = 4
CONIC_POLY_SAMPLES = 81
#: fits of the circles with the row centres of the previous fit in their x² regressor, at
#: most, until no centre moves by CONIC_TOLERANCE_M
CONIC_ITERATIONS = 6
CONIC_TOLERANCE_M = 1e-3
#: smallest horizontal length of a pose's forward axis (else it is not a ground vehicle)
MIN_FORWARD_IN_PLANE = 0.5
#: the concentric-circle goal: Gauss-Newton steps per fit, re-assignments of the cells, the
#: smallest radius (m) and the largest distance from the local fit's goal (m, a gross-failure
#: gate: a circle fitted across an S bend's inflection can collapse)
CIRCLE_ITERATIONS = 4
CIRCLE_REASSIGN = 2
CIRCLE_MIN_RADIUS_M = 1.0
CIRCLE_MAX_GOAL_SHIFT_M = 0.05
#: the rival of the circles: rows as sideways-shifted copies of one cubic whose slope and
#: curvature change linearly across the rows (k·y, k·y²), centred this far ahead (m)
RIVAL_DEGREE = 3
RIVAL_CENTRE_M = 1.5


@dataclasses.dataclass(frozen=True, eq=False)
class FollowedRow:
    """The followed row on the ground.

    ``coeffs`` x(y) polynomial in (y − y_r), highest power first, metres; ``cells_m``
    (N, 3) x, y, weight of the row's cells; ``all_cells_m`` (M, 3) every crop cell;
    ``no_crop_ahead``: the failure is a missing crop row near the robot (headland).
    """

    ok: bool
    reason: str = ""
    no_crop_ahead: bool = False
    psi_deg: float = math.nan
    e_m: float = math.nan
    curvature_per_m: float = math.nan
    y_ref_m: float = 0.0
    coeffs: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    cells_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    all_cells_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    #: cells of every fitted row (N, 3) x, y, weight and their row index (N,), 0 = followed
    fitted_cells_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    fitted_rows: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, int))
    config: FollowConfig | None = None
    #: the joint fit kept the rows' curvature (min_curvature_t)
    curved: bool = False

    def centre_x_m(self, y_m: np.ndarray) -> np.ndarray:
        """x (m) of the fitted centre line at ground distances ``y_m`` (m)."""
        return np.polyval(self.coeffs, np.asarray(y_m, dtype=np.float64) - self.y_ref_m)

    def local_coeffs(self, y_centre_m: float, width_m: float) -> np.ndarray:
        """x(y − y_ref) polynomial (highest power first; a quadratic, a quartic where the
        cells reach the robot, :meth:`local_degree`) re-fitted to the row's cells with
        Gaussian weights of σ ``width_m`` around ``y_centre_m`` (ground y, m): the curve
        near one point, free of the far part's shape; the joint fit where too few cells.

        With ``config.local_fit_joint`` and ≥ 2 fitted rows, every visible row is fitted at
        once (:func:`_local_joint_fit`): the neighbours' plants average out the scatter of
        the followed row's few plants near the goal."""
        c = self.cells_m
        degree = LOCAL_FIT_DEGREE
        if self.config is not None and c.shape[0]:
            # no wider than the row's cells reach behind the centre (without a cell history
            # the goal lies before the view: a wide window would extrapolate its far shape)
            behind = y_centre_m - float(c[:, 1].min())
            width_m = max(min(width_m, behind), min(width_m, self.config.local_min_width_m))
            degree = self.local_degree()
        if c.shape[0] < LOCAL_FIT_MIN_CELLS or np.ptp(c[:, 1]) < width_m:
            return self.coeffs
        if (self.config is not None and self.config.local_fit_joint
                and np.unique(self.fitted_rows).size >= 2):
            return _local_joint_fit(self.fitted_cells_m, self.fitted_rows, self.all_cells_m,
                                    y_centre_m, width_m, self.y_ref_m, self.config, degree)
        w = c[:, 2] * np.exp(-0.5 * ((c[:, 1] - y_centre_m) / width_m) ** 2)
        return np.polyfit(c[:, 1] - self.y_ref_m, c[:, 0], degree, w=np.sqrt(w))

    def local_degree(self) -> int:
        """Degree of :meth:`local_coeffs`: ``config.local_interpolation_degree`` where the
        followed row's cells reach ``config.local_interpolation_reach_m`` ahead of the
        reference point or behind it (the cell history has filled the ground under the
        robot: the goal lies between cells, on both sides), else LOCAL_FIT_DEGREE.

        A quadratic fitted with Gaussian weights of σ around the goal is biased there by
        the row's y⁴ term (x⁗ y⁴/24 → −3σ⁴·x⁗/24 at the centre; one noise-free S row of
        002_'s shape, 0.5 m amplitude, 8 m wavelength, cells from 1 m behind the robot,
        σ 1 m: goal up to 0.96 cm off, the quartic's 0.17); ahead of the nearest cells (no
        history) a quartic would extrapolate the plants' scatter. Five such rows through
        the joint re-fit along the row: 0.38 -> 0.47 cm mean (the turned frame, where S
        rows are not sideways copies of one curve, limits it there)."""
        c = self.cells_m
        if (self.config is None or c.shape[0] == 0
                or float(c[:, 1].min()) > self.y_ref_m + self.config.local_interpolation_reach_m):
            return LOCAL_FIT_DEGREE
        return self.config.local_interpolation_degree

    def goal_point_m(self, distance_m: float, x_ref_m: float = 0.0,
                     local_width_m: float = 0.0) -> tuple[float, float]:
        """(x, y) (m, ground frame) of the first point of the centre curve ahead of the
        reference point (``x_ref_m``, ``y_ref_m``) at ``distance_m`` from it: pure
        pursuit's goal point, taken on the fitted curve itself (NaN when not ok); with
        ``local_width_m`` > 0 on :meth:`local_coeffs` around the joint fit's goal, or, on
        curved rows with ``config.goal_circles``, on concentric circles fitted to every
        row's cells where they fit the rows (:func:`_concentric_goal`)."""
        if not self.ok or self.coeffs.size == 0:
            return math.nan, math.nan
        coeffs = self.coeffs
        if local_width_m > 0:
            _, y0 = self.goal_point_m(distance_m, x_ref_m)
            coeffs = self.local_coeffs(y0, local_width_m)
        dy = np.linspace(0.0, distance_m, GOAL_SAMPLES)
        dist = np.hypot(np.polyval(coeffs, dy) - x_ref_m, dy)
        j = int(np.argmax(dist >= distance_m))  # dist ends ≥ distance_m: there is a crossing
        if j == 0:
            return float(np.polyval(coeffs, 0.0)), self.y_ref_m
        t = (distance_m - dist[j - 1]) / max(dist[j] - dist[j - 1], 1e-12)
        y = dy[j - 1] + t * (dy[j] - dy[j - 1])
        goal = float(np.polyval(coeffs, y)), float(y + self.y_ref_m)
        if (local_width_m > 0 and self.curved and self.config is not None
                and self.config.goal_circles and np.unique(self.fitted_rows).size >= 2):
            ring = _concentric_goal(self, distance_m, x_ref_m, goal)
            if ring is not None:
                return ring
        return goal


def crop_ground_cells(
    points_camera: np.ndarray,
    crop: np.ndarray,
    T_ground_camera: np.ndarray,
    config: FollowConfig | None = None,
) -> np.ndarray:
    """Occupied ground cells of the crop → (M, 3) float64 cell centre x, y (m) and weight
    (mean height of its crop points, m).

    ``points_camera`` (H, W, 3) float32 camera-frame points (m, NaN = none); ``crop``
    (H, W) bool vegetation pixels; ``T_ground_camera`` 4×4.
    """
    config = config or FollowConfig()
    if points_camera.ndim != 3 or points_camera.shape[2] != 3:
        raise InputError(f"points must be (H, W, 3), got {points_camera.shape}")
    if crop.shape != points_camera.shape[:2]:
        raise InputError(f"crop mask {crop.shape} and points {points_camera.shape[:2]} differ")
    s = config.sample_stride_px
    # mirror-symmetric columns (as the soil fit samples them): [::s] starts at column 0,
    # so a scene and its mirror image gave other cells
    cols = mirror_symmetric_columns(crop.shape[1], s)
    pts = points_camera[::s][:, cols][crop[::s][:, cols]]
    T = np.asarray(T_ground_camera, dtype=np.float32)
    g = pts @ T[:3, :3].T + T[:3, 3]
    with np.errstate(invalid="ignore"):
        g = g[g[:, 2] > config.min_crop_height_m]
    return bin_ground_cells(g, config.window_half_width_m, config.window_near_m,
                            config.window_far_m, config.cell_m)


def bin_ground_cells(points_m: np.ndarray, half_width_m: float, near_m: float, far_m: float,
                     cell_m: float) -> np.ndarray:
    """(N, 3) ground-frame x, y and a weight (m) → (M, 3) the occupied cells of the window
    |x| ≤ ``half_width_m``, ``near_m`` ≤ y < ``far_m``: cell centre x, y and the mean
    weight of its points (float64). The arithmetic keeps the points' dtype."""
    c = cell_m
    x0, y0 = -half_width_m, near_m
    nx = int(math.ceil(2 * half_width_m / c))
    ny = int(math.ceil((far_m - near_m) / c))
    with np.errstate(invalid="ignore"):
        ix = np.floor((points_m[:, 0] - x0) / c)
        iy = np.floor((points_m[:, 1] - y0) / c)
        keep = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    flat = (iy[keep] * nx + ix[keep]).astype(np.intp)
    count = np.bincount(flat, minlength=nx * ny)
    total = np.bincount(flat, weights=points_m[keep, 2].astype(np.float64), minlength=nx * ny)
    occ = np.flatnonzero(count)
    cy, cx = np.divmod(occ, nx)
    return np.stack([x0 + (cx + 0.5) * c, y0 + (cy + 0.5) * c, total[occ] / count[occ]], axis=1)


def _planar(T_world_vehicle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R (2, 2), t (2,)) of the horizontal part of ``T_world_vehicle`` (x right, y forward)."""
    T = np.asarray(T_world_vehicle, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise InputError(f"the pose must be a finite 4×4 T_world_vehicle, got shape {T.shape}")
    fwd = T[:2, 1]
    norm = float(np.hypot(fwd[0], fwd[1]))
    if norm < MIN_FORWARD_IN_PLANE:
        raise InputError("the pose's forward axis (y) is nearly vertical: not a ground vehicle")
    fx, fy = fwd / norm  # the forward axis in the world (x, y)
    # columns: the vehicle's right axis (forward turned clockwise) and its forward axis
    return np.array([[fy, fx], [-fx, fy]]), T[:2, 3].copy()


def mount_rotation(pitch_deg: float, yaw_right_deg: float = 0.0) -> np.ndarray:
    """``R_vehicle_camera`` (3×3) of a camera pitched ``pitch_deg`` below the vehicle's
    horizon and turned ``yaw_right_deg`` right of its forward axis, without roll (vehicle x
    right, y forward, z up; camera OpenCV)."""
    p, q = deg_to_rad(pitch_deg), deg_to_rad(yaw_right_deg)
    if not (math.isfinite(p) and math.isfinite(q)):
        raise InputError(f"mount angles must be finite, got {pitch_deg}, {yaw_right_deg}")
    # columns: the camera's x (right), y (down), z (optical axis) in vehicle coordinates
    right = np.array([math.cos(q), -math.sin(q), 0.0])
    ahead = np.array([math.sin(q), math.cos(q), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    optical = math.cos(p) * ahead - math.sin(p) * up
    down = -(math.cos(p) * up + math.sin(p) * ahead)
    return np.stack([right, down, optical], axis=1)


def ground_yaw_on_vehicle(T_ground_camera: np.ndarray, R_vehicle_camera: np.ndarray) -> float:
    """Heading (rad, + right) of the ground frame's y axis on the vehicle: its forward axis
    R_vehicle_camera · R_ground_cameraᵀ · ŷ seen from above."""
    T = np.asarray(T_ground_camera, dtype=np.float64)
    R = np.asarray(R_vehicle_camera, dtype=np.float64)
    if T.shape != (4, 4) or R.shape != (3, 3) or not (np.isfinite(T).all()
                                                      and np.isfinite(R).all()):
        raise InputError("T_ground_camera must be a finite 4×4 and R_vehicle_camera a finite "
                         f"3×3, got {T.shape} and {R.shape}")
    forward = R @ T[:3, :3].T[:, 1]
    if math.hypot(forward[0], forward[1]) < MIN_FORWARD_IN_PLANE:
        raise InputError("the ground frame's forward axis is nearly vertical on the vehicle: "
                         "check the mount rotation")
    return math.atan2(forward[0], forward[1])


@dataclasses.dataclass
class GroundCellHistory:
    """The crop cells of the last ``history_frames`` frames, carried into the current
    ground frame by the vehicle's odometry (a local map of the static plants).

    One frame sees the ground only from ~0.5 m ahead of the camera foot; a pure-pursuit
    goal 1 m ahead of the robot centre lies nearer, so the row curve there is an
    extrapolation. Carried over by the known motion between frames, the cells seen in
    earlier frames fill the ground the camera has passed, so the goal is interpolated and
    every plant is measured in several frames, with no lag (unlike smoothing the steering).

    Cells are kept in the world frame of ``T_world_vehicle`` (the frame's ``pose``: vehicle
    x right, y forward, z up, origin the robot reference point); the ground frame of a frame
    is taken as the vehicle's, shifted to the camera foot, ``(x_ref_m, y_ref_m)`` being the
    robot reference point in it. Mutable per-run state (the runner's RowsState holds it).
    """

    config: FollowConfig = dataclasses.field(default_factory=FollowConfig)
    frames: list = dataclasses.field(default_factory=list)

    def reset(self) -> None:
        """Forget the stored cells (e.g. after a headland turn or a pose jump)."""
        self.frames.clear()

    def merge(self, cells: np.ndarray, T_world_vehicle: np.ndarray, x_ref_m: float = 0.0,
              y_ref_m: float = 0.0, camera_height_m: float = 0.0,
              T_ground_camera: np.ndarray | None = None,
              R_vehicle_camera: np.ndarray | None = None) -> np.ndarray:
        """This frame's cells (M, 3) x, y, weight (m, ground frame) with the stored frames'
        cells carried into it, re-binned on the ``cell_m`` grid (a cell's weight = mean of
        its contributions) over y ≥ −``history_behind_m`` → (M′, 3); then stores ``cells``.

        The ground frame's origin is the camera foot: the camera sits ``camera_height_m``
        above the vehicle reference point's offset (−x_ref, −y_ref), so when the vehicle
        pitches or rolls the foot moves by about height × angle (1 m × 3° = 5 cm), which
        the full 3-D pose gives; the heading is the pose's planar one turned by
        ``camera_yaw_on_vehicle_deg`` (the ground frame follows the camera's heading, the
        pose the vehicle's: carried with the vehicle's, a camera yawed δ on it would move
        the cells sideways by sin δ × the distance driven, 3° over 3 m: 16 cm).

        With this frame's ``T_ground_camera`` (4×4, the fitted ground) and the camera's mount
        rotation ``R_vehicle_camera`` (3×3, :func:`mount_rotation`) the ground frame's
        heading on the vehicle is this frame's (:func:`ground_yaw_on_vehicle`), not the
        fixed mount yaw: the fitted ground's y is the camera's level forward axis, which
        turns with the vehicle's roll on a pitched camera (≈ sin roll × tan pitch: 2.6° of
        roll at 38° pitch, 2°). Measured on the demo recording's poses with its true ground
        frames: cells carried 0 → 3 frames (0.3 m) 0.82 cm off on average (1.05 max) with
        the fixed mount yaw, 0.07 (0.16) with this frame's, the mount's pitch 3° off.
        """
        cfg = self.config
        cells = np.asarray(cells, dtype=np.float64).reshape(-1, 3)
        R_world_vehicle, _ = _planar(T_world_vehicle)
        # the ground frame's y is the camera's level forward axis, turned by the mount yaw
        # from the vehicle's (columns: its right and forward axes in vehicle coordinates)
        yaw = deg_to_rad(cfg.camera_yaw_on_vehicle_deg)
        if T_ground_camera is not None and R_vehicle_camera is not None:
            yaw = ground_yaw_on_vehicle(T_ground_camera, R_vehicle_camera)
        R_vehicle_ground = np.array([[math.cos(yaw), math.sin(yaw)],
                                     [-math.sin(yaw), math.cos(yaw)]])
        R = R_world_vehicle @ R_vehicle_ground  # p_world = R p_ground + foot
        foot = -R_vehicle_ground @ np.array([x_ref_m, y_ref_m])  # in vehicle coordinates
        camera_in_vehicle = np.array([foot[0], foot[1], camera_height_m, 1.0])
        t = (np.asarray(T_world_vehicle, np.float64) @ camera_in_vehicle)[:2]
        world = cells[:, :2] @ R.T + t
        past = [f for f in self.frames[-cfg.history_frames:]] if cfg.history_frames else []
        self.frames = past + [np.concatenate([world, cells[:, 2:3]], axis=1)]
        if not past:
            return cells
        old = np.concatenate(past, axis=0)
        local = (old[:, :2] - t) @ R
        return self._rebin(cells, np.concatenate([local, old[:, 2:3]], axis=1))

    def _rebin(self, cells: np.ndarray, carried: np.ndarray) -> np.ndarray:
        """This frame's cells and the carried ones (M, 3) x, y, weight, re-binned."""
        cfg = self.config
        every = np.concatenate([cells, carried], axis=0)
        return bin_ground_cells(every, cfg.window_half_width_m, -cfg.history_behind_m,
                                cfg.window_far_m, cfg.cell_m)


def _heading_and_rows(cells: np.ndarray, y_ref: float, config: FollowConfig):
    """Best slope s = tan ψ and the smoothed sheared histogram (bins, x' of each bin)."""
    c = config.cell_m
    n_head = int(math.floor(config.max_heading_deg / config.heading_step_deg))
    slopes = np.tan(deg_to_rad(np.arange(-n_head, n_head + 1) * config.heading_step_deg))
    x, y = cells[:, 0], cells[:, 1]
    w = cells[:, 2] * np.exp(-np.maximum(y - y_ref, 0.0) / config.near_weight_length_m)
    shear = x[None, :] - slopes[:, None] * (y - y_ref)[None, :]
    # a whole number of cells either side of x' = 0, so the bins lie symmetric about it
    reach = config.window_half_width_m + abs(float(slopes[-1])) * config.window_far_m
    reach = c * math.ceil(reach / c)
    nb = int(round(2 * reach / c))
    bins = np.clip(np.floor((shear + reach) / c), 0, nb - 1).astype(np.intp)
    flat = (bins + nb * np.arange(slopes.size)[:, None]).ravel()
    hist = np.bincount(flat, weights=np.tile(w, slopes.size), minlength=slopes.size * nb)
    hist = hist.reshape(slopes.size, nb)
    # sharpness of the smoothed histograms: the cells lie on the cell_m grid, so on the
    # raw bins a slope whose shear steps a simple fraction of a bin per cell (tan 14°: ¼)
    # stacks them in fewer bins and wins by aliasing, not by fitting the rows (a 5 m
    # radius test row: 14° or 19° by a 2 mm shift of the bins; smoothed 15–16°)
    h = HISTOGRAM_KERNEL.size // 2
    padded = np.pad(hist, ((0, 0), (h, h)))
    smoothed = sum(kw * padded[:, j:j + nb] for j, kw in enumerate(HISTOGRAM_KERNEL))
    best = int(np.argmax((smoothed * smoothed).sum(axis=1)))
    smooth = smoothed[best]
    centres = -reach + (np.arange(nb) + 0.5) * c
    return float(slopes[best]), smooth, centres


def _row_peaks(hist: np.ndarray, centres: np.ndarray, config: FollowConfig,
               x_ref_m: float = math.nan) -> np.ndarray:
    """Row positions (sorted, m): local maxima of the sheared histogram above
    ``peak_ratio`` of the highest, greedily suppressed within ``min_row_spacing_m``; with
    a finite ``x_ref_m``, the surviving peak nearest it (the row the robot straddles) is
    kept from ``followed_peak_ratio`` of the highest."""
    inner = hist[1:-1]
    floor = config.peak_ratio
    if math.isfinite(x_ref_m):
        floor = min(floor, config.followed_peak_ratio)
    peaks = np.flatnonzero((inner >= hist[:-2]) & (inner > hist[2:])
                           & (inner >= floor * hist.max())) + 1
    if peaks.size == 0:
        peaks = np.array([int(np.argmax(hist))])
    kept: list[int] = []
    for p in peaks[np.argsort(-hist[peaks], kind="stable")]:
        if all(abs(centres[p] - centres[q]) >= config.min_row_spacing_m for q in kept):
            kept.append(int(p))
    keep = np.array(kept)
    strong = hist[keep] >= config.peak_ratio * hist.max()
    if math.isfinite(x_ref_m):
        strong[int(np.argmin(np.abs(centres[keep] - x_ref_m)))] = True
    return np.sort(centres[keep[strong]])


class _JointFit(NamedTuple):
    """The multi-row model of :func:`_joint_fit`: ``coef`` for the columns of
    :func:`_joint_design`; ``conic``: the rows are the concentric circles (or parallel
    lines) x = D_k + c·y + A(x² + y²); ``k2``: the lattice has a k² term (D_k of
    concentric circles of equally spaced radii); ``t``: |t| of the highest shared term;
    ``loss``: Σ w·ρ(r / robust_scale_m) of the last IRLS step (Tukey's ρ, 1 beyond the
    scale)."""

    coef: np.ndarray
    row_ids: np.ndarray
    degree: int
    per_row: bool
    lattice: bool
    conic: bool
    k2: bool
    t: float
    loss: float = math.inf


def _joint_design(x: np.ndarray, y: np.ndarray, k: np.ndarray, row_ids: np.ndarray,
                  degree: int, curvature_per_row: bool, lattice: bool, conic: bool = False,
                  k2: bool = False) -> np.ndarray:
    """Columns: the intercepts (one per row, or a_0 and the spacing Δ of a_k = a_0 + kΔ,
    with ``k2`` also k²), then shared y, y², (k·y²), y³ up to ``degree``; with ``conic``
    (degree 2) y and x² + y² instead (the circle A(x² + y²) − x + c·y + D_k = 0 solved for
    its linear x, ``x`` there the rows' centres at the cells' y, not the cells' own x)."""
    if lattice:
        cols = [np.ones((y.size, 1)), k[:, None].astype(np.float64)]
        if k2:
            cols.append((k * k)[:, None].astype(np.float64))
    else:
        cols = [(k[:, None] == row_ids[None, :]).astype(np.float64)]
    if conic:
        return np.concatenate(cols + [y[:, None], (x * x + y * y)[:, None]], axis=1)
    for p in range(1, degree + 1):
        cols.append((y ** p)[:, None])
        if p == 2 and curvature_per_row:
            cols.append((k * y * y)[:, None])
    return np.concatenate(cols, axis=1)


def _curvature_t(A: np.ndarray, x: np.ndarray, coef: np.ndarray, sw: np.ndarray,
                 column: int, clusters: np.ndarray | None = None) -> float:
    """|t| statistic of ``coef[column]`` (the shared y² term) of a weighted least-squares
    fit: coefficient / its standard error.

    With ``clusters`` (N,) non-negative int labels the standard error is cluster-robust
    (sandwich, CR1 small-sample factor): the cells of one plant share its position error
    (jitter, the side of it the camera sees), so they are not independent samples and
    the i.i.d. σ² of the weighted residuals understates the variance (measured: |t| 20.3
    i.i.d. vs 13.5 by plant-sized clusters on the demo's straight rows). Without, σ² is
    taken from the weighted residuals as if every cell were independent."""
    Aw = A * sw[:, None]
    n, p = np.count_nonzero(sw), A.shape[1]
    if n - p <= 0:
        return math.inf
    try:
        bread = np.linalg.inv(Aw.T @ Aw)
    except np.linalg.LinAlgError:
        return math.inf
    res = sw * (x - A @ coef)
    if clusters is None:
        var = float(np.sum(res ** 2)) / (n - p) * float(bread[column, column])
    else:
        used = sw > 0
        g = int(np.count_nonzero(np.bincount(clusters[used])))
        if g <= 1:
            return math.inf
        # the column's influence function summed per cluster: (A'WA)⁻¹ row · Σ_c A_i r_i
        per_cluster = np.bincount(clusters[used], weights=(Aw[used] @ bread[column])
                                  * res[used])
        var = float(np.sum(per_cluster ** 2)) * g / (g - 1) * (n - 1) / (n - p)
    se = math.sqrt(max(var, 0.0))
    return abs(float(coef[column])) / se if se > 0 else math.inf


def _joint_fit(cells: np.ndarray, k: np.ndarray, degree: int, config: FollowConfig,
               near_weight: bool = True, with_t: bool = True,
               start: _JointFit | None = None) -> _JointFit:
    """IRLS (Tukey) least squares of the multi-row model (:class:`_JointFit`; its ``t``:
    |t| of the highest shared term, y² or A at degree 2, y³ at 3; inf below degree 2 or
    without ``with_t``).

    With ``start`` (a fit of the same cells) the rows are the concentric circles
    (degree 2): x = D_k + c·y + A(x̂² + y²), x̂ the row centre at the cell's y, taken from
    ``start`` and then from the circles themselves until they settle (the cells' own x
    in x² would let each row's lateral spread, ±10 cm of leaves, set A)."""
    y, x = cells[:, 1], cells[:, 0]
    row_ids = np.unique(k)
    conic = start is not None and degree == 2
    per_row = config.curvature_per_row and row_ids.size >= 3 and degree >= 2 and not conic
    lattice = config.equal_spacing and row_ids.size >= 2
    k2 = conic and lattice and row_ids.size >= 3
    near = np.exp(-np.maximum(y, 0.0) / config.near_weight_length_m) if near_weight else 1.0
    w = cells[:, 2] * near
    centre, fit = x, start
    for it in range(CONIC_ITERATIONS if conic else 1):
        if conic:
            previous, centre = centre, np.empty_like(x)
            for kk in row_ids:
                m = k == kk
                centre[m] = _row_x(fit, int(kk), y[m])
            if it > 0 and float(np.max(np.abs(centre - previous))) < CONIC_TOLERANCE_M:
                break  # the last fit's regressor already had these centres
        A = _joint_design(centre, y, k, row_ids, degree, per_row, lattice, conic, k2)
        robust = np.ones_like(w)
        coef = np.zeros(A.shape[1])
        for _ in range(config.robust_iterations + 1):
            sw = np.sqrt(w * robust)
            if np.count_nonzero(sw) <= A.shape[1]:
                break
            Aw = A * sw[:, None]
            if conic:  # a few columns: the normal equations cost half an SVD's CPU
                coef = np.linalg.lstsq(Aw.T @ Aw, Aw.T @ (x * sw), rcond=None)[0]
            else:
                coef = np.linalg.lstsq(Aw, x * sw, rcond=None)[0]
            r = (x - A @ coef) / config.robust_scale_m
            robust = np.where(np.abs(r) < 1.0, (1.0 - r * r) ** 2, 0.0)
        fit = _JointFit(coef, row_ids, degree, per_row, lattice, conic, k2, math.inf)
    u = (x - A @ coef) / config.robust_scale_m
    loss = float(np.sum(w * np.where(np.abs(u) < 1.0, 1.0 - (1.0 - u * u) ** 3, 1.0)))
    t_curv = math.inf
    if with_t and degree >= 2 and np.count_nonzero(sw) > A.shape[1]:
        # the highest shared term: y² (after the intercepts and y), A (the conic's last
        # column) or y³ (the last column)
        column = (A.shape[1] - 1 if conic or degree > 2
                  else (2 if lattice else row_ids.size) + 1)
        clusters = None
        if config.curvature_cluster_m > 0:  # plant-sized blocks along each row
            block = np.floor(y / config.curvature_cluster_m)
            block = (block - block.min()).astype(np.intp)
            clusters = (k - k.min()).astype(np.intp) * (int(block.max()) + 1) + block
        t_curv = _curvature_t(A, x, coef, sw, column, clusters)
    return _JointFit(coef, row_ids, degree, per_row, lattice, conic, k2, t_curv, loss)


def _selected_fit(cells: np.ndarray, k: np.ndarray, degree: int,
                  config: FollowConfig) -> _JointFit:
    """:func:`_joint_fit` of ``degree`` whose highest shared term (the rows' curvature, or
    its change along them) is dropped while its cluster-robust |t| is below
    ``min_curvature_t`` (not distinguishable from the plants' scatter: extrapolated to the
    robot it would turn the scatter into ψ, e errors).

    At degree 2 with ``concentric_arcs``, when the parabolas' curvature passes the test,
    the concentric circles are fitted too and the model of the two with the lower robust
    loss is kept (as many parameters each: the
    circles fit O rows and rows planted as offsets of one another, the parabolas rows
    shifted sideways, x = a_k + f(y))."""
    fit = _joint_fit(cells, k, degree, config)
    if degree == 2 and config.concentric_arcs and fit.t >= config.min_curvature_t:
        # the rows are curved: as circles? (straight rows skip the circles' CPU)
        circles = _joint_fit(cells, k, degree, config, start=fit)
        if circles.loss < fit.loss:
            fit = circles
    while fit.degree >= 2 and fit.t < config.min_curvature_t:
        fit = _joint_fit(cells, k, fit.degree - 1, config)
    return fit


def _row_intercept(fit: _JointFit, k: int) -> tuple[float, int]:
    """(intercept a_k or D_k of row ``k``, index of the first shared column)."""
    c = fit.coef
    if fit.lattice:
        if fit.k2:
            return float(c[0] + k * c[1] + k * k * c[2]), 3
        return float(c[0] + k * c[1]), 2
    return float(c[int(np.flatnonzero(fit.row_ids == k)[0])]), fit.row_ids.size


def _row_x(fit: _JointFit, k: int, y: np.ndarray) -> np.ndarray:
    """x (m) of row ``k``'s centre line at ``y`` (m from the reference point)."""
    if not fit.conic:
        return np.polyval(_row_polynomial(fit, k), y)
    d, i = _row_intercept(fit, k)
    c, a = float(fit.coef[i]), float(fit.coef[i + 1])
    q = d + c * y + a * y * y
    # the root of a·x² − x + q = 0 through the line x = q as a → 0 (stable for any a)
    return 2.0 * q / (1.0 + np.sqrt(np.maximum(1.0 - 4.0 * a * q, 0.0)))


def _row_geometry(fit: _JointFit, k: int) -> tuple[float, float, float]:
    """(x, dx/dy, signed curvature 1/m) of row ``k`` at y = 0 (the reference point)."""
    if not fit.conic:
        p = _row_polynomial(fit, k)
        d1 = float(np.polyval(np.polyder(p), 0.0)) if p.size > 1 else 0.0
        d2 = float(np.polyval(np.polyder(p, 2), 0.0)) if p.size > 2 else 0.0
        return float(np.polyval(p, 0.0)), d1, d2 / (1.0 + d1 * d1) ** 1.5
    d, i = _row_intercept(fit, k)
    c, a = float(fit.coef[i]), float(fit.coef[i + 1])
    x0 = float(_row_x(fit, k, np.zeros(1))[0])
    # implicit derivative of a(x² + y²) − x + c·y + d = 0; circle of radius
    # √(1 + c² − 4ad) / 2|a| (its centre toward +x when a > 0)
    slope = c / (1.0 - 2.0 * a * x0)
    return x0, slope, 2.0 * a / math.sqrt(max(1.0 + c * c - 4.0 * a * d, 1e-12))


def _row_polynomial(fit: _JointFit, k: int, y_span: tuple[float, float] = (0.0, 1.0)
                    ) -> np.ndarray:
    """x(y) polynomial (highest power first) of row ``k``: the model's own, or for the
    conic a degree-CONIC_POLY_DEGREE fit to it sampled over ``y_span`` (m)."""
    if fit.conic:
        y = np.linspace(y_span[0], y_span[1], CONIC_POLY_SAMPLES)
        return np.polyfit(y, _row_x(fit, k, y), CONIC_POLY_DEGREE)
    c = fit.coef
    if fit.lattice:
        terms, idx = [c[0] + k * c[1]], 2
    else:
        terms, idx = [c[int(np.flatnonzero(fit.row_ids == k)[0])]], fit.row_ids.size
    for p in range(1, fit.degree + 1):
        value = c[idx]
        idx += 1
        if p == 2 and fit.per_row:
            value = value + k * c[idx]
            idx += 1
        terms.append(value)
    return np.array(terms[::-1])


def _local_design(dy: np.ndarray, k: np.ndarray, per_row: bool,
                  row_ids: np.ndarray | None = None, degree: int = LOCAL_FIT_DEGREE
                  ) -> np.ndarray:
    """Columns of the local multi-row model around the goal: a_0, then the spacing Δ (a_k =
    a_0 + kΔ) or, with ``row_ids``, each other row's own intercept offset; the shared dy …
    dy^``degree``, and (``per_row``) k·dy, k·dy²."""
    if row_ids is None:
        cols = [np.ones_like(dy), k]
    else:
        cols = [np.ones_like(dy)] + [(k == r).astype(np.float64) for r in row_ids if r != 0]
    cols += [dy ** p for p in range(1, degree + 1)]
    if per_row:
        cols += [k * dy, k * dy * dy]
    return np.stack(cols, axis=1)


def _local_model_fit(fitted: np.ndarray, rows: np.ndarray, pool: np.ndarray,
                     row_ids: np.ndarray, width_m: float, config: FollowConfig,
                     degree: int = LOCAL_FIT_DEGREE) -> np.ndarray:
    """The followed row's u(v) (highest power first) from an IRLS (Tukey) fit of
    :func:`_local_design` to cells (N, 3) u, v, weight centred on the window (v = 0 at its
    centre) with row index ``rows``, then to ``pool`` re-assigned to the nearest row of the
    model ``local_reassign_iterations`` times."""
    per_row = row_ids.size >= 3
    own = None if config.local_equal_spacing else row_ids
    u, v = fitted[:, 0], fitted[:, 1]
    k = rows.astype(np.float64)
    w = fitted[:, 2] * np.exp(-0.5 * (v / width_m) ** 2)
    n_intercepts = 2 if own is None else 1 + int(np.count_nonzero(row_ids != 0))
    coef = np.zeros(n_intercepts + degree + (2 if per_row else 0))
    for it in range(config.local_reassign_iterations + 1):
        A = _local_design(v, k, per_row, own, degree)
        robust = np.ones_like(w)
        for _ in range(config.robust_iterations + 1):
            sw = np.sqrt(w * robust)
            if np.count_nonzero(sw) <= A.shape[1]:
                break
            Aw = A * sw[:, None]
            # normal equations (a few columns, centred v): an SVD of the N×p matrix costs
            # twice the CPU (threaded BLAS) for the same solution
            coef = np.linalg.lstsq(Aw.T @ Aw, Aw.T @ (u * sw), rcond=None)[0]
            r = (u - A @ coef) / config.robust_scale_m
            robust = np.where(np.abs(r) < 1.0, (1.0 - r * r) ** 2, 0.0)
        if it == config.local_reassign_iterations or pool.shape[0] <= A.shape[1]:
            break
        u, v = pool[:, 0], pool[:, 1]
        pred = np.stack([_local_design(v, np.full_like(v, kk), per_row, own, degree) @ coef
                         for kk in row_ids.astype(np.float64)], axis=1)
        nearest = np.argmin(np.abs(pred - u[:, None]), axis=1)
        inside = np.abs(pred[np.arange(v.size), nearest] - u) < config.band_half_width_m
        k = row_ids[nearest].astype(np.float64)
        w = pool[:, 2] * np.exp(-0.5 * (v / width_m) ** 2) * inside
    # the followed row (k = 0): u = a_0 + Σ c_p v^p, highest power first
    return np.concatenate([coef[n_intercepts:n_intercepts + degree][::-1], coef[:1]])


def _local_joint_fit(fitted: np.ndarray, rows: np.ndarray, cells: np.ndarray,
                     y_centre_m: float, width_m: float, y_ref_m: float,
                     config: FollowConfig, degree: int = LOCAL_FIT_DEGREE) -> np.ndarray:
    """The followed row's x(y − y_ref) (highest power first) near ``y_centre_m`` from every
    visible row: equally spaced rows whose slope and curvature may change linearly across
    them (k·dy, k·dy²), IRLS (Tukey) with Gaussian weights of σ ``width_m``.

    ``fitted`` (N, 3) x, y, weight with row index ``rows`` (N,) start the fit; every crop
    cell of ``cells`` (M, 3) within the window is then re-assigned to the nearest row of
    the local model (within ``band_half_width_m``), so the window's own shape, not the far
    part's, decides which plants belong to which row. With ``local_fit_along_row`` the fit
    is then repeated in a frame turned to the followed row's tangent at the window centre:
    rows are equally spaced along the row's normal, not along the vehicle's x axis (on
    concentric arcs seen at an angle the x-axis intercepts are not a lattice).
    """
    row_ids = np.unique(rows)
    near = np.abs(cells[:, 1] - y_centre_m) < LOCAL_WINDOW_SIGMAS * width_m
    pool = cells[near]

    def centred(c: np.ndarray, x0: float, angle: float) -> np.ndarray:
        # (u, v, w): u across the row (+ right), v along its tangent, about (x0, y_centre)
        dx, dy = c[:, 0] - x0, c[:, 1] - y_centre_m
        ca, sa = math.cos(angle), math.sin(angle)
        return np.column_stack([dx * ca - dy * sa, dx * sa + dy * ca, c[:, 2]])

    row = _local_model_fit(centred(fitted, 0.0, 0.0), rows, centred(pool, 0.0, 0.0),
                           row_ids, width_m, config, degree)
    x0, angle = 0.0, 0.0
    if config.local_fit_along_row:
        x0, angle = float(row[-1]), math.atan(float(row[-2]))
        row = _local_model_fit(centred(fitted, x0, angle), rows, centred(pool, x0, angle),
                               row_ids, width_m, config, degree)
    # the followed row (k = 0) sampled over the window, back in the ground frame, as a
    # polynomial in y − y_ref (within µm over ±LOCAL_POLY_SIGMAS σ, where the goal lies)
    v = np.linspace(-LOCAL_POLY_SIGMAS * width_m, LOCAL_POLY_SIGMAS * width_m,
                    LOCAL_POLY_SAMPLES)
    u = np.polyval(row, v)
    ca, sa = math.cos(angle), math.sin(angle)
    x, y = x0 + u * ca + v * sa, y_centre_m - u * sa + v * ca
    return np.polyfit(y - y_ref_m, x, LOCAL_POLY_DEGREE)


def _circles_fit(x: np.ndarray, y: np.ndarray, k: np.ndarray, w: np.ndarray,
                 p: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Concentric circles (cx, cy, R_0, Δ), row k of radius R_0 − kΔ, fitted to cells by
    Gauss-Newton on the geometric (radial) residuals with Tukey weights of cut-off ``scale``
    from ``p`` → (parameters, final robust weights × ``w``)."""
    rob = np.ones_like(w)
    for _ in range(CIRCLE_ITERATIONS):
        dx, dy = x - p[0], y - p[1]
        rr = np.maximum(np.hypot(dx, dy), 1e-9)
        r = rr - (p[2] - k * p[3])
        u = r / scale
        rob = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
        sw = np.sqrt(w * rob)
        J = np.stack([-dx / rr, -dy / rr, -np.ones_like(x), k], axis=1) * sw[:, None]
        if np.count_nonzero(sw) <= J.shape[1]:
            break
        step = np.linalg.lstsq(J.T @ J, -(J.T @ (r * sw)), rcond=None)[0]
        p = p + step
        if not np.isfinite(p).all() or float(np.abs(step).max()) < 1e-4:
            break
    return p, w * rob


def _tukey_loss(r: np.ndarray, scale: float) -> float:
    u = r / scale
    return float(np.mean(np.where(np.abs(u) < 1.0, 1.0 - (1.0 - u * u) ** 3, 1.0)))


def _rival_loss(x: np.ndarray, y: np.ndarray, k: np.ndarray, config: FollowConfig) -> float:
    """Mean Tukey loss (IRLS) of the cells as sideways-shifted copies of one cubic, whose
    slope and curvature change linearly across the rows (RIVAL_DEGREE)."""
    v = y - RIVAL_CENTRE_M
    A = np.stack([np.ones_like(v), k] + [v ** q for q in range(1, RIVAL_DEGREE + 1)]
                 + [k * v, k * v * v], axis=1)
    rob = np.ones_like(x)
    r = x
    for _ in range(config.robust_iterations + 2):
        sw = np.sqrt(rob)
        Aw = A * sw[:, None]
        coef = np.linalg.lstsq(Aw.T @ Aw, Aw.T @ (x * sw), rcond=None)[0]
        r = x - A @ coef
        u = r / config.robust_scale_m
        rob = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
    return _tukey_loss(r, config.robust_scale_m)


def _ring_goal(p: np.ndarray, x_ref: float, y_ref: float, distance_m: float,
               near: tuple[float, float]) -> tuple[float, float] | None:
    """The point of the circle (p[0], p[1], radius p[2]) at ``distance_m`` from the reference
    point and ahead of it, the one nearer ``near``; None when they do not meet."""
    cx, cy, R = p[0] - x_ref, p[1] - y_ref, p[2]
    dd = math.hypot(cx, cy)
    if dd == 0 or not abs(R - distance_m) <= dd <= R + distance_m:
        return None
    a = (distance_m ** 2 - R * R + dd * dd) / (2 * dd)
    h = math.sqrt(max(distance_m ** 2 - a * a, 0.0))
    mx, my = a * cx / dd, a * cy / dd
    sols = [(mx + h * cy / dd, my - h * cx / dd), (mx - h * cy / dd, my + h * cx / dd)]
    sols = [(sx + x_ref, sy + y_ref) for sx, sy in sols if sy > 0]
    if not sols:
        return None
    gx, gy = min(sols, key=lambda q: math.hypot(q[0] - near[0], q[1] - near[1]))
    return float(gx), float(gy)


def _concentric_goal(row: FollowedRow, distance_m: float, x_ref_m: float,
                     local_goal: tuple[float, float]) -> tuple[float, float] | None:
    """Pure pursuit's goal on the followed row as one of concentric circles fitted to every
    crop cell of the fitted rows (history and view, a few metres: many more plants than the
    local window around the goal), or None where the circles do not fit the rows better
    than sideways-shifted cubics (``config.goal_circle_loss_ratio``), fail or move the
    goal by more than CIRCLE_MAX_GOAL_SHIFT_M from the local fit's.

    The circles start from the algebraic (Kåsa) fit of x² + y² + D x + E y + F_k = 0 with
    F_k quadratic in the row index k, then minimise the radial distances, row k of radius
    R_0 − kΔ, re-assigning every cell to its nearest ring within ``band_half_width_m``."""
    config = row.config
    fc = row.fitted_cells_m
    x, y, w = fc[:, 0], fc[:, 1], fc[:, 2]
    k = row.fitted_rows.astype(np.float64)
    A = np.stack([x, y, np.ones_like(x), k, k * k], axis=1)
    sw = np.sqrt(w)
    sol = np.linalg.lstsq(A * sw[:, None], -(x * x + y * y) * sw, rcond=None)[0]
    cx, cy = -0.5 * sol[0], -0.5 * sol[1]
    r2 = cx * cx + cy * cy - sol[2]
    if not (np.isfinite(r2) and r2 > CIRCLE_MIN_RADIUS_M ** 2):
        return None
    p = np.array([cx, cy, math.sqrt(r2), sol[3] / (2.0 * math.sqrt(r2))])
    ids = np.unique(row.fitted_rows).astype(np.float64)
    cells = row.all_cells_m
    scale = config.robust_scale_m
    for it in range(CIRCLE_REASSIGN + 1):
        p, _ = _circles_fit(x, y, k, w, p, scale)
        if not (np.isfinite(p).all() and p[2] - np.abs(ids).max() * abs(p[3])
                > CIRCLE_MIN_RADIUS_M):
            return None
        if it == CIRCLE_REASSIGN:
            break
        rr = np.hypot(cells[:, 0] - p[0], cells[:, 1] - p[1])
        d = np.abs(rr[:, None] - (p[2] - ids[None, :] * p[3]))
        j = np.argmin(d, axis=1)
        ok = d[np.arange(cells.shape[0]), j] < config.band_half_width_m
        if np.count_nonzero(ok) <= LOCAL_FIT_MIN_CELLS:
            return None
        x, y, w, k = cells[ok, 0], cells[ok, 1], cells[ok, 2], ids[j[ok]]
    r = np.hypot(x - p[0], y - p[1]) - (p[2] - k * p[3])
    if _tukey_loss(r, scale) >= config.goal_circle_loss_ratio * _rival_loss(
            x, y - row.y_ref_m, k, config):
        return None
    goal = _ring_goal(p, x_ref_m, row.y_ref_m, distance_m, local_goal)
    if goal is None or math.hypot(goal[0] - local_goal[0], goal[1] - local_goal[1]) \
            > CIRCLE_MAX_GOAL_SHIFT_M:
        return None
    return goal


def _grow_windows(rel: np.ndarray, y: np.ndarray, predicted: np.ndarray,
                  k_of_peak: np.ndarray, reach: float, config: FollowConfig,
                  max_degree: int):
    """The cells of the fitted rows over windows growing from ``reach`` (m ahead of the
    reference point) by ``window_growth_m`` to the farthest cell: each window's cells are
    the ones within ``band_half_width_m`` of the nearest row as ``predicted`` (M, rows) by
    the last window's fit of degree ≤ ``max_degree`` → (cells (N, 3), row index (N,),
    degree of the last window) or a failed :class:`FollowedRow`."""
    far = float(y.max())
    while True:
        in_window = y <= reach
        dist = np.abs(rel[:, 0:1] - predicted)
        nearest = np.argmin(dist, axis=1)
        inside = in_window & (dist[np.arange(rel.shape[0]), nearest] < config.band_half_width_m)
        sel, k = rel[inside], k_of_peak[nearest[inside]]
        on_row = k == 0
        if np.count_nonzero(on_row) < config.min_cells:
            return FollowedRow(False, "too few crop cells on the followed row")
        if float(sel[on_row, 1].min()) > config.headland_m:
            return FollowedRow(False, f"no crop within {config.headland_m:.2f} m ahead",
                               no_crop_ahead=True)
        span = float(np.ptp(sel[:, 1]))
        degree = min(max_degree, 1 + int(span // config.min_span_for_curve_m))
        if reach >= far:
            return sel, k, degree
        # the growing windows' cells are assigned by the full-degree fit: the curvature test
        # is calibrated on the whole window (tested at every window, a 1.5 m window's O row
        # failed it and its line took the next window's cells off the arc: 320x240 O frame
        # of tests/rows/test_follow.py, ψ error 3.1° → 12.9°)
        fit = _joint_fit(sel, k, degree, config, with_t=False)
        predicted = np.stack([_row_x(fit, int(kk), y) for kk in k_of_peak], axis=1)
        reach += config.window_growth_m


def _window_loss(fit: _JointFit, rel: np.ndarray, config: FollowConfig) -> float:
    """Σ w·ρ of every cell (M, 3) x, y (from the reference point), weight of the window
    against the nearest of the fitted rows (Tukey's ρ at ``robust_scale_m``, 1 beyond it;
    w the fits' weight: height × the near weight): a cell the model's band left out counts
    as a full outlier, so a model cannot win by leaving the cells it misses out."""
    y = rel[:, 1]
    pred = np.stack([_row_x(fit, int(kk), y) for kk in fit.row_ids], axis=1)
    u = np.min(np.abs(rel[:, 0:1] - pred), axis=1) / config.robust_scale_m
    w = rel[:, 2] * np.exp(-np.maximum(y, 0.0) / config.near_weight_length_m)
    return float(np.sum(w * np.where(u < 1.0, 1.0 - (1.0 - u * u) ** 3, 1.0)))


def fit_followed_row(
    cells: np.ndarray,
    config: FollowConfig | None = None,
    *,
    x_ref_m: float = 0.0,
    y_ref_m: float = 0.0,
) -> FollowedRow:
    """ψ, e and curvature of the row the robot straddles, from :func:`crop_ground_cells`.

    The visible rows are fitted jointly: row k's centre line is x = a_k + b y + (c +
    c′k) y² + d y³ (y from the reference point): parallel rows share the slope at the
    robot, translated S rows share every term, concentric O rows differ in curvature
    ≈ linearly in k. Each row keeps its own intercept a_k, so no spacing is assumed.
    With ``concentric_arcs`` the rows may instead be concentric circles A(x² + y²) − x +
    c·y + D_k = 0 (exact for O rows and rows planted as offsets of one another), kept
    when their robust loss is the lower; ψ, e and the curvature then come from the
    circle itself, ``coeffs`` is its degree-4 polynomial over the fitted span.

    ``cells`` (M, 3) x, y, weight (m); the robot reference point is (``x_ref_m``,
    ``y_ref_m``) on the ground. Scene failures give ``ok=False`` with a reason.
    """
    config = config or FollowConfig()
    cells = np.asarray(cells, dtype=np.float64)
    if cells.ndim != 2 or cells.shape[1] != 3:
        raise InputError(f"cells must be (M, 3) x, y, weight, got {cells.shape}")
    cells = cells[np.isfinite(cells).all(axis=1) & (cells[:, 2] > 0)]
    if cells.shape[0] < config.min_cells:
        return FollowedRow(False, "too few elevated crop points on the ground ahead",
                           no_crop_ahead=True, y_ref_m=y_ref_m, all_cells_m=cells)
    rel = cells.copy()
    rel[:, 1] -= y_ref_m
    y = rel[:, 1]
    reach = config.initial_window_m
    first = y <= reach
    if np.count_nonzero(first) < config.min_cells:
        return FollowedRow(False, f"no crop within {reach:.2f} m ahead", no_crop_ahead=True,
                           y_ref_m=y_ref_m, all_cells_m=cells)
    if config.initial_window_from_view:
        reach += max(float(y.min()), 0.0)
        first = y <= reach
    slope, hist, centres = _heading_and_rows(cells[first], y_ref_m, config)
    xp = _row_peaks(hist, centres, config, x_ref_m)
    k0 = int(np.argmin(np.abs(xp - x_ref_m)))
    if xp.size >= 2:
        spacing = float(np.median(np.diff(xp)))
        k_all = np.round((xp - xp[k0]) / spacing).astype(int)
    else:
        k_all = np.zeros(1, dtype=int)
    near = np.abs(k_all) <= config.neighbour_rows
    xp, k_of_peak = xp[near], k_all[near]
    _, unique = np.unique(k_of_peak, return_index=True)
    xp, k_of_peak = xp[unique], k_of_peak[unique]
    predicted = xp[None, :] + slope * y[:, None]  # (M, rows)
    grown = _grow_windows(rel, y, predicted, k_of_peak, reach, config, config.fit_degree)
    if isinstance(grown, FollowedRow):
        return dataclasses.replace(grown, y_ref_m=y_ref_m, all_cells_m=cells)
    sel, k, degree = grown
    fit = _selected_fit(sel, k, degree, config)
    if fit.degree >= 2 and config.curve_against_lines:
        lines = _grow_windows(rel, y, predicted, k_of_peak, reach, config, 1)
        if not isinstance(lines, FollowedRow):
            line_fit = _selected_fit(*lines, config)
            if _window_loss(line_fit, rel, config) < _window_loss(fit, rel, config):
                sel, k, degree = lines
                fit = line_fit
    on_row = k == 0
    # the followed row as a polynomial in y − y_ref over the cells and the reference point
    span = (min(float(sel[:, 1].min()), 0.0), max(float(sel[:, 1].max()), 0.0))
    coeffs = _row_polynomial(fit, 0, span)
    x0, d1, curvature = _row_geometry(fit, 0)
    row_cells = sel[on_row].copy()
    row_cells[:, 1] += y_ref_m
    fitted = sel.copy()
    fitted[:, 1] += y_ref_m
    return FollowedRow(
        ok=True,
        psi_deg=float(rad_to_deg(math.atan(d1))),
        e_m=float(x_ref_m - x0),
        curvature_per_m=curvature,
        y_ref_m=y_ref_m,
        coeffs=coeffs,
        cells_m=row_cells,
        all_cells_m=cells,
        fitted_cells_m=fitted,
        fitted_rows=k,
        config=config,
        curved=fit.degree >= 2,
    )
