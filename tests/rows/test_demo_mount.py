"""bench_rows' demo section runs the rows stage with the demo recording's camera mount."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from cropsight.rows.follow import mount_rotation
from cropsight.synth.rows import RowsSceneConfig

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_rows.py"


def _bench_rows():
    spec = importlib.util.spec_from_file_location("bench_rows_under_test", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_demo_config_has_the_recording_mount():
    # the recording's camera is yawed 3° on the vehicle and pitched 38° (the rows stage's
    # defaults: 0°, 35°); the cell history carries the cells with the config's mount
    scene = RowsSceneConfig()
    config = _bench_rows().demo_rows_config(scene)
    T_vehicle_camera = scene.T_ground_camera()
    R = mount_rotation(config.ground.camera_pitch_deg, config.follow.camera_yaw_on_vehicle_deg)
    np.testing.assert_allclose(R, T_vehicle_camera[:3, :3], atol=1e-9)
    assert config.ground.camera_height_m == T_vehicle_camera[2, 3]
