"""``--rerun FILE.rrd``: a short greenhouse run logged to rerun, read back from the file."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from cropsight.camera import Frame, Intrinsics
from cropsight.cli import app
from cropsight.errors import DependencyError
from cropsight.pipeline.rerun_log import RerunLogger
from cropsight.pipeline.runner import read_results, run

rr = pytest.importorskip("rerun")

FRAMES_LOGGED = 3


def _chunks(path):
    """(entity path, timeline names, rows) of every chunk of the .rrd's recording."""
    reader = pytest.importorskip("rerun.chunk").RrdReader(path)
    return [(c.entity_path, set(c.timeline_names), c.num_rows) for c in reader.stream()]


def _by_entity(chunks):
    rows: dict[str, int] = {}
    timelines: dict[str, set] = {}
    for entity, names, n in chunks:
        rows[entity] = rows.get(entity, 0) + n
        timelines.setdefault(entity, set()).update(names)
    return rows, timelines


def test_run_logs_images_depth_and_series(frames, tmp_path):
    path = tmp_path / "run.rrd"
    logger = RerunLogger(path, "greenhouse")
    summary = run("greenhouse", frames[:FRAMES_LOGGED], tmp_path / "out", rerun=logger,
                  progress=False)
    logger.close()
    assert summary.frames_count == FRAMES_LOGGED
    assert path.is_file() and path.stat().st_size > 10_000  # images and depth, not a header
    rows, timelines = _by_entity(_chunks(path))
    assert rows.get("/camera/image") == FRAMES_LOGGED
    assert rows.get("/camera/depth") == FRAMES_LOGGED
    assert {"frame", "t_s"} <= timelines["/camera/image"]
    record = read_results(tmp_path / "out")[0]
    assert np.isfinite(record["camera_height_m"])
    assert rows.get("/series/camera_height_m") == FRAMES_LOGGED


def test_cli_run_writes_the_rrd(recording, tmp_path):
    path = tmp_path / "cli.rrd"
    res = CliRunner().invoke(app, ["run", "greenhouse", str(recording), "--out",
                                   str(tmp_path / "out"), "--rerun", str(path),
                                   "--max-frames", "2"])
    assert res.exit_code == 0, res.output
    rows, _ = _by_entity(_chunks(path))
    assert rows.get("/camera/image") == 2


def test_logger_skips_missing_images_and_nan_series(tmp_path):
    path = tmp_path / "nan.rrd"
    logger = RerunLogger(path, "rows")
    cam = Intrinsics(100.0, 100.0, 15.5, 11.5, 32, 24)
    depth = np.full((24, 32), np.nan, np.float32)  # no measurement anywhere
    frame = Frame(t_s=0.0, camera=cam, color=np.zeros((24, 32, 3), np.uint8), depth=depth)
    logger.log(0, frame, {"frame": 0, "psi_deg": float("nan"), "nested": {"e_m": 0.1},
                          "ok": True})
    logger.close()
    rows, _ = _by_entity(_chunks(path))
    assert "/series/nested/e_m" in rows and "/series/psi_deg" not in rows
    assert "/series/ok" not in rows and "/series/frame" not in rows


def test_missing_rerun_names_the_extra(monkeypatch, tmp_path):
    def missing(name, *args, **kwargs):
        raise DependencyError(f"{name} is not installed: pip install 'cropsight[rerun]'")

    monkeypatch.setattr("cropsight.pipeline.rerun_log.require", missing)
    with pytest.raises(DependencyError, match="cropsight\\[rerun\\]"):
        RerunLogger(tmp_path / "x.rrd", "rows")
