"""The ``cropsight`` command. Flags are SI units (metres, seconds); angles say ``_deg``."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from functools import wraps
from typing import Any

import typer
from rich.console import Console

from cropsight import __version__
from cropsight.errors import CropsightError

__all__ = ["app", "CONFIGS"]

app = typer.Typer(
    name="cropsight",
    help="3D sight of the crop for farm machines, from a stereo or RGB-D camera.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
config_app = typer.Typer(help="Show and check configuration files.", no_args_is_help=True)
app.add_typer(config_app, name="config")

err_console = Console(stderr=True)

#: name used on the command line → "module:ClassName" of that stage's config
CONFIGS: dict[str, str] = {
    "stereo": "cropsight.depth.config:StereoConfig",
    "stereo-sparse": "cropsight.depth.config:SparseStereoConfig",
    "ground": "cropsight.cloud.ground:GroundConfig",
    "range-cutoff": "cropsight.cloud.filters:RangeCutoffConfig",
    "usable-area": "cropsight.cloud.filters:UsableAreaConfig",
    "neighbour-count": "cropsight.cloud.filters:NeighbourCountConfig",
    "roi": "cropsight.cloud.filters:RoiConfig",
    "voxel": "cropsight.cloud.voxel:VoxelConfig",
    "outliers": "cropsight.cloud.outliers:StatisticalOutlierConfig",
    "mls": "cropsight.cloud.mls:MlsConfig",
    "height-grid": "cropsight.cloud.grid:HeightGridConfig",
    "ground-colour": "cropsight.vision.colour_model:GroundColourConfig",
}


def friendly_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn a CropsightError into one red line on stderr and exit status 2."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except CropsightError as exc:
            err_console.print(f"[red]error:[/red] {exc}", highlight=False)
            raise typer.Exit(code=2) from None

    return wrapper


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"cropsight {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version."
    ),
) -> None:
    """cropsight: stereo and RGB-D crop perception for harvesters, robots and greenhouses."""


def load_config_class(name: str) -> type:
    """The config class registered under ``name`` in :data:`CONFIGS`."""
    from cropsight.errors import ConfigError

    if name not in CONFIGS:
        known = ", ".join(sorted(CONFIGS)) or "(none yet)"
        raise ConfigError(f"no configuration named '{name}'; known: {known}")
    module, cls = CONFIGS[name].split(":")
    return getattr(importlib.import_module(module), cls)


@config_app.command("dump")
@friendly_errors
def config_dump(
    name: str = typer.Argument(..., help="Which configuration, e.g. 'ground'."),
) -> None:
    """Print the default configuration of NAME as commented YAML."""
    sys.stdout.write(load_config_class(name)().to_yaml())


@config_app.command("list")
def config_list() -> None:
    """List the configuration names `config dump` knows."""
    for name in sorted(CONFIGS):
        typer.echo(name)


@config_app.command("check")
@friendly_errors
def config_check(
    name: str = typer.Argument(..., help="Which configuration."),
    path: str = typer.Argument(..., help="YAML file to validate."),
) -> None:
    """Validate a YAML file against configuration NAME (unknown keys are errors)."""
    load_config_class(name).from_yaml(path)
    typer.echo(f"{path}: valid {name} configuration")


# --- train: fit the shipped classifiers on a user's labelled images ---------------------
train_app = typer.Typer(help="Train classifiers from labelled images.", no_args_is_help=True)
app.add_typer(train_app, name="train")
CONFIGS["harvest"] = "cropsight.harvest.config:HarvestConfig"


@train_app.command("harvest")
@friendly_errors
def train_harvest(
    images: str = typer.Option(..., "--images", help="Folder of RGB images (png/jpg)."),
    masks: str = typer.Option(
        ..., "--masks",
        help="Folder of single-channel PNG masks named like the images: 0 harvested, "
        "1 unharvested, 2 lodged, 255 ignore.",
    ),
    out: str = typer.Option("harvest-model.joblib", "--out", help="Model file to write."),
    config: str = typer.Option(
        None, "--config", help="HarvestConfig YAML (`cropsight config dump harvest`)."
    ),
    lodged: bool = typer.Option(False, "--lodged", help="Train 3 classes (lodged separate)."),
) -> None:
    """Train the harvest superpixel classifier with k-fold CV; write the model and report."""
    from pathlib import Path

    from cropsight.harvest.config import HarvestConfig
    from cropsight.harvest.model import labelled_folder_pairs, save_model, train_model

    cfg = HarvestConfig.from_yaml(config) if config else HarvestConfig()
    seg = cfg.segmentation.replace(lodged_class=lodged) if lodged else cfg.segmentation
    model = train_model(labelled_folder_pairs(images, masks), seg, source=f"images {images}")
    path = save_model(model, out)
    report_path = Path(str(path) + ".report.txt")
    report_path.write_text(model.report.format() + "\n", encoding="utf-8")
    typer.echo(model.report.format())
    typer.echo(f"wrote {path}, {path}.json and {report_path}")


CONFIGS["weeding"] = "cropsight.weeding.config:WeedingConfig"


@train_app.command("weeding")
@friendly_errors
def train_weeding(
    scenes: int = typer.Option(
        25, "--scenes", help="Synthetic beds to render (cycling 003_'s five growth bins)."
    ),
    crop: str = typer.Option("lettuce", "--crop", help="Crop species: lettuce or broccoli."),
    model: str = typer.Option(
        None, "--model", help="Classifier to save (default: config's; lr knn mlp lda qda svm "
        "rf adaboost)."
    ),
    out: str = typer.Option("weeding-model.pkl", "--out", help="Model file to write."),
    config: str = typer.Option(
        None, "--config", help="WeedingConfig YAML (`cropsight config dump weeding`)."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the scenes and the CV split."),
    images: str = typer.Option(
        None, "--images", help="Labelled RGB-D recording to train on instead of synthetic "
        "beds (any folder or bag `cropsight inspect` reads)."
    ),
    labels: str = typer.Option(
        None, "--labels", help="Folder of label PNGs, one per frame in name order: 0 soil, "
        "1 crop, 2 weed, or RGB green crop / red weed (CWFID)."
    ),
    layers: int = typer.Option(
        1, "--layers", min=1, max=2, help="1: one crop/weed layer on the plant features "
        "(leaf statistics only when the config's extract_leaves is on; the shipped defaults "
        "are this with canopy features); 2: 003_'s two layers, crop leaf or not, then crop or "
        "not from canopy features + statistics of the crop leaves (extracts leaves)."
    ),
) -> None:
    """Compare the eight crop/weed classifiers by 10-fold CV on synthetic beds or labelled
    frames (003_ Tables 3-5) and save the chosen one."""
    from cropsight.weeding.classify import compare_classifiers, format_comparison
    from cropsight.weeding.config import WeedingConfig
    from cropsight.weeding.default_model import save_classifier
    from cropsight.weeding.training import scene_training_set

    cfg = WeedingConfig.from_yaml(config) if config else WeedingConfig()
    ccfg = cfg.classifier if model is None else cfg.classifier.replace(model=model)
    ccfg = ccfg.replace(seed=seed)
    if layers == 2:
        clf, source = _weeding_two_layers(images, labels, scenes, crop, seed, cfg, ccfg)
    else:
        if images is not None or labels is not None:
            X, y, source = _weeding_labelled_set(images, labels, cfg)
        else:
            X, y, _ = scene_training_set(scenes, crop, seed, cfg)
            source = f"{scenes} synthetic {crop} beds, seed {seed}"
        what = "plant and leaf" if cfg.extract_leaves else "canopy"
        typer.echo(f"{len(y)} plants ({int(y.sum())} crop) from {source}; one layer, {what} "
                   "features")
        typer.echo(format_comparison(compare_classifiers(X, y, ccfg)))
        from cropsight.weeding.classify import CropClassifier

        clf = CropClassifier(ccfg).fit(X, y, source, with_leaves=cfg.extract_leaves)
    path = save_classifier(clf, out)
    typer.echo(f"wrote {path} ({ccfg.model}, {layers} layer{'s' if layers == 2 else ''}, "
               f"extract_leaves={clf.with_leaves}; versions in {path.name}.json)")


def _weeding_two_layers(images, labels, scenes, crop, seed, cfg, ccfg):
    """``train weeding --layers 2``: print both layers' comparison tables, return the fitted
    two-layer classifier and a description of its training data."""
    from cropsight.weeding.classify import format_comparison
    from cropsight.weeding.training import (
        labelled_feature_sets,
        scene_feature_sets,
        two_layer_comparison,
    )

    if images is not None or labels is not None:
        frames, label_images, source = _weeding_labelled_frames(images, labels)
        sets, plant_y, leaf_y = labelled_feature_sets(frames, label_images, cfg)
    else:
        sets, plant_y, leaf_y = scene_feature_sets(scenes, crop, seed, cfg)
        source = f"{scenes} synthetic {crop} beds, seed {seed}"
    leaf_rows, plant_rows, clf = two_layer_comparison(sets, plant_y, leaf_y, ccfg, source)
    n_leaf = sum(len(v) for v in leaf_y)
    n_crop_leaf = int(sum(int(v.sum()) for v in leaf_y))
    n_plant = sum(len(v) for v in plant_y)
    typer.echo(f"layer 1: {n_leaf} leaves ({n_crop_leaf} crop) from {source}")
    typer.echo(format_comparison(leaf_rows))
    typer.echo(f"layer 2: {n_plant} plants ({int(sum(int(v.sum()) for v in plant_y))} crop), "
               "statistics of the leaves layer 1 keeps")
    typer.echo(format_comparison(plant_rows))
    return clf, source


def _weeding_labelled_set(images: str | None, labels: str | None, cfg):
    """(X, y, description) from a labelled recording for ``train weeding``."""
    from cropsight.weeding.training import labelled_training_set

    frames, label_images, source = _weeding_labelled_frames(images, labels)
    X, y, _ = labelled_training_set(frames, label_images, cfg)
    return X, y, source


def _weeding_labelled_frames(images: str | None, labels: str | None):
    """(frames, label images, description) of a labelled recording for ``train weeding``."""
    from pathlib import Path

    import cv2

    from cropsight.errors import InputError
    from cropsight.sources import open_source

    if images is None or labels is None:
        raise InputError("--images and --labels go together: a recording and its label PNGs")
    files = sorted(Path(labels).glob("*.png"))
    if not files:
        raise InputError(f"no label PNGs in {labels}")
    label_images = []
    for f in files:
        img = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise InputError(f"cannot read label image {f}")
        label_images.append(img[..., 2::-1] if img.ndim == 3 else img)  # BGR(A) → RGB
    frames = list(open_source(images))
    return frames, label_images, f"{len(frames)} labelled frames of {images}"


# --- recordings: inspect and convert (cropsight.sources) ------------------------------
CONFIGS["sync"] = "cropsight.sources.sync:SyncConfig"
CONFIGS["rows"] = "cropsight.rows.config:RowsConfig"
CONFIGS["greenhouse"] = "cropsight.greenhouse.config:GreenhouseConfig"
CONFIGS["greenhouse-lettuce-rafts"] = "cropsight.greenhouse.config:LettuceRaftsConfig"


def _format_rate(rate_hz: float) -> str:
    return "-" if rate_hz != rate_hz else f"{rate_hz:.2f}"


@app.command("inspect")
@friendly_errors
def inspect_recording(
    path: str = typer.Argument(..., help="Bag file/folder, image folder or video."),
    calibration: str = typer.Option(
        None, "--calibration", help="Calibration file (stereo folders and videos)."
    ),
) -> None:
    """What a recording holds: streams, counts, rates (Hz), resolutions, encodings, time span."""
    from rich.table import Table

    from cropsight.sources import open_source

    options = {"calibration": calibration} if calibration else {}
    with open_source(path, **options) as source:
        info = source.info()
    table = Table(title=f"{info.path} ({info.format})")
    for column in ("stream", "kind", "count", "rate_hz", "resolution", "encoding"):
        table.add_column(column)
    for s in info.streams:
        table.add_row(s.name, s.kind, str(s.count), _format_rate(s.rate_hz), s.resolution or "-",
                      s.encoding or "-")
    console = Console(width=160)
    console.print(table)
    frames = "unknown" if info.frame_count is None else str(info.frame_count)
    console.print(f"time span: {info.start_s:.3f} s to {info.end_s:.3f} s "
                  f"({info.duration_s:.3f} s); frames: {frames}; "
                  f"IMU: {'yes' if info.has_imu else 'no'}", highlight=False)
    for note in info.notes:
        console.print(f"note: {note}", highlight=False)


@app.command("convert")
@friendly_errors
def convert_recording(
    path: str = typer.Argument(..., help="Recording to convert (bag, folder, video)."),
    out: str = typer.Option(..., "--out", help="Folder to write the frames into."),
    calibration: str = typer.Option(
        None, "--calibration", help="Calibration file (stereo folders and videos)."
    ),
) -> None:
    """Write every frame of a recording into the frame-folder layout (PNG + calibration)."""
    from cropsight.pipeline.writers import FrameFolderWriter
    from cropsight.sources import open_source

    options = {"calibration": calibration} if calibration else {}
    with open_source(path, **options) as source, FrameFolderWriter(out) as writer:
        for frame in source:
            writer.write(frame)
        skipped = len(source.skipped)
    typer.echo(f"wrote {writer.count} frames to {out}" + (
        f"; {skipped} skipped" if skipped else ""))


# --- calibrate / plan-mount: cameras and their mount (cropsight.camera) ---------------
calibrate_app = typer.Typer(help="Calibrate a stereo rig or a camera's mount.",
                            no_args_is_help=True)
app.add_typer(calibrate_app, name="calibrate")
CONFIGS["chessboard"] = "cropsight.camera.chessboard:ChessboardConfig"
CONFIGS["mount"] = "cropsight.camera.mount:MountConfig"


def _parse_board(text: str) -> tuple[int, int]:
    """``"9x6"`` → (9, 6) inner corners (columns x rows)."""
    from cropsight.errors import InputError

    parts = text.lower().replace("×", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise InputError(f"--board must be COLSxROWS of inner corners, e.g. 9x6; got {text!r}")
    return int(parts[0]), int(parts[1])


def _mount_tilt(T_ground_camera: Any) -> str:
    """Human-readable tilt of a mount: optical axis and image x axis below the horizon."""
    from cropsight.camera.attitude import camera_tilt_deg

    axis_deg, x_deg = camera_tilt_deg(T_ground_camera[:3, :3])
    return (f"optical axis {axis_deg:.2f} deg below the horizon, image x axis tilted "
            f"{x_deg:.2f} deg (right side down)")


@calibrate_app.command("stereo")
@friendly_errors
def calibrate_stereo_command(
    images: list[str] = typer.Argument(
        ..., help="Chessboard images named left*/right* (pairs by the rest of the name), "
        "or one OpenCV image-list file (e.g. stereo_calib.xml)."
    ),
    board: str = typer.Option("9x6", "--board", help="Inner corners, COLSxROWS."),
    square: float = typer.Option(0.025, "--square", help="Square side in metres."),
    out: str = typer.Option("stereo_calibration.yaml", "--out", help="Calibration file to write."),
    fmt: str = typer.Option(
        "cropsight", "--format", help="'cropsight' YAML or 'opencv' FileStorage (.yml/.xml)."
    ),
    config: str = typer.Option(
        None, "--config", help="ChessboardConfig YAML (`cropsight config dump chessboard`)."
    ),
) -> None:
    """Calibrate a stereo rig from chessboard pairs; print per-pair RMS, write the file."""
    from pathlib import Path

    from rich.table import Table

    from cropsight.camera.calibration_io import (
        Calibration,
        read_opencv_image_list,
        save_calibration,
    )
    from cropsight.camera.chessboard import ChessboardConfig, calibrate_stereo, pair_stereo_images

    board_corners = _parse_board(board)
    paths = [Path(p) for p in images]
    if len(paths) == 1 and paths[0].suffix.lower() in (".xml", ".yml", ".yaml"):
        paths = read_opencv_image_list(paths[0])
    cfg = ChessboardConfig.from_yaml(config) if config else ChessboardConfig()
    lefts, rights = pair_stereo_images(paths)
    rig, report = calibrate_stereo(lefts, rights, board_corners, square, cfg)
    table = Table(title=f"stereo calibration, {report.board[0]}x{report.board[1]} board, "
                  f"{square * 1000:g} mm squares")
    for col in ("pair", "left RMS (px)", "right RMS (px)", "status"):
        table.add_column(col, justify="left" if col in ("pair", "status") else "right")
    for name, (lr, rr) in report.pair_rms_px.items():
        table.add_row(name, f"{lr:.3f}", f"{rr:.3f}", "used")
    for name, rms in report.dropped.items():
        table.add_row(name, "", "", f"[yellow]dropped: outlier, pair RMS {rms:.3f} px[/yellow]")
    for name, reason in report.rejected.items():
        table.add_row(name, "", "", f"[red]rejected: {reason}[/red]")
    console = Console(width=120)
    console.print(table)
    console.print(
        f"total RMS reprojection error {report.rms_px:.3f} px (left {report.left_rms_px:.3f}, "
        f"right {report.right_rms_px:.3f}); rectified row difference "
        f"{report.rectified_row_error_px:.3f} px; baseline {rig.baseline_m * 1000:.1f} mm",
        highlight=False,
    )
    path = save_calibration(out, Calibration(rig, meta={"calibration": report.to_dict()})
                            if fmt == "cropsight" else rig, format=fmt)
    typer.echo(f"wrote {path}")


@calibrate_app.command("board")
@friendly_errors
def calibrate_board_command(
    image: str = typer.Argument(..., help="Image of a chessboard lying flat on the ground."),
    camera: str = typer.Option(
        ..., "--camera", help="Calibration file of the camera (stereo: its left camera is used)."
    ),
    board: str = typer.Option("9x6", "--board", help="Inner corners, COLSxROWS."),
    square: float = typer.Option(0.025, "--square", help="Square side in metres."),
    thickness: float = typer.Option(0.0, "--thickness", help="Board thickness in metres."),
    out: str = typer.Option("calibration.yaml", "--out", help="Calibration file to write."),
) -> None:
    """Mount extrinsics T_ground_camera from a board on the ground (001_); saves them."""
    import dataclasses

    from cropsight.camera.calibration_io import load_calibration, save_calibration
    from cropsight.camera.extrinsics import extrinsics_from_board
    from cropsight.camera.stereo import StereoRig

    cal = load_calibration(camera)
    intrinsics = cal.camera.left if isinstance(cal.camera, StereoRig) else cal.camera
    res = extrinsics_from_board(image, intrinsics, _parse_board(board), square, thickness)
    path = save_calibration(out, dataclasses.replace(cal, T_ground_camera=res.T_ground_camera))
    typer.echo(f"camera height {res.height_m:.3f} m, {_mount_tilt(res.T_ground_camera)} "
               f"(board reprojection RMS {res.rms_px:.3f} px); wrote {path}")


@calibrate_app.command("ground")
@friendly_errors
def calibrate_ground_command(
    frames: list[str] = typer.Argument(
        ..., help="Depth frames of a view with visible ground: 16-bit PNG in millimetres, "
        "0 = no measurement."
    ),
    camera: str = typer.Option(
        ..., "--camera", help="Calibration file of the depth camera (a stereo rig: its "
        "rectified left camera)."
    ),
    pitch_deg: float = typer.Option(
        None, "--pitch-deg", help="Rough downward tilt of the camera in degrees (90 = straight "
        "down); sets the expected up. Default: the ground config's expected up."
    ),
    config: str = typer.Option(
        None, "--config", help="GroundConfig YAML (ground-fit settings of cropsight.cloud)."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the RANSAC sampling."),
    out: str = typer.Option("calibration.yaml", "--out", help="Calibration file to write."),
) -> None:
    """Mount T_ground_camera from the ground plane of depth frames (004_ §3.5); saves it."""
    import dataclasses

    import cv2
    import numpy as np
    from rich.table import Table

    from cropsight.camera.attitude import camera_rotation
    from cropsight.camera.calibration_io import load_calibration, save_calibration
    from cropsight.camera.extrinsics import extrinsics_from_plane
    from cropsight.camera.stereo import StereoRig
    from cropsight.cloud import Cloud, GroundConfig, fit_ground
    from cropsight.errors import CalibrationError, InputError
    from cropsight.units import depth_mm_u16_to_m

    cal = load_calibration(camera)
    cam = cal.camera
    if isinstance(cam, StereoRig):
        cam = cam.rectification.intrinsics if cam.is_rectified else cam.left
    cfg = GroundConfig.from_yaml(config) if config else GroundConfig()
    up = None if pitch_deg is None else camera_rotation(pitch_deg).T @ np.array([0.0, 0.0, 1.0])
    table = Table(title="ground plane per frame")
    for col in ("frame", "height (m)", "angle to up (deg)", "inliers", "RMS (mm)", "status"):
        table.add_column(col, justify="left" if col in ("frame", "status") else "right")
    normals, offsets = [], []
    for name in frames:
        depth_mm = cv2.imread(name, cv2.IMREAD_UNCHANGED)
        if depth_mm is None:
            raise InputError(f"cannot read depth frame {name}")
        if depth_mm.dtype != np.uint16 or depth_mm.ndim != 2:
            raise InputError(f"{name}: expected a 16-bit single-channel millimetre PNG, "
                             f"got {depth_mm.dtype} with shape {depth_mm.shape}")
        if depth_mm.shape != cam.shape:
            raise InputError(f"{name} is {depth_mm.shape[1]}x{depth_mm.shape[0]} but the camera "
                             f"in {camera} is {cam.width}x{cam.height}")
        fit = fit_ground(Cloud.from_depth(depth_mm_u16_to_m(depth_mm), cam), cfg, up=up,
                         rng=seed)
        if fit.ok:
            normals.append(fit.normal)
            offsets.append(fit.offset_m)
        table.add_row(name, f"{fit.offset_m:.3f}" if fit.ok else "",
                      f"{fit.angle_to_up_deg:.2f}" if fit.ok else "",
                      f"{fit.inlier_ratio:.0%}", f"{fit.rms_residual_m * 1000:.1f}" if fit.ok
                      else "", "ok" if fit.ok else f"[red]{fit.reason}[/red]")
    console = Console(width=140)
    console.print(table)
    if not normals:
        raise CalibrationError("no frame gave a ground plane (see the table): check --pitch-deg, "
                               "the depth units and that bare ground is in view")
    normal = np.mean(normals, axis=0)
    T = extrinsics_from_plane(normal, float(np.mean(offsets)))
    spread = float(np.std(offsets)) if len(offsets) > 1 else 0.0
    path = save_calibration(out, dataclasses.replace(cal, T_ground_camera=T, meta={
        **cal.meta, "ground": {"frames": list(frames), "height_spread_m": spread}}))
    console.print(f"camera height {T[2, 3]:.3f} m (spread {spread * 1000:.1f} mm over "
                  f"{len(offsets)} frame(s)), {_mount_tilt(T)}; wrote {path}", highlight=False)


@app.command("plan-mount")
@friendly_errors
def plan_mount_command(
    baseline: float = typer.Option(..., "--baseline", help="Stereo baseline in metres."),
    focal_px: float = typer.Option(None, "--focal-px", help="Focal length in pixels."),
    hfov_deg: float = typer.Option(
        None, "--hfov-deg", help="Horizontal field of view in degrees (instead of --focal-px)."
    ),
    width: int = typer.Option(1920, "--width", help="Image width in pixels."),
    image_height: int = typer.Option(1080, "--image-height", help="Image height in pixels."),
    height: float = typer.Option(..., "--height", help="Camera height above ground, metres."),
    pitch_deg: float = typer.Option(..., "--pitch-deg", help="Downward tilt in degrees."),
    accuracy: float = typer.Option(0.05, "--accuracy", help="Required depth accuracy, metres."),
    disparity_step: float = typer.Option(
        0.5, "--disparity-step", help="Disparity resolution in pixels (000_: 0.5)."
    ),
) -> None:
    """Depth resolution vs range and the ground footprint of a stereo mount (000_ Eq. 1-2)."""
    from rich.table import Table

    from cropsight.camera.intrinsics import Intrinsics
    from cropsight.camera.mount import MountConfig, plan_mount
    from cropsight.errors import InputError

    if (focal_px is None) == (hfov_deg is None):
        raise InputError("give exactly one of --focal-px and --hfov-deg")
    if focal_px is not None:
        cam = Intrinsics(focal_px, focal_px, (width - 1) / 2, (image_height - 1) / 2,
                         width, image_height)
    else:
        cam = Intrinsics.from_fov(width, image_height, hfov_deg=hfov_deg)
    plan = plan_mount(baseline, cam, height, pitch_deg, accuracy,
                      MountConfig(disparity_step_px=disparity_step))
    fp = plan.footprint
    table = Table(title=f"stereo mount: b = {baseline * 1000:g} mm, f = {cam.fx:.0f} px, "
                  f"{height:g} m high, pitched {pitch_deg:g} deg down")
    table.add_column("quantity")
    table.add_column("value", justify="right")

    def metres(v: float) -> str:
        return "beyond the horizon" if v == float("inf") else f"{v:.2f} m"

    rows = [
        ("field of view (h x v)", f"{cam.hfov_deg:.1f} x {cam.vfov_deg:.1f} deg"),
        (f"farthest z-depth with {accuracy * 100:g} cm resolution", metres(plan.max_range_m)),
        ("disparity there", f"{plan.disparity_at_max_range_px:.1f} px"),
        ("accurate ground distance ahead (centre)", metres(plan.accurate_ground_distance_m)),
        ("footprint near edge", metres(fp.near_m)),
        ("footprint far edge", metres(fp.far_m)),
        ("footprint width at near edge", metres(fp.near_width_m)),
        ("footprint width at far edge", metres(fp.far_width_m)),
        ("depth resolution at near edge", f"{plan.depth_resolution_at_near_m * 1000:.1f} mm"),
    ]
    for name, value in rows:
        table.add_row(name, value)
    Console(width=120).print(table)


# --- run / report: applications over recordings (cropsight.pipeline) -----------------
CONFIGS["run"] = "cropsight.pipeline.runner:RunConfig"


@app.command("run")
@friendly_errors
def run_command(
    app_name: str = typer.Argument(..., metavar="APP", help="Application, e.g. 'harvest'."),
    inputs: list[str] = typer.Argument(..., metavar="INPUT...", help="Recording(s): bag, "
                                       "folder or video; several make a batch."),
    out: str = typer.Option(..., "--out", help="Run folder (a batch: one sub-folder each)."),
    config: str = typer.Option(None, "--config", help="The app's config YAML "
                               "(`cropsight config dump APP`)."),
    calib: str = typer.Option(None, "--calib", help="Calibration file for folders/videos."),
    overlay_every: int = typer.Option(0, "--overlay-every", help="Save overlays every N "
                                      "frames (0: none)."),
    resume: bool = typer.Option(False, "--resume", help="Continue an interrupted run."),
    live: bool = typer.Option(False, "--live", help="One JSON line per frame on stdout."),
    workers: int = typer.Option(None, "--workers", help="Local Dask cluster of N workers."),
    scheduler: str = typer.Option(None, "--scheduler", help="Address of a Dask scheduler."),
    rerun_file: str = typer.Option(None, "--rerun", help="Also log to this rerun .rrd file."),
    max_frames: int = typer.Option(None, "--max-frames", help="Stop after N frames."),
) -> None:
    """Run APP over INPUT: per-frame JSONL, summary JSON+CSV, config, versions, log."""
    from cropsight.errors import InputError
    from cropsight.pipeline.apps import get_app
    from cropsight.pipeline.runner import RunConfig, run

    loaded = get_app(app_name)
    cfg = loaded.make_config(config)
    run_cfg = RunConfig(overlay_every_count=overlay_every)
    options = {"calibration": calib} if calib else {}
    if len(inputs) > 1 or workers is not None or scheduler is not None:
        from cropsight.pipeline.batch import run_batch

        if live or rerun_file or max_frames is not None:
            raise InputError("--live, --rerun and --max-frames apply to a single recording")
        batch = run_batch(app_name, inputs, out, cfg, workers=workers, scheduler=scheduler,
                          run_config=run_cfg, source_options=options)
        err_console.print(f"{len(batch.runs)} recordings, {batch.frames_count} frames "
                          f"({batch.workers}) → {out}", highlight=False)
        return
    rerun_logger = None
    if rerun_file:
        from cropsight.pipeline.rerun_log import RerunLogger

        rerun_logger = RerunLogger(rerun_file, app_name)
    try:
        summary = run(loaded, inputs[0], out, cfg, run_config=run_cfg, resume=resume,
                      live=sys.stdout if live else None, rerun=rerun_logger,
                      source_options=options, max_frames=max_frames)
    finally:  # an interrupted run still leaves a readable .rrd (the footer is written here)
        if rerun_logger is not None:
            rerun_logger.close()
    err_console.print(
        f"{summary.frames_count} frames: {summary.ok_count} ok, {summary.failed_count} failed, "
        f"{summary.skipped_count} skipped; {summary.fps:.2f} frames/s → {out}", highlight=False)


@app.command("report")
@friendly_errors
def report_command(
    folder: str = typer.Argument(..., help="Run or batch folder written by `cropsight run`."),
    out: str = typer.Option(None, "--out", help="HTML file (default FOLDER/report.html)."),
) -> None:
    """Write a self-contained HTML report of a run or batch folder."""
    from cropsight.pipeline.report import write_report

    typer.echo(f"wrote {write_report(folder, out)}")


# --- synth: procedural scenes and `cropsight demo` ------------------------------------
CONFIGS["synth-harvest"] = "cropsight.synth.harvest:HarvestSceneConfig"
CONFIGS["synth-rows"] = "cropsight.synth.rows:RowsSceneConfig"
CONFIGS["synth-photometry"] = "cropsight.synth.photometry:Photometry"
CONFIGS["synth-realsense"] = "cropsight.synth.sensors:RealSenseDepthModel"
CONFIGS["synth-kinect"] = "cropsight.synth.sensors:KinectDepthModel"
CONFIGS["synth-motion"] = "cropsight.synth.motion:VehicleMotion"
CONFIGS["synth-weeding"] = "cropsight.synth.weeding:WeedingSceneConfig"
CONFIGS["synth-greenhouse"] = "cropsight.synth.greenhouse:GreenhouseSceneConfig"


@app.command("synth")
@friendly_errors
def synth_command(
    family: str = typer.Argument(..., help="Scene family: harvest, rows, weeding or greenhouse."),
    frames: int = typer.Option(1, "--frames", help="Number of frames to render."),
    seed: int = typer.Option(0, "--seed", help="Random seed (same seed, same recording)."),
    out: str = typer.Option(..., "--out", help="Folder to write the recording into."),
    config: str = typer.Option(
        None, "--config", help="YAML scene config (see `cropsight config dump synth-FAMILY`)."),
) -> None:
    """Render a synthetic recording with exact ground truth (layout: docs/formats.md)."""
    from cropsight.synth.export import FAMILIES, write_recording

    if family not in FAMILIES:
        raise typer.BadParameter(f"FAMILY must be one of {', '.join(FAMILIES)}, got '{family}'")
    cfg = load_config_class(f"synth-{family}").from_yaml(config) if config else None
    folder = write_recording(out, family, frames=frames, seed=seed, config=cfg)
    typer.echo(f"{frames} {family} frames written to {folder}")


@app.command("growth")
@friendly_errors
def growth_command(
    folders: list[str] = typer.Argument(
        ..., help="Folders per date, or one folder of time-stamped frames: 16-bit millimetre "
        "depth PNGs (name or folder with 'depth'), optional colour ('image'/'rgb'/'color')."
    ),
    out: str = typer.Option(..., "--out", help="Folder for growth.csv, growth.png, overlays/."),
    camera: str = typer.Option(
        None, "--camera", help="Calibration file of the (colour-aligned) depth camera."
    ),
    fx: float = typer.Option(None, "--fx", help="Focal length in px when no calibration file."),
    fy: float = typer.Option(None, "--fy", help="Vertical focal length in px (default fx)."),
    cx: float = typer.Option(None, "--cx", help="Principal point column, px (default centre)."),
    cy: float = typer.Option(None, "--cy", help="Principal point row, px (default centre)."),
    config: str = typer.Option(None, "--config", help="GreenhouseConfig YAML."),
) -> None:
    """Plant heights per frame and growth per plant over dates (CSV + plot PNG)."""
    import cv2

    from cropsight.camera.intrinsics import Intrinsics
    from cropsight.errors import InputError
    from cropsight.greenhouse import GreenhouseConfig
    from cropsight.greenhouse.series import find_series, growth_series

    cfg = GreenhouseConfig.from_yaml(config) if config else GreenhouseConfig()
    items = find_series(folders)
    notes: tuple[str, ...] = ()
    if camera:
        from cropsight.camera.calibration_io import load_calibration
        from cropsight.camera.stereo import StereoRig

        cam = load_calibration(camera).camera
        if isinstance(cam, StereoRig):
            cam = cam.rectification.intrinsics if cam.is_rectified else cam.left
    elif fx is not None:
        mm = cv2.imread(str(items[0].depth_path), cv2.IMREAD_UNCHANGED)
        if mm is None:
            raise InputError(f"cannot read {items[0].depth_path}")
        h, w = mm.shape[:2]
        cam = Intrinsics(fx, fy or fx, (w - 1) / 2 if cx is None else cx,
                         (h - 1) / 2 if cy is None else cy, w, h)
        notes = (f"intrinsics given on the command line (fx={fx:g}), not calibrated",)
    else:
        raise InputError("give the camera: --camera CALIBRATION_FILE or --fx (px)")
    table, results = growth_series(folders, cam, out, cfg, notes)
    for res, item in zip(results, items, strict=True):
        status = f"{len(res.plants)} plants" if res.ok else f"not ok: {res.reason}"
        typer.echo(f"{item.depth_path.name}: {status}")
    spanning = sum(len(t.t_s) >= 2 for t in table.tracks)
    typer.echo(f"{len(table.tracks)} tracks ({spanning} on 2+ dates); wrote {out}/growth.csv "
               f"and {out}/growth.png")


@app.command("bench")
@friendly_errors
def bench_command(
    app_name: str = typer.Argument(None, metavar="[APP]", help="One application (default: all)."),
    frames: int = typer.Option(20, "--frames", help="Synthetic scenes per app and setting."),
    out: str = typer.Option(None, "--out", help="Also write the table as markdown here."),
    scale: float = typer.Option(1.0, "--scale", help="Image size factor (0-1] of the scenes."),
) -> None:
    """Each paper's metrics on fixed synthetic sets (default + hard) and real sets: ours
    beside the paper's number."""
    from pathlib import Path

    from rich.console import Console
    from rich.table import Table

    from cropsight.eval.bench import markdown_table, run_bench

    rows = run_bench((app_name,) if app_name else None, frames=frames, scale=scale)
    table = Table(title=f"cropsight bench ({frames} scenes per setting)")
    for column in ("app", "setting", "metric", "ours", "paper", "n"):
        table.add_column(column)
    for r in rows:
        table.add_row(r.app, r.setting, r.metric, f"{r.ours:.3g}", r.paper, str(r.n))
    Console().print(table)
    if out:
        Path(out).write_text(markdown_table(rows), encoding="utf-8")
        typer.echo(f"wrote {out}")


@app.command("demo")
@friendly_errors
def demo(
    out: str = typer.Option("./cropsight-demo", "--out", help="Folder for everything written."),
    quick: bool = typer.Option(False, "--quick", help="Smallest size (1 frame per app)."),
) -> None:
    """Render synthetic sequences, run all four apps, report and score them against truth."""
    from pathlib import Path

    from rich.console import Console
    from rich.table import Table

    from cropsight.pipeline.demo import run_demo

    summary = run_demo(out, "quick" if quick else "default")
    table = Table(title=f"cropsight demo ({summary.total_s:.0f} s)")
    for column in ("app", "frames", "ok", "error against ground truth (mean)", "render s",
                   "run s"):
        table.add_column(column)
    for r in summary.apps.values():
        errors = ", ".join(f"{k} {v:.3g}" for k, v in r.errors.items())
        table.add_row(r.app, str(r.frames_count), str(r.ok_count), errors,
                      f"{r.render_s:.1f}", f"{r.run_s:.1f}")
    Console().print(table)
    g = summary.ground
    if g:
        typer.echo(f"ground plane ({'ok' if g.get('ok') else g.get('reason')}): camera height "
                   f"{g.get('camera_height_m', float('nan')):.3f} m, normal error vs truth "
                   f"{g.get('normal_error_deg', float('nan')):.2f} deg")
    c = summary.closed_loop
    if c.get("mean_abs_e_m") is not None:
        typer.echo(f"rows closed loop ({c['path']} path, {c['steps_count']} steps, "
                   f"{c['run_s']:.1f} s): mean |e| {100 * c['mean_abs_e_m']:.2f} cm, max "
                   f"{100 * c['max_abs_e_m']:.2f} cm")
    for name, path in summary.files.items():
        typer.echo(f"{name}: {Path(path).resolve()}")
    typer.echo(f"contact sheet written to {Path(summary.files['contact_sheet']).resolve()}")


sim_app = typer.Typer(help="Closed-loop simulations on synthetic fields.", no_args_is_help=True)
app.add_typer(sim_app, name="sim")
CONFIGS["sim-rows"] = "cropsight.eval.closedloop:ClosedLoopConfig"


@sim_app.command("rows")
@friendly_errors
def sim_rows(
    path: str = typer.Option("s", "--path", help="Row shape: straight, s or o (002_ §4)."),
    steps: int = typer.Option(100, "--steps", help="Simulation steps (0.2 s each by default)."),
    out: str = typer.Option("./cropsight-sim-rows", "--out", help="Folder for the outputs."),
    seed: int = typer.Option(0, "--seed", help="Seed of the field and the renders."),
    sensor: str = typer.Option(
        "rgbd", "--sensor", help="rgbd, stereo_exact (true disparity) or stereo_sgbm."),
    config: str = typer.Option(
        None, "--config", help="YAML ClosedLoopConfig (see `cropsight config dump sim-rows`)."),
) -> None:
    """Drive 002_'s robot along synthetic crop rows with the rows stage steering it."""
    from cropsight.eval.closedloop import ClosedLoopConfig, simulate_rows, write_run

    base = ClosedLoopConfig.from_yaml(config) if config else ClosedLoopConfig()
    cfg = ClosedLoopConfig.from_dict({**base.model_dump(), "path": path, "steps": steps,
                                      "seed": seed, "sensor": sensor})
    run = simulate_rows(cfg)
    paths = write_run(run, out)
    s = run.summary
    typer.echo(f"{cfg.path} path, {s['steps_count']} steps ({s['distance_m']:.1f} m)"
               + (" — aborted: robot left the row" if s["aborted"] else ""))
    if "mean_abs_e_m" in s:
        typer.echo(f"|e| max {100 * s['max_abs_e_m']:.2f} cm, mean {100 * s['mean_abs_e_m']:.2f}"
                   f" cm, SD of e {100 * s['sd_e_m']:.2f} cm; steering error vs pure pursuit "
                   f"on the true path {s['steering_error_mean_deg']:.2f} deg")
    for name, p in paths.items():
        typer.echo(f"{name}: {p}")
