"""``cropsight demo``: the whole tool on embedded synthetic sequences, offline, in minutes.

For each application it renders a short synthetic recording with exact truth
(:func:`cropsight.synth.export.write_recording`), runs the application over it with
:func:`cropsight.pipeline.runner.run` (so ``runs/<app>/`` has the layout of
``cropsight run``), scores every frame against the truth (:mod:`cropsight.eval.scoring`),
saves one point cloud (binary PLY) and its fitted ground plane (JSON) from a synthetic
RGB-D frame, and writes the HTML report (``runs/report.html``), a contact sheet and
``demo_summary.json``. Output folder::

    recordings/<app>-<W>x<H>-<N>f/   the rendered recordings (reused when present)
    runs/<app>/                      one run folder per application; runs/report.html
    cloud.ply, ground_plane.json     the weeding bed's first frame as a cloud + its plane
    contact_sheet.png                input, truth labels and overlay of each application
    closed_loop_rows/                a short S-row closed loop of rows (eval.closedloop)
    demo_summary.json                per-app counts, mean errors, seconds
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cropsight.results import to_jsonable

__all__ = ["DemoSize", "DEMO_SIZES", "DemoAppResult", "DemoSummary", "run_demo",
           "DEMO_SEED", "DEMO_APPS"]

#: scene seed of the demo recordings (tests use < 1000, bench 50_000+)
DEMO_SEED = 7
#: width of a contact-sheet tile (px)
SHEET_TILE_WIDTH_PX = 320
#: the applications the demo runs, in order
DEMO_APPS = ("harvest", "rows", "weeding", "greenhouse")
#: per-app config of the demo runs (the synthetic weeding beds are broccoli planted 0.3 m
#: apart in the row: classify the plants with the shipped default broccoli classifier and
#: give the planting distance, as a weeder's operator does)
DEMO_APP_CONFIGS: dict[str, dict] = {"weeding": {
    "default_crop": "broccoli", "planting": {"plant_spacing_m": 0.3}}}


@dataclasses.dataclass(frozen=True)
class DemoSize:
    """Frames per application and image sizes (W, H) px of each family."""

    frames_count: int
    harvest_px: tuple[int, int]
    rows_px: tuple[int, int]
    weeding_px: tuple[int, int]
    greenhouse_px: tuple[int, int]
    #: steps and (W, H) px of the rows closed loop (eval.closedloop); 0 steps: none
    closed_loop_steps: int = 0
    closed_loop_px: tuple[int, int] = (160, 120)

    def size_of(self, app: str) -> tuple[int, int]:
        """(W, H) px of ``app``'s recording."""
        return getattr(self, f"{app}_px")


#: ``quick``: the test's size; ``default``: what ``cropsight demo`` renders
DEMO_SIZES = {
    "quick": DemoSize(1, (320, 180), (320, 240), (256, 212), (320, 240), 6),
    "default": DemoSize(4, (480, 270), (480, 360), (512, 424), (640, 480), 40),
}


@dataclasses.dataclass(frozen=True)
class DemoAppResult:
    """One application's demo run: counts, mean errors against truth, seconds spent."""

    app: str
    frames_count: int
    ok_count: int
    errors: dict[str, float]
    render_s: float
    run_s: float
    run_dir: Path


@dataclasses.dataclass(frozen=True)
class DemoSummary:
    """The demo: each app's result, the ground plane check, files written, total seconds."""

    out_dir: Path
    apps: dict[str, DemoAppResult]
    ground: dict[str, Any]
    files: dict[str, Path]
    total_s: float
    closed_loop: dict[str, Any] = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (written as ``demo_summary.json``)."""
        return to_jsonable(dataclasses.asdict(self))


def _scene_config(app: str, size: tuple[int, int]):
    w, h = size
    if app == "harvest":
        from cropsight.synth.harvest import HarvestSceneConfig

        return HarvestSceneConfig(width_px=w, height_px=h)
    if app == "rows":
        from cropsight.synth.rows import RowsSceneConfig

        return RowsSceneConfig(width_px=w, height_px=h)
    if app == "weeding":
        from cropsight.synth.weeding import WeedingSceneConfig

        return WeedingSceneConfig(width_px=w, height_px=h)
    from cropsight.synth.greenhouse import GreenhouseSceneConfig

    return GreenhouseSceneConfig(width_px=w, height_px=h)


def _recording(root: Path, app: str, size: DemoSize) -> tuple[Path, float]:
    """The app's recording folder (rendered unless already there) and seconds spent."""
    from cropsight.synth.export import MANIFEST_NAME, write_recording

    w, h = size.size_of(app)
    folder = root / f"{app}-{w}x{h}-{size.frames_count}f"
    if (folder / MANIFEST_NAME).is_file():
        return folder, 0.0
    if folder.exists():
        shutil.rmtree(folder)  # a half-written recording of an interrupted demo
    t0 = time.perf_counter()
    write_recording(folder, app, frames=size.frames_count, seed=DEMO_SEED,
                    config=_scene_config(app, (w, h)))
    return folder, time.perf_counter() - t0


def _frame_errors(app: str, record: dict[str, Any], truth: dict[str, Any], source: Any,
                  index: int, heights: list[np.ndarray]) -> dict[str, float]:
    from cropsight.eval import scoring

    if app == "harvest":  # the JSONL record has no height grid: ROI-level errors only
        errors = scoring.harvest_errors(record, truth)
        if not errors.get("cells_scored_count"):
            errors.pop("cells_scored_count", None)
        return errors
    if app == "rows":
        return scoring.rows_errors(record, truth)
    if app == "weeding":
        return scoring.weeding_errors(record, truth, source.camera.fx)
    errors, est, true = scoring.greenhouse_errors(record, truth, source.camera,
                                                  np.asarray(truth["T_ground_camera"]))
    heights.append(np.stack([est, true]) if len(est) else np.zeros((2, 0)))
    return errors


def _mean_errors(per_frame: list[dict[str, float]]) -> dict[str, float]:
    """Mean of each error over the frames that have it (errors no frame has are left out)."""
    keys: dict[str, None] = {}
    for e in per_frame:
        keys.update(dict.fromkeys(e))
    out = {}
    for key in keys:
        vals = np.array([e.get(key, math.nan) for e in per_frame], np.float64)
        vals = vals[np.isfinite(vals)]
        if vals.size:
            out[key] = float(vals.mean())
    return out


def _score(app: str, recording: Path, run_dir: Path) -> dict[str, float]:
    from cropsight.pipeline.runner import STATUS_OK, read_results
    from cropsight.sources.cropsight_folder import CropsightFolderSource

    source = CropsightFolderSource(recording)
    per_frame = []
    heights: list[np.ndarray] = []
    for record in read_results(run_dir):
        if record.get("status") != STATUS_OK:
            continue
        i = int(record["frame"])
        per_frame.append(_frame_errors(app, record, source.truth(i), source, i, heights))
    source.close()
    return _mean_errors(per_frame)


def _ground_plane(recording: Path, out: Path) -> tuple[dict[str, Any], dict[str, Path]]:
    """Cloud of frame 0 of an RGB-D recording → PLY, fitted ground → JSON (+ truth check)."""
    from cropsight.cloud import Cloud, fit_ground, write_ply
    from cropsight.sources.cropsight_folder import CropsightFolderSource

    source = CropsightFolderSource(recording)
    frame = next(iter(source))
    truth = source.truth(0)
    source.close()
    cloud = Cloud.from_depth(frame.depth, frame.camera, frame.color)
    fit = fit_ground(cloud, rng=DEMO_SEED)
    T_true = np.asarray(truth["T_ground_camera"], np.float64)
    # The bed is the plane z = s·(x cos a + y sin a) of the (level) ground frame: its unit
    # normal, turned into camera coordinates, and the camera's distance to it are the truth.
    slope = float(truth.get("bed_slope_pct", 0.0)) / 100.0
    azimuth = np.radians(float(truth.get("bed_slope_azimuth_deg", 0.0)))
    n_ground = np.array([-slope * np.cos(azimuth), -slope * np.sin(azimuth), 1.0])
    n_ground /= np.linalg.norm(n_ground)
    up_true = T_true[:3, :3].T @ n_ground
    height_true = float(n_ground @ T_true[:3, 3])
    doc: dict[str, Any] = {
        "source": str(recording), "frame": 0, "frame_of_reference": "camera (OpenCV)",
        "ok": fit.ok, "reason": fit.reason, "normal": fit.normal, "offset_m": fit.offset_m,
        "camera_height_m": fit.camera_height_m, "inlier_ratio": fit.inlier_ratio,
        "rms_residual_m": fit.rms_residual_m, "T_ground_camera": fit.T_ground_camera,
        "truth": {"normal": up_true, "camera_height_m": height_true,
                  "bed_slope_deg": float(np.degrees(np.arctan(
                      float(truth.get("bed_slope_pct", 0.0)) / 100.0)))},
    }
    if fit.ok:
        cos = abs(float(np.dot(fit.normal, up_true)))
        doc["normal_error_deg"] = float(np.degrees(np.arccos(min(1.0, cos))))
        doc["camera_height_error_m"] = abs(fit.camera_height_m - height_true)
    ply = write_ply(out / "cloud.ply", cloud)
    plane = out / "ground_plane.json"
    plane.write_text(json.dumps(to_jsonable(doc), indent=1), encoding="utf-8")
    return doc, {"cloud": ply, "ground_plane": plane}


def _sheet_row(app: str, recording: Path, run_dir: Path) -> list[tuple[str, np.ndarray]]:
    from cropsight.pipeline.runner import OVERLAYS
    from cropsight.sources.cropsight_folder import CropsightFolderSource
    from cropsight.synth.contact_sheet import depth_tile, label_tile

    source = CropsightFolderSource(recording)
    frame = next(iter(source))
    truth = source.truth(0)
    source.close()
    image = frame.left if frame.is_stereo else frame.color
    tiles = [(f"{app}: input", image), ("exact depth", depth_tile(truth["depth_exact"])),
             ("truth labels", label_tile(truth["labels"]))]
    for path in sorted((run_dir / OVERLAYS).glob("000000_*.png"))[:2]:
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is not None:
            tiles.append((path.stem.split("_", 1)[1], cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
    return tiles


def _rows_closed_loop(out: Path, size: DemoSize) -> tuple[dict[str, Any], dict[str, Path]]:
    """A short S-path closed loop of the rows stage (summary, files written)."""
    from cropsight.eval.closedloop import ClosedLoopConfig, simulate_rows, write_run

    w, h = size.closed_loop_px
    t0 = time.perf_counter()
    run = simulate_rows(ClosedLoopConfig(path="s", steps=size.closed_loop_steps, width_px=w,
                                         height_px=h, seed=DEMO_SEED))
    written = write_run(run, out / "closed_loop_rows")
    files = {f"closed_loop_{k}": v for k, v in written.items()}
    return {**run.summary, "run_s": time.perf_counter() - t0}, files


def run_demo(out_dir: str | Path, size: str | DemoSize = "default",
             apps: tuple[str, ...] = DEMO_APPS, progress: bool = False) -> DemoSummary:
    """Render, run, score and report every application in ``apps`` into ``out_dir``."""
    from cropsight.errors import InputError
    from cropsight.pipeline.report import write_report
    from cropsight.pipeline.runner import RunConfig, run
    from cropsight.synth.contact_sheet import contact_sheet

    if isinstance(size, str):
        if size not in DEMO_SIZES:
            raise InputError(f"demo size must be one of {', '.join(DEMO_SIZES)}, got '{size}'")
        size = DEMO_SIZES[size]
    unknown = [a for a in apps if a not in DEMO_APPS]
    if unknown or not apps:
        raise InputError(f"demo apps must be among {', '.join(DEMO_APPS)}, got {list(apps)}")
    t_start = time.perf_counter()
    out = Path(out_dir)
    runs_root = out / "runs"
    runs_root.mkdir(parents=True, exist_ok=True)
    results: dict[str, DemoAppResult] = {}
    recordings: dict[str, Path] = {}
    sheet = []
    for app in apps:
        recording, render_s = _recording(out / "recordings", app, size)
        recordings[app] = recording
        run_dir = runs_root / app
        if run_dir.exists():
            shutil.rmtree(run_dir)  # the demo's own previous run of this app
        t0 = time.perf_counter()
        summary = run(app, recording, run_dir, DEMO_APP_CONFIGS.get(app),
                      run_config=RunConfig(overlay_every_count=1), progress=progress)
        run_s = time.perf_counter() - t0
        results[app] = DemoAppResult(app, summary.frames_count, summary.ok_count,
                                     _score(app, recording, run_dir), render_s, run_s, run_dir)
        sheet.append(_sheet_row(app, recording, run_dir))
    files: dict[str, Path] = {}
    rgbd = next((recordings[a] for a in ("weeding", "greenhouse") if a in recordings), None)
    ground: dict[str, Any] = {}
    if rgbd is not None:
        ground, written = _ground_plane(rgbd, out)
        files.update(written)
    closed_loop: dict[str, Any] = {}
    if "rows" in apps and size.closed_loop_steps > 0:
        closed_loop, written = _rows_closed_loop(out, size)
        files.update(written)
    files["report"] = write_report(runs_root)
    sheet_path = out / "contact_sheet.png"
    cv2.imwrite(str(sheet_path), cv2.cvtColor(contact_sheet(sheet, tile_width=SHEET_TILE_WIDTH_PX),
                                              cv2.COLOR_RGB2BGR))
    files["contact_sheet"] = sheet_path
    files["summary"] = out / "demo_summary.json"
    demo = DemoSummary(out, results, ground, files, time.perf_counter() - t_start,
                       closed_loop)
    files["summary"].write_text(json.dumps(demo.to_dict(), indent=1), encoding="utf-8")
    return demo
