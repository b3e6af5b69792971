"""Floors of the closed-loop steering error: what a row estimate could reach on a field.

:func:`cropsight.eval.closedloop.summarise` compares the stage's steering σ with pure
pursuit on the followed row's *true centre line*. Part of that error no estimator can
remove: the plants stand off their row's centre line (``synth.rows`` ``plant_jitter_m``,
3 cm), so the centre line is known only as well as the plants near the goal pin it.
Replayed along a run's own trajectory (the same poses, so the same reference σ), this
module measures references that isolate the parts:

- ``stage_on_plants``: the rows stage's own fit and goal (:func:`fit_followed_row`,
  ``goal_point_m`` as in :mod:`cropsight.rows.process`) fed with the true plant centres
  (3 × 3 cells of ``follow.cell_m`` each) instead of the crop cells the camera saw:
  perception removed, estimator kept;
- ``family_oracle``: the field generator's own row family fitted by robust least squares
  to the true centres of every plant of the followed row and ``neighbour_rows`` rows each
  side within the stage's window (S: sideways copies of one sinusoid x = x0 + kΔ +
  A sin(ωy + φ); O: concentric circles of radius R − kΔ; straight: parallel lines), then
  pure pursuit on it: an estimator that knows the generator's model and sees every
  plant, also those outside the camera's view;
- ``offset_oracle``: the true shape, only the lateral offset fitted to the same plants;
- ``stage_on_seen_plants`` and ``family_oracle_seen``: the first two restricted to the
  plants the camera has had in view (in any frame of the run so far, some of the plant
  within the frame's field of view: its centre within the field's largest plant radius
  of the view's side and near edges, and at most ``window_far_m`` ahead): the floor of a
  camera-based estimate whose perception is perfect (the rows inside a curve leave the
  view first).

The window follows the stage: ``follow.history_behind_m`` behind the camera foot (or the
nearest ground seen so far in the run) to ``follow.window_far_m`` ahead,
``|x| ≤ follow.window_half_width_m``. Frames: the ground frame of the rows stage (origin
the camera foot, y the robot's heading, x right), the world frame of the rows field.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from cropsight.errors import InputError
from cropsight.eval.closedloop import (
    ClosedLoopRun,
    RowPath,
    true_pursuit_steer_deg,
    vehicle_pose,
)
from cropsight.rows import PurePursuit
from cropsight.rows.follow import fit_followed_row
from cropsight.synth.rows import build_rows_scene
from cropsight.units import deg_to_rad, rad_to_deg

__all__ = ["FLOOR_ESTIMATORS", "plant_rows", "field_plants", "replay_floors"]

FLOOR_ESTIMATORS = ("stage_on_plants", "family_oracle", "offset_oracle",
                    "stage_on_seen_plants", "family_oracle_seen")
#: the oracles' robust loss (soft L1) scale, m: a plant off its row by more is down-weighted
ORACLE_LOSS_SCALE_M = 0.05
#: sampling step of the oracles' fitted centre line, m
ORACLE_SAMPLE_M = 0.005


def field_plants(run: ClosedLoopRun) -> np.ndarray:
    """True plant centres (P, 2) world x, y (m) of the run's field (rebuilt from its seed)."""
    cfg = run.config
    return build_rows_scene(cfg.scene_config(), np.random.default_rng(cfg.seed))[2]


def plant_rows(run: ClosedLoopRun, plants_m: np.ndarray) -> np.ndarray:
    """Row index (P,) of each plant relative to the followed row (0; + to the right), from
    the nearest true centre line."""
    sc, fr = run.config.scene_config(), run.followed_row
    p = np.asarray(plants_m, dtype=np.float64).reshape(-1, 2)
    if sc.path == "o":
        radius = np.hypot(p[:, 0] - sc.o_radius_m, p[:, 1])
        dist = [np.abs(radius - (sc.o_radius_m - sc._row_x0(k))) for k in range(sc.rows)]
    else:
        dist = [np.abs(p[:, 0] - sc.row_x(k, p[:, 1])) for k in range(sc.rows)]
    return np.argmin(np.stack(dist, axis=1), axis=1) - fr


def _ground_axes(step: dict[str, Any], camera_forward_m: float):
    """(camera foot (2,), x axis (2,), y axis (2,)) of a step's ground frame in the world."""
    T = vehicle_pose(step["x_m"], step["y_m"], step["heading_deg"])
    ex, ey = T[:2, 0], T[:2, 1]
    return T[:2, 3] + camera_forward_m * ey, ex, ey


def _in_view(run: ClosedLoopRun, ground_m: np.ndarray, near_m: float, far_m: float,
             margin_m: float = 0.0) -> np.ndarray:
    """(P,) bool: ground points (P, 2) of a step's ground frame inside the camera's
    horizontal field of view between ``near_m`` and ``far_m`` ahead of the foot, or
    within ``margin_m`` of its side and near edges."""
    cfg = run.config
    p = deg_to_rad(cfg.camera_pitch_deg)
    depth = ground_m[:, 1] * math.cos(p) + cfg.camera_height_m * math.sin(p)
    half = math.tan(deg_to_rad(cfg.hfov_deg) / 2)
    # signed distance (m, + outside) to the view's side edge |x| = depth·tan(hfov/2),
    # a line in the ground plane
    side = (np.abs(ground_m[:, 0]) - depth * half) / math.hypot(1.0, half * math.cos(p))
    return ((ground_m[:, 1] >= near_m - margin_m) & (ground_m[:, 1] <= far_m)
            & (side <= margin_m))


def _nearest_view_m(run: ClosedLoopRun) -> float:
    """Ground distance (m) from the camera foot to the bottom edge of the view."""
    cfg = run.config
    half_v = math.atan(math.tan(deg_to_rad(cfg.hfov_deg) / 2) * cfg.height_px / cfg.width_px)
    return cfg.camera_height_m / math.tan(deg_to_rad(cfg.camera_pitch_deg) + half_v)


def _oracle_curve(run: ClosedLoopRun, world: np.ndarray, k: np.ndarray,
                  offset_only: bool) -> RowPath | None:
    """The followed row's centre line of the field's row family fitted to plant centres."""
    sc = run.config.scene_config()
    if world.shape[0] < (1 if offset_only else 6):
        return None
    x, y, kk = world[:, 0], world[:, 1], k.astype(np.float64)
    x_followed = sc._row_x0(run.followed_row)
    if sc.path == "o":
        R, d = sc.o_radius_m - x_followed, sc.row_spacing_m
        if offset_only:
            p = least_squares(lambda q: np.hypot(x - sc.o_radius_m, y) - (R + q[0] - kk * d),
                              [0.0], loss="soft_l1", f_scale=ORACLE_LOSS_SCALE_M).x
            cx, cy, r0 = sc.o_radius_m, 0.0, R + p[0]
        else:
            p = least_squares(lambda q: np.hypot(x - q[0], y - q[1]) - (q[2] - kk * q[3]),
                              [sc.o_radius_m, 0.0, R, d], loss="soft_l1",
                              f_scale=ORACLE_LOSS_SCALE_M).x
            cx, cy, r0 = p[0], p[1], p[2]
        t = np.arange(0.0, 2 * math.pi, ORACLE_SAMPLE_M / max(abs(r0), 1.0))
        pts = np.stack([cx - r0 * np.cos(t), cy + r0 * np.sin(t)], axis=1)  # clockwise
    else:
        A = sc.s_amplitude_m if sc.path == "s" else 0.0
        w = 2 * math.pi / sc.s_wavelength_m
        if offset_only or sc.path == "straight":
            def model(q):
                return x_followed + q[0] + kk * (sc.row_spacing_m if offset_only else q[1]) \
                    + A * np.sin(w * y)
            start = [0.0] if offset_only else [0.0, sc.row_spacing_m]
        else:
            def model(q):
                return x_followed + q[0] + kk * q[1] + q[2] * np.sin(q[3] * y + q[4])
            start = [0.0, sc.row_spacing_m, A, w, 0.0]
        q = least_squares(lambda q: x - model(q), start, loss="soft_l1",
                          f_scale=ORACLE_LOSS_SCALE_M).x
        yy = np.arange(float(y.min()) - 2.0, float(y.max()) + 2.0, ORACLE_SAMPLE_M)
        if offset_only or sc.path == "straight":
            xx = x_followed + q[0] + A * np.sin(w * yy)
        else:
            xx = x_followed + q[0] + q[2] * np.sin(q[3] * yy + q[4])
        pts = np.stack([xx, yy], axis=1)
    return RowPath.from_points(pts)


def replay_floors(run: ClosedLoopRun, plants_m: np.ndarray | None = None,
                  cell_blob: int = 3) -> dict[str, np.ndarray]:
    """Per-step σ (deg, + left; NaN where an estimate failed) of the
    :data:`FLOOR_ESTIMATORS` along ``run``'s trajectory, and ``"reference"`` (pure
    pursuit on the true path, the run's ``steering_true_deg``) and ``"stage"`` (the σ
    the run applied). ``plants_m`` (P, 2) world plant centres (default: the run's field,
    :func:`field_plants`); ``cell_blob`` cells per side of each plant's cell block."""
    if not isinstance(run, ClosedLoopRun):
        raise InputError(f"run must be a ClosedLoopRun, got {type(run).__name__}")
    if not run.series:
        raise InputError("the run has no steps")
    if cell_blob < 1:
        raise InputError(f"cell_blob must be ≥ 1, got {cell_blob}")
    cfg, stage = run.config, run.config.stage_config()
    fc, pp = stage.follow, PurePursuit(stage.steering)
    plants = field_plants(run) if plants_m is None else np.asarray(plants_m, np.float64)
    rows = plant_rows(run, plants)
    near_rows = np.abs(rows) <= fc.neighbour_rows
    x_ref = stage.navigation.robot_offset_right_m
    y_ref = stage.navigation.robot_offset_forward_m
    c = fc.cell_m
    offsets = (np.arange(cell_blob) - (cell_blob - 1) / 2) * c
    blob = np.stack(np.meshgrid(offsets, offsets), axis=-1).reshape(-1, 2)
    step_m = cfg.speed_m_s * cfg.time_step_s
    view = _nearest_view_m(run)
    plant_radius = float(cfg.scene_config().plant_radius_m[1])
    out = {k: np.full(len(run.series), math.nan) for k in FLOOR_ESTIMATORS}
    seen = np.zeros(len(plants), dtype=bool)
    for i, st in enumerate(run.series):
        foot, ex, ey = _ground_axes(st, cfg.camera_forward_m)
        rel = plants - foot
        g = np.stack([rel @ ex, rel @ ey], axis=1)
        seen |= _in_view(run, g, view, fc.window_far_m, plant_radius)
        # the stage keeps cells history_behind_m behind the foot, once it has seen them
        near = max(-fc.history_behind_m, view - i * step_m)
        window = ((g[:, 1] >= near) & (g[:, 1] <= fc.window_far_m)
                  & (np.abs(g[:, 0]) <= fc.window_half_width_m))
        pose = (st["x_m"], st["y_m"], st["heading_deg"])
        for suffix, sel in (("", window), ("_seen", window & seen)):
            cells = (g[sel][:, None, :] + blob[None]).reshape(-1, 2)
            row = fit_followed_row(np.column_stack([cells, np.full(len(cells), 0.1)]), fc,
                                   x_ref_m=x_ref, y_ref_m=y_ref)
            gx, gy = row.goal_point_m(pp.config.lookahead_m, x_ref,
                                      stage.steering.goal_local_width_m)
            name = "stage_on_seen_plants" if suffix else "stage_on_plants"
            if math.isfinite(gx):
                out[name][i] = float(rad_to_deg(pp.steer_goal_rad(x_ref - gx,
                                                                  gy - row.y_ref_m)))
            oracles = (("family_oracle", False),) if suffix else (
                ("family_oracle", False), ("offset_oracle", True))
            for base, offset_only in oracles:
                m = sel & near_rows
                path = _oracle_curve(run, plants[m], rows[m], offset_only)
                if path is not None:
                    out[base + suffix][i] = true_pursuit_steer_deg(path, *pose, pp)
    out["reference"] = np.array([s["steering_true_deg"] for s in run.series], dtype=float)
    out["stage"] = np.array([s["steering_deg"] for s in run.series], dtype=float)
    return out
