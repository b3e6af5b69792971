"""Closed-loop rows simulator: short low-resolution loops, truth geometry, bad config."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from cropsight.errors import ConfigError, CropsightError, InputError
from cropsight.eval.closedloop import (
    ClosedLoopConfig,
    followed_row_path,
    simulate_rows,
    true_row_pose,
    write_run,
)

#: test seeds (the benchmark uses 1000+)
SEED_STRAIGHT = 7
SEED_S = 11
SEED_O = 5
SHORT = dict(steps=15, width_px=160, height_px=120, seed=0)


def test_true_pose_on_known_geometry():
    cfg = ClosedLoopConfig(path="o", o_radius_m=4.0)
    path = followed_row_path(cfg.scene_config(), cfg.followed_row)
    # start of the O: the row passes (0, 0) heading +y, the circle's centre at (4, 0)
    e, psi = true_row_pose(path, 0.1, 0.0, 0.0)
    assert e == pytest.approx(0.1, abs=1e-3)  # inside the clockwise circle = right of it
    assert psi == pytest.approx(0.0, abs=0.5)
    # a quarter round (4, 4): the row heads +x (yaw 90°); robot heading 80° points left
    e, psi = true_row_pose(path, 4.0, 4.05, 80.0)
    assert e == pytest.approx(-0.05, abs=2e-3) and psi == pytest.approx(10.0, abs=0.5)
    s = ClosedLoopConfig(path="s", s_amplitude_m=0.5, s_wavelength_m=8.0)
    path = followed_row_path(s.scene_config(), s.followed_row)
    e, psi = true_row_pose(path, 0.5 + 0.03, 2.0, 0.0)  # crest of the sine, row heading 0
    assert e == pytest.approx(0.03, abs=2e-3) and psi == pytest.approx(0.0, abs=0.3)


@pytest.mark.parametrize("path, seed, bound_m, mean_m", [("straight", SEED_STRAIGHT, 0.06, 0.055),
                                                         ("s", SEED_S, 0.065, 0.035),
                                                         ("o", SEED_O, 0.065, 0.045)])
def test_short_loop_keeps_e_bounded(path, seed, bound_m, mean_m):
    run = simulate_rows(ClosedLoopConfig(path=path, **{**SHORT, "seed": seed}))
    s = run.summary
    assert s["steps_count"] == 15 and not s["aborted"]
    e = np.array([r["e_true_m"] for r in run.series])
    assert abs(e[0] - 0.05) < 1e-6  # the configured start offset
    # measured max |e| (mean |e|): straight (seed 7) 5.0 (3.9) cm, S (seed 11) 5.0 (2.5) cm,
    # O (seed 5) 5.0 (3.5) cm with the odometry cell carry-over (4.5, 2.6, 3.7 before); the
    # maximum is the start offset (S was 7.2 cm before the goal-on-curve pursuit)
    assert np.max(np.abs(e)) < bound_m
    assert np.mean(np.abs(e)) < mean_m
    assert s["ok_ratio"] > 0.8
    t = [r["t_s"] for r in run.series]
    assert t[1] - t[0] == pytest.approx(0.2)
    # the robot moves forward at the configured speed
    xy = np.array([[r["x_m"], r["y_m"]] for r in run.series])
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    assert np.allclose(step, 0.4 * 0.2, atol=2e-3)
    assert all(math.isfinite(r["steering_deg"]) for r in run.series)


def test_outputs_written(tmp_path):
    run = simulate_rows(ClosedLoopConfig(path="straight", steps=4, width_px=160, height_px=120,
                                         seed=3))
    paths = write_run(run, tmp_path)
    header = paths["series"].read_text().splitlines()[0].split(",")
    assert {"t_s", "x_m", "y_m", "heading_deg", "e_true_m", "psi_true_deg", "e_m", "psi_deg",
            "theta_deg", "d_m", "instruction", "steering_deg"} <= set(header)
    summary = json.loads(paths["summary"].read_text())["summary"]
    assert summary["steps_count"] == 4 and summary["max_abs_e_m"] >= summary["mean_abs_e_m"]
    assert paths["plot"].stat().st_size > 10_000


def test_bad_config_raises_clear_errors():
    with pytest.raises((ValidationError, ConfigError), match="speed_m_s"):
        ClosedLoopConfig(speed_m_s=0.8)  # 002_'s robot drives below 0.5 m/s
    with pytest.raises((ValidationError, ConfigError), match="o_radius_m"):
        ClosedLoopConfig(path="o", o_radius_m=2.0)
    with pytest.raises((ValidationError, ConfigError), match="path"):
        ClosedLoopConfig(path="zigzag")
    with pytest.raises(InputError, match="ClosedLoopConfig"):
        simulate_rows({"path": "s"})
    assert issubclass(InputError, CropsightError)


def test_bad_yaml_config_names_the_key():
    with pytest.raises(ConfigError, match="time_step_s"):
        ClosedLoopConfig.from_dict({"time_step_s": -1.0})


def test_odometry_carry_over_tracks_the_true_pursuit_steering():
    """The frames' odometry poses let the rows stage carry crop cells over, so the goal
    point lies on ground it has seen: measured on this 30-step S loop (seed 11, 160×120)
    1.85° mean steering error against pure pursuit on the true path, 3.50° without poses
    (and with the earlier goal smoothing 0.5); before the joint local re-fit along the row
    (follow.local_fit_along_row, local_reassign_iterations) 1.37° and 5.44°."""
    cfg = ClosedLoopConfig(path="s", **{**SHORT, "steps": 30, "seed": SEED_S})
    with_odometry = simulate_rows(cfg).summary
    rows = cfg.rows_config
    without = simulate_rows(cfg.replace(odometry=False, rows_config=rows.replace(
        tracking=rows.tracking.replace(goal_smoothing=0.5)))).summary
    assert with_odometry["steps_count"] == 30 and not with_odometry["aborted"]
    assert with_odometry["steering_error_mean_deg"] < 2.0
    assert without["steering_error_mean_deg"] > 1.5 * with_odometry["steering_error_mean_deg"]
    assert with_odometry["mean_abs_e_m"] < 0.03 and with_odometry["max_abs_e_m"] < 0.06
    assert math.isfinite(with_odometry["steering_bias_deg"])
