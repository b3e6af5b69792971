"""Closed-loop crop-row following: a kinematic robot driving through a synthetic rows field.

002_ §4 drove its robot (107 × 82.3 cm, four-wheel differential drive, < 0.5 m/s) along
O- and S-shaped rows and measured d from tyre trails. This simulator does the same on a
:mod:`cropsight.synth.rows` field: at every step it renders the camera's view from the
robot's current pose, runs :func:`cropsight.rows.process`, turns the steering angle into
wheel speeds and integrates the pose over one time step.

Frames and signs (ground frame of the rows family: x right, y forward at the start, z up):

- pose: robot centre (x_m, y_m) = midpoint of the drive axle, the turning centre of a
  differential drive; ``heading_deg`` is the yaw from +y toward +x (as the synth's
  ``camera_yaw_deg``), so a right turn increases it;
- the camera is on the robot's centre line ``camera_forward_m`` ahead of its centre
  (stereo: the rig is centred, so the left camera sits ``baseline/2`` left of it); the
  rows stage is told this (``navigation.robot_offset_*``) so its ψ, e refer to the centre;
- truth: e (m) = signed distance of the robot centre from the followed row's centre line,
  + when the robot is right of it; ψ (deg) = row direction − robot heading, + when the
  robot points left of the row (the conventions of :mod:`cropsight.rows`);
- steering σ (deg, + left) acts as a bicycle of wheelbase L = ``rows.steering.wheelbase_m``:
  yaw rate ω = v tan σ / L, split into wheel speeds v ∓ ω·track/2 and scaled down together
  when one exceeds ``max_wheel_speed_m_s``; the pose is integrated at the midpoint heading.

When a frame fails and the tracker has nothing to hold, the last steering angle is kept.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from cropsight.camera import Intrinsics, StereoRig
from cropsight.config import StageConfig
from cropsight.errors import ConfigError, InputError
from cropsight.rows import PurePursuit, RowsConfig, RowsState, process
from cropsight.synth.render import (
    PreparedScene,
    camera_pose,
    prepare_scene,
    render_rgbd,
    render_stereo,
)
from cropsight.synth.rows import RowsSceneConfig, build_rows_scene
from cropsight.units import deg_to_rad, m_to_mm, rad_to_deg

__all__ = ["ClosedLoopConfig", "ClosedLoopRun", "simulate_rows", "true_row_pose",
           "true_pursuit_steer_deg", "vehicle_pose",
           "summarise", "write_run", "plot_run", "CRUSH_LIMIT_M"]

#: 002_ §4: the robot crushed no simulated leaves while |d| ≤ 15.6 cm
CRUSH_LIMIT_M = 0.156
#: sampling step of the followed row's centre line used for the truth (m)
TRUTH_SAMPLE_M = 0.005
#: render seeds of successive steps: seed · RENDER_SEED_STRIDE + step
RENDER_SEED_STRIDE = 100_003


class ClosedLoopConfig(StageConfig):
    """A closed-loop run of the rows stage on a synthetic field (002_ §4)."""

    path: Literal["straight", "s", "o"] = Field("s", description="row shape (002_ §4: S and O)")
    steps: int = Field(100, ge=1, le=100_000, description="simulation steps, count")
    time_step_s: float = Field(0.2, gt=0, le=2.0, description="time per step (frame period), s")
    speed_m_s: float = Field(0.4, gt=0, le=0.5,
                             description="forward speed (002_: below 0.5 m/s), m/s")
    max_wheel_speed_m_s: float = Field(0.5, gt=0, description="fastest a wheel may turn, m/s")
    robot_length_m: float = Field(1.07, gt=0, description="robot length (002_: 107 cm), m")
    robot_width_m: float = Field(0.823, gt=0, description="robot width (002_: 82.3 cm), m")
    tyre_width_m: float = Field(0.15, gt=0, description="tyre width (002_: 15 cm), m")
    camera_forward_m: float = Field(
        0.535, description="camera ahead of the robot centre (default: front edge), m")
    camera_height_m: float = Field(1.0, gt=0.1, description="camera above the soil, m")
    camera_pitch_deg: float = Field(38.0, gt=0, le=90,
                                    description="optical axis below the horizon, deg")
    hfov_deg: float = Field(66.0, gt=0, lt=180, description="horizontal field of view, deg")
    width_px: int = Field(320, ge=32, le=3840, description="image width, px")
    height_px: int = Field(240, ge=24, le=2160, description="image height, px")
    baseline_m: float = Field(0.12, gt=0, description="stereo baseline (Bumblebee2: 12 cm), m")
    sensor: Literal["rgbd", "stereo_exact", "stereo_sgbm"] = Field(
        "rgbd", description="colour + exact depth, stereo with the exact disparity, or SGBM")
    initial_e_m: float = Field(0.05, description="start offset of the robot centre (+ right), m")
    initial_psi_deg: float = Field(0.0, description="start heading error (+ pointing left), deg")
    s_amplitude_m: float = Field(0.5, ge=0, description="S path: lateral amplitude, m")
    s_wavelength_m: float = Field(8.0, gt=0, description="S path: wavelength, m")
    o_radius_m: float = Field(4.0, gt=0, description="O path: radius of the followed row, m")
    rows: int = Field(5, ge=1, le=15, description="crop rows in the field (odd: one centred)")
    row_spacing_m: float = Field(0.75, ge=0.5, le=0.76, description="distance between rows, m")
    field_half_width_m: float = Field(
        1.8, gt=0.5, description="soil grid beyond the outer rows' centre (straight/S: half "
        "width of the field; O: margin around the circles), m")
    view_ahead_m: float = Field(
        6.0, gt=0, description="field planted beyond the run's end (the camera sees ~5 m), m")
    cell_m: float = Field(0.01, gt=0, le=0.05, description="height-field cell size, m")
    abort_e_m: float = Field(
        0.5, gt=0, description="stop the run when the true |e| exceeds this (robot lost), m")
    seed: int = Field(0, ge=0, description="seed of the field (plants, weeds, soil) and renders")
    odometry: bool = Field(
        True, description="frames carry the robot pose T_world_vehicle from wheel odometry "
        "(exact here: the kinematic model integrates the wheel speeds without slip), which "
        "the rows stage uses to carry crop cells over from earlier frames")
    rows_config: RowsConfig = Field(default_factory=RowsConfig,
                                    description="the rows stage (mount offsets set by the sim)")

    @model_validator(mode="after")
    def _geometry(self) -> ClosedLoopConfig:
        if self.tyre_width_m >= self.robot_width_m:
            raise ValueError("tyre_width_m must be smaller than robot_width_m")
        if self.path == "o" and self.o_radius_m <= self.rows * self.row_spacing_m:
            raise ValueError(f"o_radius_m ({self.o_radius_m} m) must exceed the width of all "
                             f"rows ({self.rows} × {self.row_spacing_m} m)")
        return self

    @property
    def track_m(self) -> float:
        """Distance between the left and right tyre centres (m)."""
        return self.robot_width_m - self.tyre_width_m

    @property
    def followed_row(self) -> int:
        """Index of the row the robot straddles (the centre one)."""
        return (self.rows - 1) // 2

    def scene_config(self) -> RowsSceneConfig:
        """The synthetic field of this run."""
        length = self.steps * self.speed_m_s * self.time_step_s
        return RowsSceneConfig(
            width_px=self.width_px, height_px=self.height_px, hfov_deg=self.hfov_deg,
            baseline_m=self.baseline_m, camera_height_m=self.camera_height_m,
            camera_pitch_deg=self.camera_pitch_deg, rows=self.rows,
            row_spacing_m=self.row_spacing_m, path=self.path,
            s_amplitude_m=self.s_amplitude_m, s_wavelength_m=self.s_wavelength_m,
            o_radius_m=self.o_radius_m, o_full_circle=self.path == "o",
            field_half_width_m=self.field_half_width_m
            + (0.0 if self.path == "o" else self.rows * self.row_spacing_m / 2
               + (self.s_amplitude_m if self.path == "s" else 0.0)),
            field_far_m=max(length + self.view_ahead_m, 1.5), cell_m=self.cell_m)

    def stage_config(self) -> RowsConfig:
        """``rows_config`` with the mount of this robot (ψ, e at the robot centre)."""
        rc = self.rows_config
        right = self.baseline_m / 2 if self.sensor != "rgbd" else 0.0
        return rc.replace(
            navigation=rc.navigation.replace(robot_offset_forward_m=-self.camera_forward_m,
                                             robot_offset_right_m=right),
            ground=rc.ground.replace(camera_height_m=self.camera_height_m,
                                     camera_pitch_deg=self.camera_pitch_deg),
        )


@dataclasses.dataclass(frozen=True)
class RowPath:
    """The followed row's centre line, densely sampled: points (N, 2) m, unit tangents (N, 2)."""

    points_m: np.ndarray
    tangents: np.ndarray

    @classmethod
    def from_points(cls, points_m: np.ndarray) -> RowPath:
        """A path through ``points_m`` (N, 2) m in driving order, tangents by differences."""
        pts = np.asarray(points_m, dtype=np.float64)
        tan = np.gradient(pts, axis=0)
        tan /= np.linalg.norm(tan, axis=1, keepdims=True)
        return cls(pts, tan)


def followed_row_path(scene: RowsSceneConfig, row: int) -> RowPath:
    """Dense centre line of ``row`` (the truth of e and ψ)."""
    length = scene.row_length_m(row)
    start = 0.0 if scene.path == "o" else scene.grid_extent_m()[2]
    s = np.arange(start, length + TRUTH_SAMPLE_M, TRUTH_SAMPLE_M)
    x, y = scene.row_point(row, s)
    return RowPath.from_points(np.stack([x, y], axis=1))


def true_row_pose(path: RowPath, x_m: float, y_m: float, heading_deg: float
                  ) -> tuple[float, float]:
    """(e_m, ψ_deg) of a robot centre at (x_m, y_m) with ``heading_deg`` against ``path``."""
    d = path.points_m - np.array([x_m, y_m])
    i = int(np.argmin(np.einsum("ij,ij->i", d, d)))
    tx, ty = path.tangents[i]
    e = float((x_m - path.points_m[i, 0]) * ty - (y_m - path.points_m[i, 1]) * tx)
    row_heading = math.atan2(tx, ty)  # yaw from +y toward +x
    psi = (row_heading - deg_to_rad(heading_deg) + math.pi) % (2 * math.pi) - math.pi
    return e, float(rad_to_deg(psi))


def true_pursuit_steer_deg(path: RowPath, x_m: float, y_m: float, heading_deg: float,
                           steering: PurePursuit) -> float:
    """σ (deg, + left) of pure pursuit on the true path: the goal is the first path point
    ahead of the robot centre at ``lookahead_m`` from it (the steering reference)."""
    d = path.points_m - np.array([x_m, y_m])
    dist = np.hypot(d[:, 0], d[:, 1])
    i = int(np.argmin(dist))
    ahead = np.flatnonzero(dist[i:] >= steering.config.lookahead_m)
    if ahead.size == 0:
        return math.nan
    gx, gy = d[i + int(ahead[0])]
    h = deg_to_rad(heading_deg)
    left = -(gx * math.cos(h) - gy * math.sin(h))
    fwd = gx * math.sin(h) + gy * math.cos(h)
    return float(rad_to_deg(steering.steer_goal_rad(left, fwd)))


@dataclasses.dataclass(frozen=True, eq=False)
class ClosedLoopRun:
    """Per-step series (list of dicts with unit-suffixed keys), summary, config, true rows."""

    series: list[dict[str, Any]]
    summary: dict[str, Any]
    config: ClosedLoopConfig
    row_lines_m: list[np.ndarray]
    followed_row: int


def _row_lines(scene: RowsSceneConfig) -> list[np.ndarray]:
    lines = []
    for k in range(scene.rows):
        start = 0.0 if scene.path == "o" else scene.grid_extent_m()[2]
        s = np.linspace(start, scene.row_length_m(k), 400)
        lines.append(np.stack(scene.row_point(k, s), axis=1))
    return lines


def _step_pose(x: float, y: float, heading_deg: float, sigma_deg: float,
               config: ClosedLoopConfig, wheelbase_m: float) -> tuple[float, float, float]:
    """Pose after one time step under steering ``sigma_deg`` (+ left)."""
    v = config.speed_m_s
    omega = v * math.tan(deg_to_rad(sigma_deg)) / wheelbase_m  # rad/s, + counter-clockwise
    half = 0.5 * config.track_m
    v_left, v_right = v - omega * half, v + omega * half
    fastest = max(abs(v_left), abs(v_right))
    if fastest > config.max_wheel_speed_m_s:
        scale = config.max_wheel_speed_m_s / fastest
        v_left, v_right = v_left * scale, v_right * scale
    v = 0.5 * (v_left + v_right)
    omega = (v_right - v_left) / config.track_m
    dt = config.time_step_s
    h_mid = deg_to_rad(heading_deg) - 0.5 * omega * dt
    return (x + v * dt * math.sin(h_mid), y + v * dt * math.cos(h_mid),
            float(heading_deg - rad_to_deg(omega * dt)))


def vehicle_pose(x_m: float, y_m: float, heading_deg: float) -> np.ndarray:
    """``T_world_vehicle`` (4×4) of the robot centre at (x_m, y_m) with yaw ``heading_deg``
    (from +y toward +x); vehicle frame x right, y forward, z up (the ground convention)."""
    h = deg_to_rad(heading_deg)
    T = np.eye(4)
    T[:2, 0] = (math.cos(h), -math.sin(h))  # right axis
    T[:2, 1] = (math.sin(h), math.cos(h))  # forward axis
    T[:2, 3] = (x_m, y_m)
    return T


def _render_frame(prepared: PreparedScene, config: ClosedLoopConfig, x: float, y: float,
                  heading_deg: float, t_s: float, seed: int):
    """(Frame, disparity or None) seen from the robot pose."""
    h = deg_to_rad(heading_deg)
    fwd = np.array([math.sin(h), math.cos(h)])
    right = np.array([math.cos(h), -math.sin(h)])
    cam = np.array([x, y]) + config.camera_forward_m * fwd
    intr = Intrinsics.from_fov(config.width_px, config.height_px, hfov_deg=config.hfov_deg)
    if config.sensor == "rgbd":
        T = camera_pose((cam[0], cam[1], config.camera_height_m), config.camera_pitch_deg,
                        yaw_deg=heading_deg)
        return render_rgbd(prepared, intr, T, seed=seed).to_frame(t_s, measured=False), None
    left = cam - 0.5 * config.baseline_m * right
    T = camera_pose((left[0], left[1], config.camera_height_m), config.camera_pitch_deg,
                    yaw_deg=heading_deg)
    pair = render_stereo(prepared, StereoRig.ideal(intr, config.baseline_m), T, seed=seed)
    disparity = np.nan_to_num(pair.disparity, nan=0.0) if config.sensor == "stereo_exact" \
        else None
    return pair.to_frame(t_s), disparity


def simulate_rows(config: ClosedLoopConfig | None = None) -> ClosedLoopRun:
    """Drive the robot through a synthetic rows field for ``config.steps`` steps.

    Returns a :class:`ClosedLoopRun` whose ``series`` has, per step: t_s, x_m, y_m,
    heading_deg, the true e_true_m / psi_true_deg, the measured e_m / psi_deg (this frame)
    and e_tracked_m / psi_tracked_deg, 002_'s theta_deg, d_m and instruction, the applied
    steering_deg and steering_true_deg (pure pursuit with its goal point on the true
    path, :func:`true_pursuit_steer_deg`), ok, reason.
    """
    config = config or ClosedLoopConfig()
    if not isinstance(config, ClosedLoopConfig):
        raise InputError(f"config must be a ClosedLoopConfig, got {type(config).__name__}")
    scene_cfg = config.scene_config()
    rng = np.random.default_rng(config.seed)
    scene, *_ = build_rows_scene(scene_cfg, rng)
    prepared = prepare_scene(scene, scene_cfg.photometry, config.seed)
    stage = config.stage_config()
    state = RowsState.for_config(stage)
    truth_pp = PurePursuit(stage.steering)
    wheelbase = stage.steering.wheelbase_m
    row = config.followed_row
    path = followed_row_path(scene_cfg, row)

    x0, y0 = scene_cfg.row_point(row, np.array([0.0]))
    tx, ty = path.tangents[int(np.argmin(np.hypot(path.points_m[:, 0] - x0[0],
                                                  path.points_m[:, 1] - y0[0])))]
    x = float(x0[0]) + config.initial_e_m * ty
    y = float(y0[0]) - config.initial_e_m * tx
    heading = float(rad_to_deg(math.atan2(tx, ty))) - config.initial_psi_deg
    sigma = 0.0
    series: list[dict[str, Any]] = []
    for step in range(config.steps):
        t_s = step * config.time_step_s
        e_true, psi_true = true_row_pose(path, x, y, heading)
        if abs(e_true) > config.abort_e_m:
            break
        frame, disparity = _render_frame(prepared, config, x, y, heading, t_s,
                                         config.seed * RENDER_SEED_STRIDE + step)
        if config.odometry:
            frame = dataclasses.replace(frame, pose=vehicle_pose(x, y, heading))
        r = process(frame, state, stage, disparity=disparity)
        if math.isfinite(r.steering_deg):
            sigma = r.steering_deg
        sigma_true = true_pursuit_steer_deg(path, x, y, heading, truth_pp)
        series.append(dict(
            t_s=t_s, x_m=x, y_m=y, heading_deg=heading, e_true_m=e_true,
            psi_true_deg=psi_true, e_m=r.e_m, psi_deg=r.psi_deg, e_tracked_m=r.e_tracked_m,
            psi_tracked_deg=r.psi_tracked_deg, theta_deg=r.theta_deg, d_m=r.d_m,
            instruction=r.instruction, steering_deg=sigma, steering_true_deg=sigma_true,
            ok=r.ok, track_status=r.track_status, reason=r.reason,
        ))
        x, y, heading = _step_pose(x, y, heading, sigma, config, wheelbase)
    summary = summarise(series, config)
    return ClosedLoopRun(series, summary, config, _row_lines(scene_cfg), row)


def summarise(series: list[dict[str, Any]], config: ClosedLoopConfig) -> dict[str, Any]:
    """Run summary: |e| max / mean / SD, SD of e, steering error, measurement errors.

    ``steering_error_mean_deg`` = mean |σ_applied − σ_pure_pursuit(goal on the true path)|,
    ``steering_bias_deg`` the signed mean of the same difference (systematic part);
    ``e_measure_error_mean_m`` / ``psi_measure_error_mean_deg`` = mean |measured − true|
    over the frames that gave a measurement.
    """
    def col(key):
        return np.array([s[key] for s in series], dtype=float)

    e = col("e_true_m") if series else np.zeros(0)
    n = e.size
    out: dict[str, Any] = {
        "path": config.path, "steps_count": n, "steps_requested_count": config.steps,
        "aborted": n < config.steps, "seed": config.seed, "sensor": config.sensor,
        "distance_m": n * config.speed_m_s * config.time_step_s,
    }
    if n == 0:
        return out
    ok = col("ok").astype(bool)
    meas = np.isfinite(col("e_m"))
    out.update(
        max_abs_e_m=float(np.max(np.abs(e))), mean_abs_e_m=float(np.mean(np.abs(e))),
        sd_abs_e_m=float(np.std(np.abs(e))), sd_e_m=float(np.std(e)),
        mean_e_m=float(np.mean(e)),
        max_abs_psi_deg=float(np.max(np.abs(col("psi_true_deg")))),
        steering_error_mean_deg=float(np.nanmean(np.abs(col("steering_deg")
                                                     - col("steering_true_deg")))),
        steering_bias_deg=float(np.nanmean(col("steering_deg") - col("steering_true_deg"))),
        ok_ratio=float(ok.mean()),
        within_crush_limit=bool(np.all(np.abs(e) <= CRUSH_LIMIT_M)),
        e_measure_error_mean_m=float(np.mean(np.abs(col("e_m") - e)[meas])) if meas.any()
        else math.nan,
        psi_measure_error_mean_deg=float(np.mean(np.abs(col("psi_deg")
                                                        - col("psi_true_deg"))[meas]))
        if meas.any() else math.nan,
    )
    return out


def plot_run(run: ClosedLoopRun, path: str | Path) -> Path:
    """Trajectory plot (true rows vs robot path) and e over time, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, (ax_map, ax_e) = plt.subplots(1, 2, figsize=(12, 5.5),
                                       gridspec_kw={"width_ratios": [1, 1.4]})
    xy = np.array([[s["x_m"], s["y_m"]] for s in run.series]).reshape(-1, 2)
    for k, line in enumerate(run.row_lines_m):
        followed = k == run.followed_row
        ax_map.plot(line[:, 0], line[:, 1], color="tab:green" if followed else "0.75",
                    lw=2.0 if followed else 1.0, label="followed row" if followed else None)
    ax_map.plot(xy[:, 0], xy[:, 1], color="k", lw=1.2, label="robot centre")
    if len(xy):
        lo, hi = xy.min(axis=0) - 1.0, xy.max(axis=0) + 1.0
        ax_map.set_xlim(lo[0], hi[0])
        ax_map.set_ylim(lo[1], hi[1])
    ax_map.set_aspect("equal")
    ax_map.set_xlabel("x (m)")
    ax_map.set_ylabel("y (m)")
    ax_map.set_title(f"{run.config.path} path: rows and robot")
    ax_map.legend(loc="best", fontsize=8)
    t = np.array([s["t_s"] for s in run.series])
    e_true = m_to_mm(np.array([s["e_true_m"] for s in run.series])) / 10
    e_meas = m_to_mm(np.array([s["e_m"] for s in run.series], dtype=float)) / 10
    ax_e.plot(t, e_true, color="k", label="true e")
    ax_e.plot(t, e_meas, ".", color="tab:blue", ms=3, label="measured e")
    for v, style, name in ((10.0, "--", "target ±10 cm"),
                           (m_to_mm(CRUSH_LIMIT_M) / 10, ":", "002_ crush ±15.6 cm")):
        ax_e.axhline(v, color="tab:red", ls=style, lw=1, label=name)
        ax_e.axhline(-v, color="tab:red", ls=style, lw=1)
    s = run.summary
    if "mean_abs_e_m" in s:
        ax_e.set_title(f"mean |e| {100 * s['mean_abs_e_m']:.2f} cm, max "
                       f"{100 * s['max_abs_e_m']:.2f} cm, SD {100 * s['sd_e_m']:.2f} cm")
    ax_e.set_xlabel("t (s)")
    ax_e.set_ylabel("e (cm, + robot right of row)")
    ax_e.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_run(run: ClosedLoopRun, out_dir: str | Path, plot: bool = True) -> dict[str, Path]:
    """Write ``series.csv``, ``summary.json`` (with the config) and ``trajectory.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not run.series:
        raise ConfigError("the run has no steps (the robot started beyond abort_e_m?)")
    paths = {"series": out / "series.csv", "summary": out / "summary.json"}
    with paths["series"].open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(run.series[0]))
        writer.writeheader()
        writer.writerows(run.series)
    paths["summary"].write_text(json.dumps(
        {"summary": run.summary, "config": run.config.model_dump(mode="json")}, indent=2))
    if plot:
        paths["plot"] = plot_run(run, out / "trajectory.png")
    return paths
