"""Errors of one application result against the exact truth of a synthetic frame.

Each scorer takes a result record (the dict of ``results.jsonl``, i.e. the result's
``to_dict()``) and the frame's truth (``CropsightFolderSource.truth(i)`` or
:class:`cropsight.synth.export.SynthFrame` ``.truth``) and returns a dict of errors whose
keys carry their units; a quantity that cannot be scored (the app failed, no truth
visible) is NaN. ``cropsight demo`` and ``cropsight bench`` use the same scorers.

Conventions converted here (and only here):

- rows: the truth's ``navigation_angle_deg`` is positive when the robot turns toward +x
  (right); the app's ψ is positive when the robot points left of the row, so
  ψ_true = −navigation_angle_deg. e and ``lateral_offset_m`` share one sign (robot right of
  the row is positive).
- harvest: the truth is in the scene frame of frame 0 (``docs/formats.md``); the app
  answers in its ground frame below the moving camera (level, y along the optical axis's
  heading, origin such that the camera sits at the mount's position). The scorer puts
  the truth in that frame at the frame's true camera pose (``T_ground_camera`` of the
  truth, i.e. T_scene_camera; :func:`harvest_ground_pose`): the route angle (to the
  direction of travel, deg) and lateral offset (m at ``route.reference_y_m``) are scored
  there, and the crop height against the GT mean canopy top of the 10 cm truth cells in
  the header ROI at that pose (000_ §4: heights at points of the ROI; issue #5's target).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from cropsight.errors import InputError

__all__ = ["harvest_errors", "harvest_ground_pose", "harvest_true_route", "harvest_cell_truth",
           "harvest_grid_errors", "rows_errors", "weeding_errors", "greenhouse_errors",
           "line_angle_deg", "match_points", "CROP_CLASSES_HARVEST", "WEEDING_GATE_RADII",
           "GREENHOUSE_GATE_M", "GREENHOUSE_VIEW_MARGIN_M",
           "SCORERS"]

#: HarvestClass values that hold standing or lodged crop (upright, inclined, lodged)
CROP_CLASSES_HARVEST = (2, 3, 4)
#: HarvestClass (0 none, 1 harvested, 2 upright, 3 inclined, 4 lodged, 5 far field) →
#: LodgingState (0 none, 1 upright, 2 inclined, 3 lodged)
HARVEST_CLASS_TO_STATE = np.array([0, 0, 1, 2, 3, 0], np.uint8)
#: lodging state names, in LodgingState order from 1
HARVEST_STATES = ("upright", "inclined", "lodged")
#: weeding: a detected stem matches a true crop stem within this many canopy radii
WEEDING_GATE_RADII = 0.5
#: greenhouse: a plant top matches a pot's top within this distance on the bench (m)
GREENHOUSE_GATE_M = 0.08
#: greenhouse: a pot is scored when its top lies this far inside the image (m on the plant;
#: half a 4-inch pot's radius: most of its plant, and so its top, is in view)
GREENHOUSE_VIEW_MARGIN_M = 0.025
_M_TO_MM = 1000.0


def line_angle_deg(points_px: np.ndarray) -> float:
    """Direction (deg, in [0, 180)) of the principal axis of (N, 2) image points."""
    pts = np.asarray(points_px, np.float64).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 2:
        return math.nan
    centred = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    du, dv = vt[0]
    return float(np.degrees(np.arctan2(dv, du)) % 180.0)


def match_points(pred: np.ndarray, truth: np.ndarray, gate: np.ndarray | float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Optimal one-to-one matching of (P, 2) ``pred`` to (T, 2) ``truth`` points.

    ``gate`` (T,) or scalar: the largest distance a match may have (same unit as the
    points). Returns (pred index, truth index, distance) of the accepted matches.
    """
    p = np.asarray(pred, np.float64).reshape(-1, 2)
    t = np.asarray(truth, np.float64).reshape(-1, 2)
    if not len(p) or not len(t):
        empty = np.zeros(0, np.intp)
        return empty, empty, np.zeros(0)
    dist = np.hypot(p[:, None, 0] - t[None, :, 0], p[:, None, 1] - t[None, :, 1])
    gates = np.broadcast_to(np.asarray(gate, np.float64), (len(t),))
    cost = np.where(dist <= gates[None, :], dist, 1e9)
    rows, cols = linear_sum_assignment(cost)
    keep = cost[rows, cols] < 1e9
    return rows[keep], cols[keep], dist[rows[keep], cols[keep]]


def _get(record: dict[str, Any], *keys: str) -> Any:
    value: Any = record
    for key in keys:
        if not isinstance(value, dict):
            return None
        value = value.get(key)
    return value


def _finite(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else math.nan


def _as_T(T: Any, what: str) -> np.ndarray:
    from cropsight.camera.frame import check_transform

    return check_transform(np.asarray(T, np.float64), what)


def harvest_ground_pose(T_scene_camera: np.ndarray,
                        camera_xyz_m: tuple[float, float, float]) -> np.ndarray:
    """``T_scene_ground`` (4×4): the harvest app's ground frame at a true camera pose.

    ``T_scene_camera`` (4×4) is the camera's true pose in the scene frame; the ground frame
    is what the app builds with a perfect IMU (``harvest.height.ground_transform``): level,
    its y the heading of the optical axis, the camera at ``camera_xyz_m`` (the mount's
    x, y, height, m). Its rotation is a pure turn about z.
    """
    from cropsight.camera.attitude import T_ground_camera_from_attitude, level_attitude

    T = _as_T(T_scene_camera, "T_scene_camera")
    T_gc = T_ground_camera_from_attitude(level_attitude(T[:3, :3]),
                                         np.asarray(camera_xyz_m, np.float64))
    return T @ np.linalg.inv(T_gc)


def harvest_true_route(truth: dict[str, Any], T_scene_ground: np.ndarray,
                       reference_xy_m: tuple[float, float]) -> tuple[float, float]:
    """The true cut edge in the ground frame: (angle to +y toward +x (deg, in (−90, 90]),
    lateral offset (m) of the edge at ground y = ``reference_xy_m[1]``, from x =
    ``reference_xy_m[0]``) — the app's ``route.ground_angle_deg`` / ``ground_offset_m``."""
    T = _as_T(T_scene_ground, "T_scene_ground")
    a = math.radians(float(truth["route_angle_deg"]))
    R_gs = T[:3, :3].T
    dx, dy, _ = R_gs @ np.array([math.sin(a), math.cos(a), 0.0])
    px, py, _ = R_gs @ (np.array([float(truth["route_offset_m"]), 0.0, 0.0]) - T[:3, 3])
    angle = math.degrees(math.atan2(dx, dy))
    angle = (angle + 90.0) % 180.0 - 90.0  # an undirected line
    if angle == -90.0:
        angle = 90.0
    x_ref, y_ref = reference_xy_m
    slope = math.tan(math.radians(angle))
    return angle, px + slope * (y_ref - py) - x_ref


def _truth_grid(truth: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    h = np.asarray(truth["canopy_height_m"], np.float64)
    cls = np.asarray(truth["classes"], np.int64)
    if h.ndim != 2 or h.shape != cls.shape:
        raise InputError(f"truth canopy_height_m {h.shape} and classes {cls.shape} must be "
                         "equal 2-D grids")
    return h, cls


def harvest_cell_truth(truth: dict[str, Any], T_scene_ground: np.ndarray,
                       origin_xy_m: tuple[float, float], cell_m: float,
                       shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """GT on the app's ground grid (cell (r, c) spans origin + [c, c+1)·cell in x, rows in y):
    (mean canopy-top height above the ground (ny, nx) m, LodgingState (ny, nx) uint8).

    Each ground cell is placed in the scene frame by ``T_scene_ground``; its GT height is
    the bilinear value of the truth's 10 cm cell means at its centre (for cells of the
    truth's size shifted in x and y that is their area-weighted mean), its state the state
    of the truth cell under its centre; NaN / 0 outside the truth grid.
    """
    h, cls = _truth_grid(truth)
    T = _as_T(T_scene_ground, "T_scene_ground")
    if not cell_m > 0:
        raise InputError(f"cell_m must be positive, got {cell_m}")
    ny, nx = shape
    cx = origin_xy_m[0] + (np.arange(nx) + 0.5) * cell_m
    cy = origin_xy_m[1] + (np.arange(ny) + 0.5) * cell_m
    X, Y = np.meshgrid(cx, cy)
    xs = T[0, 0] * X + T[0, 1] * Y + T[0, 3]
    ys = T[1, 0] * X + T[1, 1] * Y + T[1, 3]
    step = float(truth["grid_cell_m"])
    u = (xs - float(truth["grid_x0_m"])) / step
    v = (ys - float(truth["grid_y0_m"])) / step
    my, mx = h.shape
    inside = (u >= 0) & (u <= mx - 1) & (v >= 0) & (v <= my - 1)
    u0 = np.clip(np.floor(u), 0, max(mx - 2, 0)).astype(np.intp)
    v0 = np.clip(np.floor(v), 0, max(my - 2, 0)).astype(np.intp)
    u1, v1 = np.minimum(u0 + 1, mx - 1), np.minimum(v0 + 1, my - 1)
    fu, fv = np.clip(u - u0, 0, 1), np.clip(v - v0, 0, 1)
    height = ((h[v0, u0] * (1 - fu) + h[v0, u1] * fu) * (1 - fv)
              + (h[v1, u0] * (1 - fu) + h[v1, u1] * fu) * fv)
    height = np.where(inside, height, np.nan)
    ui = np.clip(np.rint(u), 0, mx - 1).astype(np.intp)
    vi = np.clip(np.rint(v), 0, my - 1).astype(np.intp)
    classes = np.clip(cls[vi, ui], 0, len(HARVEST_CLASS_TO_STATE) - 1)
    states = np.where(inside, HARVEST_CLASS_TO_STATE[classes], 0).astype(np.uint8)
    return height, states


def harvest_grid_errors(grid: Any, states: np.ndarray | None, truth: dict[str, Any],
                        T_scene_ground: np.ndarray) -> dict[str, float]:
    """Per-cell errors of a harvest height grid (``CropHeightGrid``: ``origin_xy_m``,
    ``cell_m``, ``mean_m`` (ny, nx) m, ``valid`` (ny, nx)) and its per-cell lodging
    ``states`` (ny, nx) LodgingState (or None) against the GT at the frame's pose.

    Scored cells: those with a height whose GT state is a crop state (000_/001_ sample the
    standing or lodged crop). ``cell_height_error_m`` = mean |h − h_GT| (issue #5's target,
    ``benchmarks/bench_harvest.py``'s figure), ``cell_height_bias_m`` mean (h − h_GT),
    ``cell_height_relative_error_ratio`` mean |h − h_GT| / h_GT (001_), and per state
    ``<state>_share_error_ratio`` = |estimated share − GT share| over the scored cells.
    """
    out = {"cell_height_error_m": math.nan, "cell_height_bias_m": math.nan,
           "cell_height_relative_error_ratio": math.nan, "cells_scored_count": 0}
    for name in HARVEST_STATES:
        out[f"{name}_share_error_ratio"] = math.nan
    if grid is None:
        return out
    mean = np.asarray(grid.mean_m, np.float64)
    gt_h, gt_s = harvest_cell_truth(truth, T_scene_ground, grid.origin_xy_m, grid.cell_m,
                                    mean.shape)
    cells = np.asarray(grid.valid, bool) & (gt_s > 0) & np.isfinite(gt_h)
    out["cells_scored_count"] = int(cells.sum())
    if not cells.any():
        return out
    err = mean[cells] - gt_h[cells]
    out["cell_height_error_m"] = float(np.mean(np.abs(err)))
    out["cell_height_bias_m"] = float(np.mean(err))
    positive = gt_h[cells] > 0
    if positive.any():
        out["cell_height_relative_error_ratio"] = float(
            np.mean(np.abs(err[positive]) / gt_h[cells][positive]))
    if states is not None:
        est_s = np.asarray(states)[cells]
        for i, name in enumerate(HARVEST_STATES, start=1):
            out[f"{name}_share_error_ratio"] = float(abs(np.mean(est_s == i)
                                                         - np.mean(gt_s[cells] == i)))
    return out


def harvest_errors(record: dict[str, Any], truth: dict[str, Any],
                   T_scene_camera: np.ndarray | None = None, *, config: Any = None,
                   grid: Any = None, states: np.ndarray | None = None) -> dict[str, float]:
    """Errors of one harvest record in the ground frame at the frame's true pose.

    ``T_scene_camera`` (4×4): the camera's true pose in the truth's scene frame (default:
    the truth's ``T_ground_camera``, as a recording folder's truth JSON holds it);
    ``config`` the :class:`~cropsight.harvest.HarvestConfig` the record was made with (mount,
    route reference, ROI; default ``HarvestConfig()``). Returns ``route_angle_error_deg``,
    ``route_offset_error_m``, ``crop_height_error_m`` = |``height.crop_height_m`` − the GT
    mean canopy top of the truth's crop cells in the header ROI at this pose| (ROI: ground
    y in ``height.look_ahead_m``, x from ``edge_margin_m`` to ``header_width_m`` off the
    true cut edge) and ``true_crop_height_m``; and :func:`harvest_grid_errors`'s per-cell
    errors of the app's ``grid`` (and ``states``), NaN when there is none.
    """
    if config is None:
        from cropsight.harvest.config import HarvestConfig

        config = HarvestConfig()
    if T_scene_camera is None:
        if "T_ground_camera" not in truth:
            raise InputError("harvest_errors needs the frame's true camera pose: pass "
                             "T_scene_camera or a truth with T_ground_camera")
        T_scene_camera = truth["T_ground_camera"]
    m = config.mount
    T_sg = harvest_ground_pose(T_scene_camera, (m.camera_x_m, m.camera_y_m, m.camera_height_m))
    ref = (config.route.reference_x_m, config.route.reference_y_m)
    true_angle, true_offset = harvest_true_route(truth, T_sg, ref)
    out: dict[str, float] = {"route_angle_error_deg": math.nan,
                             "route_offset_error_m": math.nan,
                             "crop_height_error_m": math.nan}
    angle = _finite(_get(record, "route", "ground_angle_deg"))
    offset = _finite(_get(record, "route", "ground_offset_m"))
    if _get(record, "route", "ok") and math.isfinite(angle):
        d = abs(angle - true_angle) % 180.0
        out["route_angle_error_deg"] = float(min(d, 180.0 - d))
        out["route_offset_error_m"] = float(abs(offset - true_offset))
    est = _finite(_get(record, "height", "crop_height_m"))
    if math.isfinite(est):
        h, cls = _truth_grid(truth)
        step = float(truth["grid_cell_m"])
        my, mx = h.shape
        xs = float(truth["grid_x0_m"]) + step * np.arange(mx)
        ys = float(truth["grid_y0_m"]) + step * np.arange(my)
        Xs, Ys = np.meshgrid(xs, ys)
        T_gs = np.linalg.inv(T_sg)
        xg = T_gs[0, 0] * Xs + T_gs[0, 1] * Ys + T_gs[0, 3]
        yg = T_gs[1, 0] * Xs + T_gs[1, 1] * Ys + T_gs[1, 3]
        hc = config.height
        across = np.abs(xg - (ref[0] + true_offset
                              + math.tan(math.radians(true_angle)) * (yg - ref[1])))
        roi = ((yg >= hc.look_ahead_m[0]) & (yg <= hc.look_ahead_m[1])
               & (across >= hc.edge_margin_m) & (across <= hc.header_width_m))
        cells = roi & np.isin(cls, CROP_CLASSES_HARVEST) & np.isfinite(h)
        if cells.any():
            out["true_crop_height_m"] = float(h[cells].mean())
            out["crop_height_error_m"] = abs(est - out["true_crop_height_m"])
    out.update(harvest_grid_errors(grid, states, truth, T_sg))  # NaN without a grid
    return out


def rows_errors(record: dict[str, Any], truth: dict[str, Any]) -> dict[str, float]:
    """ψ error (deg) and e error (m) of one rows record (signs: module docstring)."""
    psi = _finite(record.get("psi_deg"))
    e = _finite(record.get("e_m"))
    return {"psi_error_deg": abs(psi + float(truth["navigation_angle_deg"])),
            "e_error_m": abs(e - float(truth["lateral_offset_m"]))}


def weeding_errors(record: dict[str, Any], truth: dict[str, Any], fx_px: float
                   ) -> dict[str, float]:
    """Stem error (mm), extraction recall, crop recall and false detection rate of one
    weeding record (003_ §4.3).

    Detected plants (those not classified as weeds) are matched one-to-one to the true
    crop stems visible in the image within ``WEEDING_GATE_RADII`` canopy radii; the stem
    error is the image distance scaled to the ground by the fitted camera height
    (``camera_height_m / fx``). ``crop_recall_ratio`` = matched / true crops (003_'s
    true-positive rate after classification); ``extraction_recall_ratio`` the same with
    every extracted plant, whatever its class (003_ Table 2, before classification).
    FDR = unmatched detections / detections, only when the plants were classified (without
    a classifier every weed is a detection: FDR is NaN).
    """
    stems = np.array([[np.nan, np.nan] if s[0] is None else s for s in truth["stem_pixels"]],
                     np.float64).reshape(-1, 2)
    radii_m = np.asarray(truth["plant_radii_m"], np.float64)[: len(stems)]
    seen = np.all(np.isfinite(stems), axis=1)
    out = {"stem_error_mm": math.nan, "crop_recall_ratio": math.nan,
           "false_detection_ratio": math.nan, "extraction_recall_ratio": math.nan,
           "crops_count": int(seen.sum()), "detected_count": 0}
    plants = [p for p in record.get("plants") or [] if p.get("is_crop") is not False]
    cam_h = _finite(record.get("camera_height_m"))
    out["detected_count"] = len(plants)
    if not seen.any() or not math.isfinite(cam_h):
        return out
    if fx_px <= 0:
        raise InputError(f"fx_px must be positive, got {fx_px}")
    m_per_px = cam_h / fx_px
    pred = np.array([[p["stem_u_px"], p["stem_v_px"]] for p in plants], np.float64)
    gate = WEEDING_GATE_RADII * radii_m[seen] / m_per_px
    _, _, dist = match_points(pred, stems[seen], gate)
    out["crop_recall_ratio"] = len(dist) / int(seen.sum())
    every = np.array([[p["stem_u_px"], p["stem_v_px"]] for p in record.get("plants") or []],
                     np.float64)
    out["extraction_recall_ratio"] = len(match_points(every, stems[seen], gate)[2]) / int(
        seen.sum())
    classified = any(p.get("is_crop") is not None for p in record.get("plants") or [])
    if classified:
        out["false_detection_ratio"] = (len(plants) - len(dist)) / len(plants) if plants else 0.0
    if len(dist):
        out["stem_error_mm"] = float(dist.mean() * m_per_px * _M_TO_MM)
    return out


def greenhouse_errors(record: dict[str, Any], truth: dict[str, Any], camera: Any,
                      T_ground_camera: np.ndarray) -> tuple[dict[str, float], np.ndarray,
                                                             np.ndarray]:
    """Pot height error (m) of one greenhouse record: each scored pot's top (truth, projected
    with ``T_ground_camera`` 4×4 and the Intrinsics ``camera``) matched one-to-one to a plant
    top within :data:`GREENHOUSE_GATE_M`.

    Scored pots: pots standing alone, and one per group of touching pots (its tallest: a
    canopy grown together is one plant cluster whose top is the group's, 004_ §1.2), each
    only when its top lies :data:`GREENHOUSE_VIEW_MARGIN_M` inside the image (a plant cut by
    the image border has no visible top). Returns (errors, estimated heights (M,), true
    heights above the rim (M,)) of the M matched pots (for MAE / RMSE / R² over a set).
    """
    pots = truth.get("pots") or []
    est = np.zeros(0)
    true = np.zeros(0)
    out = {"pot_height_error_m": math.nan, "pots_matched_ratio": math.nan,
           "pots_scored_count": 0.0}
    plants = record.get("plants") or []
    tallest: dict[int, dict[str, Any]] = {}
    for p in pots:
        g = int(p.get("group", 0))
        if g and (g not in tallest or p["top_z_m"] > tallest[g]["top_z_m"]):
            tallest[g] = p
    targets = [p for p in pots if not int(p.get("group", 0))] + list(tallest.values())
    if not targets:
        return out, est, true
    top = np.array([[p["x_m"], p["y_m"], p["top_z_m"], 1.0] for p in targets], np.float64)
    cam = (np.linalg.inv(np.asarray(T_ground_camera, np.float64)) @ top.T).T[:, :3]
    uv = camera.project(cam)
    px_per_m = camera.fx / np.maximum(cam[:, 2], 1e-6)
    gate = GREENHOUSE_GATE_M * px_per_m
    margin = GREENHOUSE_VIEW_MARGIN_M * px_per_m
    with np.errstate(invalid="ignore"):
        seen = ((uv[:, 0] >= margin) & (uv[:, 0] <= camera.width - 1 - margin)
                & (uv[:, 1] >= margin) & (uv[:, 1] <= camera.height - 1 - margin))
    targets = [p for p, s in zip(targets, seen, strict=True) if s]
    uv, gate = uv[seen], gate[seen]
    out["pots_scored_count"] = float(len(targets))
    if not targets:
        return out, est, true
    pred = np.array([[p["top_u_px"], p["top_v_px"]] for p in plants], np.float64)
    i_pred, i_true, _ = match_points(pred, uv, gate)
    out["pots_matched_ratio"] = len(i_true) / len(targets)
    if len(i_true):
        est = np.array([plants[i]["height_m"] for i in i_pred], np.float64)
        true = np.array([targets[j]["height_above_rim_m"] for j in i_true], np.float64)
        out["pot_height_error_m"] = float(np.mean(np.abs(est - true)))
    return out, est, true


#: application → scorer (the extra arguments differ: see each function)
SCORERS = {"harvest": harvest_errors, "rows": rows_errors, "weeding": weeding_errors,
           "greenhouse": greenhouse_errors}
