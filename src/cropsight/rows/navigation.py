"""002_ §3.4 navigation parameters and the controller's heading error ψ and offset e.

Fig. 8b: O is the column of highest density of elevated (white) points of the elevation
image, at the reference image row v_O; A and B are the left and right edge points of the
followed crop row on that image row; L_l and L_r are the tangents of the row's edge
contours through A and B; Eq. 5: α, β are their angles with the x-axis,
α = atan((y1 − y2)/(x1 − x2)), θ = α − β; Eq. 6: d = |d1| − |d2| with d1, d2 the
distances O→A and O→B. A line's angle is defined modulo 180°, so θ is wrapped into
(−90°, 90°]. d > 0 means the canopy reaches further left of O than right of it (002_:
"crops on the left" → turn left).

Through ``T_ground_camera`` the same points are placed on the plane at the crop's canopy
height, which gives d in metres, θ on the ground (bird's-eye, where parallel edges give
θ = 0 whatever the camera pitch), and the followed row's centre line x(y) in the ground
frame (x right, y forward). From it: ψ (deg) = robot heading relative to the row,
positive when the robot points left (counter-clockwise seen from above) of the row's
direction; e (m) = robot centre's lateral offset, positive when it is right of the row's
centre line. The robot straddles the followed row (002_'s experiments).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cropsight.camera.intrinsics import Intrinsics
from cropsight.rows.config import NavigationConfig
from cropsight.units import rad_to_deg
from cropsight.vision.lines import fit_line_tls

__all__ = [
    "NavigationEstimate",
    "run_bounds",
    "pixels_to_ground",
    "line_angle_deg",
    "wrap_line_angle_deg",
    "reference_column",
    "navigation_parameters",
]


@dataclasses.dataclass(frozen=True, eq=False)
class NavigationEstimate:
    """What §3.4 gives for one frame (pixels (u, v); ground metres (x, y)).

    ``centre_px`` (N, 2) the followed row's centre per image row; ``centre_ground_m`` (N, 2)
    the same on the ground; ``centre_coeffs`` x(y) polynomial (highest power first);
    ``tangent_left_px`` / ``tangent_right_px`` (2, 2) end points of L_l, L_r for overlays;
    ``no_crop_ahead``: the failure is a missing crop row near the robot (headland).
    """

    ok: bool
    reason: str = ""
    no_crop_ahead: bool = False
    O_px: tuple[float, float] = (math.nan, math.nan)
    A_px: tuple[float, float] = (math.nan, math.nan)
    B_px: tuple[float, float] = (math.nan, math.nan)
    alpha_deg: float = math.nan
    beta_deg: float = math.nan
    theta_deg: float = math.nan
    theta_image_deg: float = math.nan
    d_px: float = math.nan
    d_m: float = math.nan
    psi_deg: float = math.nan
    e_m: float = math.nan
    canopy_height_m: float = math.nan
    row_width_m: float = math.nan
    curvature_per_m: float = math.nan
    centre_px: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    centre_ground_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    centre_coeffs: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    tangent_left_px: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    tangent_right_px: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))


def run_bounds(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel of an (H, W) bool mask, the first and last column of its horizontal
    run of True pixels → (left, right) (H, W) int16 (int32 for W ≥ 32767) (meaningful where
    ``mask`` is True)."""
    h, w = mask.shape
    dtype = np.int16 if w < np.iinfo(np.int16).max else np.int32  # narrow ints: 2× faster
    idx = np.arange(w, dtype=dtype)
    left = np.maximum.accumulate(np.where(mask, dtype(-1), idx), axis=1) + 1
    right = np.minimum.accumulate(np.where(mask, dtype(w), idx)[:, ::-1], axis=1)[:, ::-1] - 1
    return left, right


def pixels_to_ground(
    uv: np.ndarray, intrinsics: Intrinsics, T_ground_camera: np.ndarray, z_m: float
) -> np.ndarray:
    """(N, 2) pixels → (N, 2) ground (x, y) m where their rays meet the plane z = ``z_m``.

    Rays that do not descend to the plane (at or above the horizon) give NaN.
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    rays = np.stack(
        [(uv[:, 0] - intrinsics.cx) / intrinsics.fx, (uv[:, 1] - intrinsics.cy) / intrinsics.fy,
         np.ones(uv.shape[0])], axis=1,
    )
    T = np.asarray(T_ground_camera, dtype=np.float64)
    dirs = rays @ T[:3, :3].T
    origin = T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (z_m - origin[2]) / dirs[:, 2]
    t = np.where(t > 0, t, np.nan)
    return origin[None, :2] + t[:, None] * dirs[:, :2]


def line_angle_deg(p1: np.ndarray, p2: np.ndarray) -> float:
    """Eq. 5: atan((y1 − y2)/(x1 − x2)) in degrees, in (−90°, 90°] (vertical = 90°)."""
    dx, dy = float(p1[0] - p2[0]), float(p1[1] - p2[1])
    if dx == 0.0:
        return 90.0
    return wrap_line_angle_deg(float(rad_to_deg(math.atan(dy / dx))))


def wrap_line_angle_deg(angle_deg: float) -> float:
    """Wrap an angle between lines into (−90°, 90°]."""
    a = (angle_deg + 90.0) % 180.0 - 90.0
    return 90.0 if a == -90.0 else a


def reference_column(elevated: np.ndarray, config: NavigationConfig) -> float | None:
    """O's column: the column-density peak of elevated pixels nearest the image centre
    among peaks of at least half the highest one; None with too few elevated pixels."""
    if int(np.count_nonzero(elevated)) < config.min_elevated_points:
        return None
    density = elevated.sum(axis=0).astype(np.float64)
    k = config.density_smoothing_px
    kernel = np.bartlett(2 * k + 1)[1:-1]  # triangular: a single column stays one peak
    smooth = np.convolve(density, kernel / kernel.sum(), mode="same")
    top = smooth.max()
    if top <= 0:
        return None
    inner = smooth[1:-1]
    peaks = np.flatnonzero((inner >= smooth[:-2]) & (inner >= smooth[2:]) & (inner >= 0.5 * top))
    peaks = peaks + 1
    if peaks.size == 0:
        peaks = np.array([int(np.argmax(smooth))])
    centre = (elevated.shape[1] - 1) / 2.0
    # nearest the centre; of two as near (one each side), the higher: argmin alone took the
    # left one, so a mirrored image could get the other row
    best = np.lexsort((-smooth[peaks], np.abs(peaks - centre)))[0]
    return float(peaks[best])


def _run_middle(a: int, b: int, width: int) -> int:
    """The middle column of the run a..b; a run of even length has two, and the one nearer
    the image centre is taken (``(a + b) // 2`` always took the left one: a mirrored image
    was followed on other pixels)."""
    twice = a + b
    if twice % 2 == 0:
        return twice // 2
    return (twice + 1) // 2 if twice < width - 1 else (twice - 1) // 2


def _track_run(crop: np.ndarray, v0: int, u0: int) -> np.ndarray:
    """Follow the run containing (v0, u0) up and down the image → (N, 3) rows (v, A, B)."""
    left, right = run_bounds(crop)
    out = []
    for step in (-1, 1):
        v, u = v0 if step == -1 else v0 + 1, u0
        while 0 <= v < crop.shape[0] and crop[v, u]:
            a, b = int(left[v, u]), int(right[v, u])
            out.append((v, a, b))
            u = _run_middle(a, b, crop.shape[1])
            v += step
    rows = np.array(sorted(out), dtype=np.float64).reshape(-1, 3)
    return rows


def _tangent(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """TLS tangent line through (N, 2) points → two points on it (its ends)."""
    _, _, direction = fit_line_tls(points)
    centre = points.mean(axis=0)
    half = 0.5 * float(np.ptp(points @ direction)) or 1.0
    return centre - half * direction, centre + half * direction


def navigation_parameters(
    confidence: np.ndarray,
    elevated: np.ndarray,
    height_m: np.ndarray,
    intrinsics: Intrinsics,
    T_ground_camera: np.ndarray,
    config: NavigationConfig | None = None,
) -> NavigationEstimate:
    """O, A, B, L_l, L_r, α, β, θ, d (Eq. 5–6) and ψ, e of the followed row.

    ``confidence`` (H, W) uint8 Eq. 4 image (crop where > 0); ``elevated`` (H, W) bool
    elevated pixels of the elevation image (its white points); ``height_m`` (H, W)
    float32 heights above ground (NaN = none), for the canopy plane.
    """
    config = config or NavigationConfig()
    h, w = confidence.shape
    crop = confidence > 0
    u_o = reference_column(elevated, config)
    if u_o is None:
        return NavigationEstimate(False, "too few elevated crop points for the reference point O",
                                  no_crop_ahead=True)
    v_o = int(round(config.reference_row_ratio * (h - 1)))
    u0 = int(u_o)
    if not crop[v_o, u0]:
        return NavigationEstimate(False, "the reference point O does not lie on the crop row",
                                  no_crop_ahead=True)
    rows = _track_run(crop, v_o, u0)
    inner = (rows[:, 1] > 0) & (rows[:, 2] < w - 1)
    rows = rows[inner]
    if rows.shape[0] < config.min_centre_points:
        return NavigationEstimate(
            False, "the followed row has no edge on both sides (all canopy or cut by the border)"
        )
    at_o = rows[rows[:, 0] == v_o]
    if at_o.shape[0] == 0:
        return NavigationEstimate(False, "the followed row reaches the image border at row v_O")
    a_u, b_u = float(at_o[0, 1]), float(at_o[0, 2])
    win = np.abs(rows[:, 0] - v_o) <= config.tangent_half_window_px
    left_pts = np.stack([rows[win, 1], rows[win, 0]], axis=1)
    right_pts = np.stack([rows[win, 2], rows[win, 0]], axis=1)
    if left_pts.shape[0] < 2:
        return NavigationEstimate(False, "too few edge points near A and B for the tangents")
    l1, l2 = _tangent(left_pts)
    r1, r2 = _tangent(right_pts)
    alpha_img, beta_img = line_angle_deg(l1, l2), line_angle_deg(r1, r2)
    theta_img = wrap_line_angle_deg(alpha_img - beta_img)

    heights = height_m[elevated & np.isfinite(height_m)]
    z_c = float(np.median(heights)) if heights.size else 0.0
    O_g, A_g, B_g = pixels_to_ground(np.array([[u_o, v_o], [a_u, v_o], [b_u, v_o]]),
                                     intrinsics, T_ground_camera, z_c)
    d_px = abs(a_u - u_o) - abs(b_u - u_o)
    d_m = float(np.linalg.norm(A_g - O_g) - np.linalg.norm(B_g - O_g))
    gl = pixels_to_ground(left_pts, intrinsics, T_ground_camera, z_c)
    gr = pixels_to_ground(right_pts, intrinsics, T_ground_camera, z_c)
    gl, gr = gl[np.isfinite(gl).all(axis=1)], gr[np.isfinite(gr).all(axis=1)]
    if gl.shape[0] >= 2 and gr.shape[0] >= 2:
        alpha_g, beta_g = line_angle_deg(*_tangent(gl)), line_angle_deg(*_tangent(gr))
    else:
        alpha_g = beta_g = math.nan
    if config.theta_plane == "ground":
        alpha, beta = alpha_g, beta_g
    else:
        alpha, beta = alpha_img, beta_img
    theta = wrap_line_angle_deg(alpha - beta) if math.isfinite(alpha - beta) else math.nan

    centre_px = np.stack([(rows[:, 1] + rows[:, 2]) / 2.0, rows[:, 0]], axis=1)
    centre_g = pixels_to_ground(centre_px, intrinsics, T_ground_camera, z_c)
    good = np.isfinite(centre_g).all(axis=1)
    centre_px, centre_g = centre_px[good], centre_g[good]
    if centre_g.shape[0] < config.min_centre_points:
        return NavigationEstimate(False, "too few centre-line points project onto the ground")
    deg = min(config.centre_fit_degree, max(1, centre_g.shape[0] // 4))
    coeffs = np.polyfit(centre_g[:, 1], centre_g[:, 0], deg)
    y_r, x_r = config.robot_offset_forward_m, config.robot_offset_right_m
    slope = float(np.polyval(np.polyder(coeffs), y_r))
    second = float(np.polyval(np.polyder(coeffs, 2), y_r)) if deg >= 2 else 0.0
    curvature = second / (1.0 + slope * slope) ** 1.5
    widths = pixels_to_ground(right_pts, intrinsics, T_ground_camera, z_c) - pixels_to_ground(
        left_pts, intrinsics, T_ground_camera, z_c)
    row_width = float(np.nanmedian(np.linalg.norm(widths, axis=1)))
    return NavigationEstimate(
        ok=True,
        O_px=(u_o, float(v_o)),
        A_px=(a_u, float(v_o)),
        B_px=(b_u, float(v_o)),
        alpha_deg=alpha,
        beta_deg=beta,
        theta_deg=theta,
        theta_image_deg=theta_img,
        d_px=float(d_px),
        d_m=d_m,
        psi_deg=float(rad_to_deg(math.atan(slope))),
        e_m=float(x_r - np.polyval(coeffs, y_r)),
        canopy_height_m=z_c,
        row_width_m=row_width,
        curvature_per_m=float(curvature),
        centre_px=centre_px,
        centre_ground_m=centre_g,
        centre_coeffs=coeffs,
        tangent_left_px=np.array([l1, l2]),
        tangent_right_px=np.array([r1, r2]),
    )
