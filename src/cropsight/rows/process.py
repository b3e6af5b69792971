"""One step of crop-row navigation: frame → RowsResult (002_ §3, with ψ, e and steering).

RGB-D frames use their depth; stereo frames use the ``disparity`` passed in (rectified
left, pixels) or compute it with SGBM. 002_ takes the right image as reference; cropsight
takes the rectified left image (its depth convention), which mirrors nothing else.
"""

from __future__ import annotations

import dataclasses
import math
import time

import cv2
import numpy as np

from cropsight.camera.frame import Frame
from cropsight.camera.intrinsics import Intrinsics
from cropsight.depth.disparity import disparity_to_depth, rig_disparity_geometry
from cropsight.depth.sgbm import match_stereo
from cropsight.errors import CalibrationError, InputError
from cropsight.rows.confidence import confidence_image
from cropsight.rows.config import RowsConfig
from cropsight.rows.edges import edge_contours
from cropsight.rows.elevation import elevation_image, heights_above_ground
from cropsight.rows.follow import (
    GroundCellHistory,
    crop_ground_cells,
    fit_followed_row,
    mount_rotation,
)
from cropsight.rows.ground import ground_transform
from cropsight.rows.instructions import instruction
from cropsight.rows.navigation import navigation_parameters
from cropsight.rows.result import RowsResult, draw_overlay
from cropsight.rows.steering import FittedCurveSteering, PurePursuit, steering_model
from cropsight.rows.tracking import RowTracker, TrackStatus
from cropsight.units import rad_to_deg

__all__ = ["RowsState", "process"]


@dataclasses.dataclass
class RowsState:
    """Per-run state the runner passes to every :func:`process` call."""

    tracker: RowTracker = dataclasses.field(default_factory=RowTracker)
    fitted_steering: FittedCurveSteering | None = None
    frames: int = 0
    #: the last good frame's row curvature (1/m, + bending right), fed forward while held
    curvature_per_m: float = 0.0
    #: the last goal point's distance ahead of the robot reference (m), steered to while held
    goal_ahead_m: float = math.nan
    #: crop cells of earlier frames, carried over by the frame poses (odometry)
    cell_history: GroundCellHistory = dataclasses.field(default_factory=GroundCellHistory)

    @classmethod
    def for_config(cls, config: RowsConfig) -> RowsState:
        """A fresh state whose tracker uses ``config.tracking``."""
        return cls(tracker=RowTracker(config.tracking),
                   cell_history=GroundCellHistory(config.follow))


def _colour_and_points(frame: Frame, disparity: np.ndarray | None, config: RowsConfig):
    """(rgb, camera-frame points (H, W, 3) float32, intrinsics) of a frame."""
    if frame.is_stereo:
        intr, baseline, doffs = rig_disparity_geometry(frame.camera)
        left = frame.left
        rgb = left if left.ndim == 3 else cv2.cvtColor(left, cv2.COLOR_GRAY2RGB)
        if disparity is None:
            disparity = match_stereo(frame.left, frame.right, config.stereo_preset,
                                     frame.camera).disparity
        elif not isinstance(disparity, np.ndarray) or disparity.shape != frame.shape:
            raise InputError(f"disparity must be an (H, W) = {frame.shape} float32 array, got "
                             f"{getattr(disparity, 'shape', type(disparity).__name__)}")
        depth = disparity_to_depth(disparity, intr.fx, baseline, doffs)
    else:
        if frame.color is None or frame.depth is None or not frame.is_registered:
            raise InputError("rows needs a colour image with registered depth, or a stereo pair")
        if disparity is not None:
            raise InputError("disparity is for stereo frames; this frame has depth")
        intr, rgb, depth = frame.camera, frame.color, frame.depth
    if not isinstance(intr, Intrinsics):
        raise InputError("frame camera must be an Intrinsics or a rectified StereoRig")
    points = intr.ray_grid() * depth[..., None]
    return rgb, points.astype(np.float32, copy=False), intr


def _failed(frame: Frame, state: RowsState, model, reason: str, no_crop: bool,
            started: float, extra: dict | None = None) -> RowsResult:
    track = state.tracker.update(None, None, no_crop=no_crop)
    if track.status == TrackStatus.END_OF_ROW:
        state.cell_history.reset()  # the next row's plants are not this row's: start afresh
    steering = math.nan
    if track.status == TrackStatus.HELD and isinstance(model, PurePursuit):
        goal_left = state.tracker.goal_left_m
        if model.config.goal_on_curve and math.isfinite(goal_left) and math.isfinite(
                state.goal_ahead_m):
            steering = float(rad_to_deg(model.steer_goal_rad(goal_left, state.goal_ahead_m)))
        else:
            steering = float(rad_to_deg(model.steer_rad(track.psi_deg, track.e_m,
                                                        curvature_per_m=state.curvature_per_m)))
    return RowsResult(
        t_s=frame.t_s, ok=False, reason=reason, psi_tracked_deg=track.psi_deg,
        e_tracked_m=track.e_m, steering_deg=steering, track_status=track.status.value,
        held_frames_count=track.held_frames, end_of_row=track.status == TrackStatus.END_OF_ROW,
        latency_s=time.perf_counter() - started, **(extra or {}),
    )


def _steering_deg(model, row, track, theta_deg: float, state: RowsState,
                  config: RowsConfig) -> float:
    """σ (deg, + left): pure pursuit to the goal point on this frame's fitted curve
    (``steering.goal_on_curve``), smoothed and gated on its own in the tracker (the
    (ψ, e) gate is not used: ψ, e are extrapolations behind the view and jump more than
    the goal); else the line form on the tracked (ψ, e)."""
    if isinstance(model, PurePursuit) and config.steering.goal_on_curve:
        x_ref = config.navigation.robot_offset_right_m
        gx, gy = row.goal_point_m(config.steering.lookahead_m, x_ref,
                                  config.steering.goal_local_width_m)
        if math.isfinite(gx):
            left = state.tracker.update_goal(x_ref - gx)
            state.goal_ahead_m = gy - row.y_ref_m
            return float(rad_to_deg(model.steer_goal_rad(left, state.goal_ahead_m)))
    if not math.isfinite(track.e_m):
        return math.nan
    if isinstance(model, PurePursuit):
        return float(rad_to_deg(model.steer_rad(track.psi_deg, track.e_m, theta_deg,
                                                curvature_per_m=state.curvature_per_m)))
    return float(rad_to_deg(model.steer_rad(track.psi_deg, track.e_m, theta_deg)))


def process(
    frame: Frame,
    state: RowsState | None = None,
    config: RowsConfig | None = None,
    *,
    disparity: np.ndarray | None = None,
    overlays: bool = False,
) -> RowsResult:
    """Run the rows step on one frame.

    Args:
        frame: RGB-D (registered colour + depth) or rectified stereo :class:`Frame`; an
            IMU ``attitude`` is used when the soil plane cannot be fitted.
        state: per-run :class:`RowsState` (tracking); a fresh one when None.
        config: :class:`RowsConfig`; defaults when None.
        disparity: (H, W) float32 rectified-left disparity, pixels, for stereo frames;
            computed with SGBM when None.
        overlays: also return the debug images (elevation, edges, confidence, overlay).

    Degenerate scenes (no vegetation, all vegetation, headland, no ground) give
    ``ok=False`` with a reason; only bad input raises (:class:`InputError`).
    """
    started = time.perf_counter()
    config = config or RowsConfig()
    if not isinstance(config, RowsConfig):
        raise InputError(f"config must be a RowsConfig, got {type(config).__name__}")
    if not isinstance(frame, Frame):
        raise InputError(f"frame must be a cropsight Frame, got {type(frame).__name__}")
    state = state if state is not None else RowsState.for_config(config)
    state.frames += 1
    model = steering_model(config.steering, state.fitted_steering)
    rgb, points, intr = _colour_and_points(frame, disparity, config)
    edges = edge_contours(rgb, config.edges)
    veg = {"vegetation_ratio": edges.vegetation_ratio}
    if (edges.exg_contrast < config.edges.min_exg_contrast
            or edges.vegetation_exg < config.edges.min_vegetation_exg
            or edges.vegetation_ratio < config.edges.min_vegetation_ratio):
        return _failed(frame, state, model, "no vegetation in view", True, started, veg)
    if edges.vegetation_ratio > config.edges.max_vegetation_ratio:
        reason = "all vegetation: no furrow in view"
        return _failed(frame, state, model, reason, False, started, veg)
    valid = np.isfinite(points[..., 2])  # finite rays: x, y are NaN exactly where z is
    try:
        T, source = ground_transform(points, ~edges.vegetation & valid, frame.attitude,
                                     config.ground)
    except CalibrationError as exc:
        return _failed(frame, state, model, f"no ground: {exc}", False, started, veg)
    height = heights_above_ground(points, T)
    elev = elevation_image(height, config.elevation)
    conf = confidence_image(edges.region, elev.grey, config.navigation.confidence_weight)
    nav = navigation_parameters(conf, elev.grey > 0, height, intr, T, config.navigation)
    cells = crop_ground_cells(points, edges.vegetation, T, config.follow)
    if frame.pose is not None and config.follow.history_frames > 0:
        mount = None
        if config.follow.history_ground_heading:  # the fitted ground's heading on the vehicle
            mount = mount_rotation(config.ground.camera_pitch_deg,
                                   config.follow.camera_yaw_on_vehicle_deg)
        cells = state.cell_history.merge(cells, frame.pose, config.navigation.robot_offset_right_m,
                                         config.navigation.robot_offset_forward_m,
                                         camera_height_m=float(T[2, 3]), T_ground_camera=T,
                                         R_vehicle_camera=mount)
    row = fit_followed_row(cells, config.follow, x_ref_m=config.navigation.robot_offset_right_m,
                           y_ref_m=config.navigation.robot_offset_forward_m)
    debug = {}
    if overlays:
        debug = {"elevation": elev.grey, "elevation_raw": elev.raw, "edges": edges.contour_image,
                 "edge_region": edges.region, "confidence": conf,
                 "overlay": draw_overlay(rgb, edges.contours, nav)}
    extra = {**veg, "ground_source": source, "overlays": debug}
    if not row.ok:
        reason = (f"headland or no crop row ahead: {row.reason}" if row.no_crop_ahead
                  else row.reason)
        return _failed(frame, state, model, reason, row.no_crop_ahead, started, extra)
    track = state.tracker.update(row.psi_deg, row.e_m)
    if math.isfinite(row.curvature_per_m):
        state.curvature_per_m = row.curvature_per_m
    steer = _steering_deg(model, row, track, nav.theta_deg, state, config)
    paper = {}
    if nav.ok:
        d_m = nav.d_m if math.isfinite(nav.d_m) else 0.0
        paper = dict(
            instruction=instruction(nav.theta_deg, d_m, config.instructions).value,
            theta_deg=nav.theta_deg, theta_image_deg=nav.theta_image_deg,
            alpha_deg=nav.alpha_deg, beta_deg=nav.beta_deg, d_m=nav.d_m, d_px=nav.d_px,
            reference_px=nav.O_px, edge_a_px=nav.A_px, edge_b_px=nav.B_px,
            canopy_height_m=nav.canopy_height_m, row_width_m=nav.row_width_m,
        )
    return RowsResult(
        t_s=frame.t_s, ok=True, reason="" if nav.ok else f"002_ θ, d unavailable: {nav.reason}",
        psi_deg=row.psi_deg, e_m=row.e_m,
        psi_tracked_deg=track.psi_deg, e_tracked_m=track.e_m, steering_deg=steer,
        track_status=track.status.value, held_frames_count=track.held_frames,
        curvature_per_m=row.curvature_per_m, latency_s=time.perf_counter() - started,
        **paper, **extra,
    )
