"""``cropsight bench [APP]``: each paper's metrics on fixed synthetic sets (and real ones).

Synthetic sets: scene ``i`` of application ``app`` in setting ``s`` has seed
``BENCH_FIRST_SEED[app] + SETTING_SEED_STEP * s_index + i`` (50_000+: distinct from the
tests' seeds, < 1000, the demo's 7, the harvest model's 910_000+ and bench_harvest's
20_000+). Each scene is an independent single frame of :func:`synth_frames`, its
variation drawn from a generator of the same seed. Two settings: ``default`` (the
papers' conditions) and ``hard`` (more lodging, low sun and under-exposure for harvest;
more weeds and worse light for rows and weeding; bigger touching groups and a tilted
camera for greenhouse). Sets are cached as pickles under ``user_cache_dir()/bench``
(``$CROPSIGHT_CACHE``), keyed by app, setting, size, scale and the cropsight version.

Real sets in ``$CROPSIGHT_DATA`` or ``../shared/data`` when present (default setting only;
skipped when absent): CRBD (``crbd-odd``, CRDA of the detected rows and of a naive
baseline, all images), CWFID (``cwfid-train``, vegetation IoU of our pixel classifier
by 5-fold cross-validation and of ExG + Otsu, against the masks) and PEESE lettuce
(``peese-lettuce-rgbd``: the greenhouse app end to end on the 5 dated RealSense frames,
plant count and median height; no hand-measured truth, intrinsics assumed).

:data:`BENCHES` maps each application to its set builder and scorer; each row of the
result is (app, setting, metric, ours, paper, n). ``markdown_table`` writes them.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cropsight.errors import InputError

__all__ = ["BenchRow", "BenchSpec", "BENCHES", "BENCH_FIRST_SEED", "SETTINGS", "PAPER",
           "bench_set", "bench_cache_dir", "run_bench", "markdown_table", "data_root",
           "scene_frame", "harvest_scene", "rows_scene", "weeding_scene", "greenhouse_scene",
           "cwfid_vegetation_iou", "peese_lettuce", "weeding_segmentation_success",
           "WEEDING_COMPARED_MODES", "WEEDING_STEM_REACH_M", "WeedingDetectionScore",
           "weeding_detection_scores", "linear_fit_r2", "PEESE_INTRINSICS"]

SETTINGS = ("default", "hard")
#: first scene seed per application (see the module docstring)
BENCH_FIRST_SEED = {"harvest": 50_000, "rows": 51_000, "weeding": 52_000, "greenhouse": 53_000}
SETTING_SEED_STEP = 500
#: bump when a set's contents change (invalidates the cache)
BENCH_FORMAT = 1
#: 003_ Eq. 10: a frame is segmented successfully when the crop-pixel IoU exceeds this
SEGMENTATION_SUCCESS_IOU = 0.75
#: the papers' reported figures (text), by (app, metric). 002_'s d is the closed-loop
#: distance to the row of its own runs (O / S paths; 7.18 / 8.00 cm, SD 4.67 / 5.82 cm were
#: the compared method [30]'s); 003_'s recall after classification is its true-positive
#: detection rate, the extraction recall is before classification (Table 2).
PAPER = {
    ("harvest", "superpixel F1"): "0.896 (000_)",
    ("harvest", "route angle error (deg)"): "1.97 (000_)",
    ("harvest", "route offset error (cm)"): "-",
    ("harvest", "crop height error (m)"): "0.054 (000_)",
    ("harvest", "height MAE (mm)"): "54.71 (001_)",
    ("harvest", "height relative error (%)"): "12.07 (001_)",
    ("harvest", "area share error (points)"): "-",
    ("rows", "θ error mean (deg)"): "0.7 (002_)",
    ("rows", "θ error SD (deg)"): "1.5 (002_)",
    ("rows", "d error mean (cm)"): "3.85 O / 3.00 S, closed-loop d (002_)",
    ("rows", "d error SD (cm)"): "2.44 O / 1.92 S, closed-loop d (002_)",
    ("rows", "CRDA on CRBD"): "-",
    ("rows", "CRDA on CRBD, naive ExG column peaks"): "-",
    ("weeding", "segmentation success (%)"): "96.6 broccoli / 92.4 lettuce, fusion (003_)",
    ("weeding", "segmentation success, fusion (%)"): "96.6 broccoli / 92.4 lettuce (003_)",
    ("weeding", "segmentation success, colour (%)"): "77.4 broccoli / 81.2 lettuce (003_)",
    ("weeding", "segmentation success, depth (%)"): "89.6 broccoli / 74.2 lettuce (003_)",
    ("weeding", "extraction recall (%)"): "93.9 broccoli / 95.2 lettuce (003_)",
    ("weeding", "crop recall (%)"): "91.7 broccoli / 90.8 lettuce (003_)",
    ("weeding", "FDR (%)"): "1.1 broccoli / 4.0 lettuce (003_)",
    ("weeding", "stem MAE (mm)"): "26.8 broccoli / 7.4 lettuce (003_)",
    ("weeding", "CWFID vegetation IoU, pixel classifier (CV)"): "-",
    ("weeding", "CWFID vegetation IoU, ExG + Otsu"): "-",
    ("greenhouse", "pot height MAE (mm)"): "2.5-3.4 plant / 3.4 group (004_)",
    ("greenhouse", "pot height RMSE (mm)"): "2.8-4 plant / ~4 group (004_)",
    ("greenhouse", "pot height R² (linear fit)"): "0.96-0.99 plant / 0.99 group (004_)",
    ("greenhouse", "pot height R² (1:1 line)"): "-",
}
#: PEESE lettuce: RealSense D4xx intrinsics at 640×480, ASSUMED (not published with the set)
PEESE_INTRINSICS = dict(fx=385.0, fy=385.0, cx=319.5, cy=239.5, width=640, height=480)
#: PEESE lettuce bed: the greenhouse app set for a hydroponic lettuce bed seen from ~2 m
#: (green hue range, local bed reference, touching heads split) — tests/greenhouse's setting


@dataclasses.dataclass(frozen=True)
class BenchRow:
    """One metric: ours beside the paper's, over ``n`` scenes (frames or images)."""

    app: str
    setting: str
    metric: str
    ours: float
    paper: str
    n: int


def bench_cache_dir() -> Path:
    """``user_cache_dir()/bench`` (``$CROPSIGHT_CACHE`` wins)."""
    from cropsight.vision.model_store import user_cache_dir

    return user_cache_dir() / "bench"


def data_root() -> Path | None:
    """``$CROPSIGHT_DATA``, else the repository's ``../shared/data``; None when absent."""
    env = os.environ.get("CROPSIGHT_DATA")
    candidates = [Path(env)] if env else []
    candidates.append(Path(__file__).resolve().parents[3].parent / "shared" / "data")
    return next((p for p in candidates if p.is_dir()), None)


# --- scene configs per setting -----------------------------------------------------------
def harvest_scene(rng: np.random.Generator, setting: str, scale: float):
    """Harvest scene: 000_'s random light/lodging/edge (``hard``: 6 patches, low sun, dim)."""
    from cropsight.harvest.default_model import random_scene_config

    cfg = random_scene_config(rng, int(round(960 * scale)))
    if setting == "hard":
        cfg = cfg.replace(lodged_patches=6, photometry=cfg.photometry.replace(
            sun_elevation_deg=12.0, exposure=0.55))
    return cfg


def rows_scene(rng: np.random.Generator, setting: str, scale: float):
    """Rows scene: random heading ±8°, offset ±10 cm (``hard``: 4x weeds, low sun, dim)."""
    from cropsight.synth.photometry import Photometry
    from cropsight.synth.rows import RowsSceneConfig

    cfg = RowsSceneConfig(width_px=int(round(640 * scale)), height_px=int(round(480 * scale)),
                          camera_yaw_deg=float(rng.uniform(-8, 8)),
                          camera_x_m=float(rng.uniform(-0.1, 0.1)))
    if setting == "hard":
        cfg = cfg.replace(weeds_per_m2=12.0, photometry=Photometry(sun_elevation_deg=15.0,
                                                                   exposure=0.6))
    return cfg


def weeding_scene(rng: np.random.Generator, setting: str, scale: float):
    """Weeding bed: random crop and DAT (``hard``: sunny, 40 % weed coverage)."""
    from cropsight.synth.weeding import WeedingSceneConfig

    cfg = WeedingSceneConfig(width_px=int(round(512 * scale)), height_px=int(round(424 * scale)),
                             crop=str(rng.choice(["lettuce", "broccoli"])),
                             days_after_transplanting=float(rng.uniform(8, 27)))
    if setting == "hard":
        cfg = cfg.replace(weather="sunny", weed_coverage=0.4)
    return cfg


def greenhouse_scene(rng: np.random.Generator, setting: str, scale: float):
    """Greenhouse bench: random day (``hard``: a 9-pot group, 3° camera misalignment)."""
    from cropsight.synth.greenhouse import GreenhouseSceneConfig

    cfg = GreenhouseSceneConfig(width_px=int(round(640 * scale)),
                                height_px=int(round(480 * scale)),
                                day=float(rng.uniform(5, 30)))
    if setting == "hard":
        cfg = cfg.replace(pots_per_group=9, camera_misalignment_deg=(3.0, -2.0))
    return cfg


SCENES: dict[str, Callable[[np.random.Generator, str, float], Any]] = {
    "harvest": harvest_scene, "rows": rows_scene, "weeding": weeding_scene,
    "greenhouse": greenhouse_scene}


def scene_frame(app: str, seed: int, setting: str = "default", scale: float = 1.0,
                frames: int = 1) -> Any:
    """Scene ``seed`` of ``app`` in ``setting``: the one scene definition of the bench sets
    (``benchmarks/bench_harvest.py`` imports it too). ``frames`` = 1: its first SynthFrame;
    more: the list of ``frames`` consecutive SynthFrames of one recording of that scene
    (the vehicle driving on, :func:`~cropsight.synth.export.synth_frames`)."""
    from cropsight.synth.export import synth_frames

    if app not in SCENES or setting not in SETTINGS:
        raise InputError(f"no bench scene for app '{app}' / setting '{setting}'; apps: "
                         f"{', '.join(SCENES)}; settings: {', '.join(SETTINGS)}")
    cfg = SCENES[app](np.random.default_rng(seed), setting, scale)
    items = list(synth_frames(app, frames, seed, cfg))
    return items[0] if frames == 1 else items


def bench_set(app: str, setting: str, frames: int, scale: float = 1.0) -> list[Any]:
    """The ``frames`` SynthFrames of ``app``'s set in ``setting`` (cached after first use)."""
    import cropsight

    if app not in SCENES or setting not in SETTINGS:
        raise InputError(f"no bench set for app '{app}' / setting '{setting}'; apps: "
                         f"{', '.join(SCENES)}; settings: {', '.join(SETTINGS)}")
    if frames < 1 or not 0 < scale <= 1:
        raise InputError(f"frames must be ≥ 1 and 0 < scale ≤ 1, got {frames}, {scale}")
    version = getattr(cropsight, "__version__", "0")
    name = f"{app}-{setting}-{frames}f-x{scale:g}-v{version}-b{BENCH_FORMAT}.pkl"
    path = bench_cache_dir() / name
    if path.is_file():
        with path.open("rb") as fh:
            return pickle.load(fh)
    first = BENCH_FIRST_SEED[app] + SETTING_SEED_STEP * SETTINGS.index(setting)
    items = [scene_frame(app, first + i, setting, scale) for i in range(frames)]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        pickle.dump(items, fh, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)
    return items


# --- per-application benches ---------------------------------------------------------------
def _nanmean(values: list[float]) -> tuple[float, int]:
    a = np.array(values, np.float64)
    a = a[np.isfinite(a)]
    return (float(a.mean()) if a.size else math.nan), int(a.size)


def _nanstd(values: list[float]) -> float:
    a = np.array(values, np.float64)
    a = a[np.isfinite(a)]
    return float(a.std()) if a.size > 1 else math.nan


def _rows_out(app: str, setting: str, metrics: list[tuple[str, float, int]]) -> list[BenchRow]:
    return [BenchRow(app, setting, m, v, PAPER.get((app, m), "-"), n) for m, v, n in metrics]


def bench_harvest(items: list[Any], setting: str) -> list[BenchRow]:
    """000_/001_: superpixel F1; route angle (deg) and offset (cm) error in the ground frame;
    crop height error per 10 cm ROI cell against the GT mean canopy top at each frame's
    pose (m, mm, relative; :func:`cropsight.eval.scoring.harvest_grid_errors`, as
    ``benchmarks/bench_harvest.py``); lodging area share error (percentage points, mean of
    the three states, over the same cells)."""
    import cv2

    from cropsight.eval.metrics import precision_recall_f1
    from cropsight.eval.scoring import HARVEST_STATES, harvest_errors
    from cropsight.harvest import HarvestConfig, HarvestState, default_model, process
    from cropsight.harvest.default_model import scene_mask
    from cropsight.harvest.segmentation import (
        compute_superpixels,
        segment,
        superpixel_majority_labels,
    )

    model = default_model()
    cfg = HarvestConfig()
    angle, offset, height, rel, share = [], [], [], [], []
    pred_all, true_all = [], []
    for item in items:
        res = process(item.frame, HarvestState(cfg, model), cfg)
        e = harvest_errors(res.to_dict(), item.truth, item.T_ground_camera, config=cfg,
                           grid=res.grid, states=res.states)
        angle.append(e["route_angle_error_deg"])
        offset.append(e["route_offset_error_m"])
        height.append(e["cell_height_error_m"])
        rel.append(e["cell_height_relative_error_ratio"])
        if res.lodging.get("ok"):
            share.append(100 * np.mean([e[f"{k}_share_error_ratio"] for k in HARVEST_STATES]))
        labels, _ = compute_superpixels(item.frame.left, model.segmentation)
        mask = cv2.resize(scene_mask(item.labels), labels.shape[::-1],
                          interpolation=cv2.INTER_NEAREST)
        y = superpixel_majority_labels(labels, mask, model.segmentation)
        seg = segment(item.frame.left, model.classifier, model.segmentation)
        k = y >= 0
        pred_all.append(seg.classes[k] != 0)
        true_all.append(y[k] == 1)
    f1 = precision_recall_f1(np.concatenate(pred_all), np.concatenate(true_all)).f1
    a, na = _nanmean(angle)
    o, no = _nanmean(offset)
    h, nh = _nanmean(height)
    r, nr = _nanmean(rel)
    s, ns = _nanmean(share)
    return _rows_out("harvest", setting, [
        ("superpixel F1", f1, len(items)), ("route angle error (deg)", a, na),
        ("route offset error (cm)", 100 * o, no),
        ("crop height error (m)", h, nh), ("height MAE (mm)", 1000 * h, nh),
        ("height relative error (%)", 100 * r, nr), ("area share error (points)", s, ns)])


def bench_rows(items: list[Any], setting: str) -> list[BenchRow]:
    """002_: θ (ψ on the fitted ground) error mean/SD and lateral offset d (e) error mean/SD;
    CRDA on CRBD (real) in the default setting when the data is present."""
    from cropsight.eval.scoring import rows_errors
    from cropsight.rows import RowsConfig, process

    cfg = RowsConfig()
    psi, e = [], []
    for item in items:
        err = rows_errors(process(item.frame, config=cfg).to_dict(), item.truth)
        psi.append(err["psi_error_deg"])
        e.append(err["e_error_m"])
    p, n_p = _nanmean(psi)
    d, n_d = _nanmean(e)
    out = [("θ error mean (deg)", p, n_p), ("θ error SD (deg)", _nanstd(psi), n_p),
           ("d error mean (cm)", 100 * d, n_d), ("d error SD (cm)", 100 * _nanstd(e), n_d)]
    root = data_root()
    if setting == "default" and root is not None and (root / "crbd-odd").is_dir():
        out += _crbd_crda(root / "crbd-odd")
    return _rows_out("rows", setting, out)


def _crbd_crda(root: Path) -> list[tuple[str, float, int]]:
    """CRDA over all CRBD images of our row lines and of the naive baseline (ExG column
    peaks tracked bottom-up, :func:`~cropsight.rows.row_lines.naive_row_lines`)."""
    import cv2

    from cropsight.eval.metrics import crbd_u_from_columns, crda_crbd, read_crbd_gt
    from cropsight.rows.row_lines import detect_row_lines, naive_row_lines

    ours, naive = [], []
    for path in sorted((root / "images").iterdir()):
        rgb = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
        gt = read_crbd_gt(root / "gt" / f"{path.stem}.crp")
        ours.append(crda_crbd(crbd_u_from_columns(detect_row_lines(rgb).u_px), gt))
        naive.append(crda_crbd(crbd_u_from_columns(naive_row_lines(rgb).u_px), gt))
    return [("CRDA on CRBD", float(np.mean(ours)), len(ours)),
            ("CRDA on CRBD, naive ExG column peaks", float(np.mean(naive)), len(naive))]


def bench_weeding(items: list[Any], setting: str) -> list[BenchRow]:
    """003_: segmentation success (crop-pixel IoU > 0.75, Eq. 10) of the pipeline's own mode
    (auto) and of fusion, colour-only and depth-only (003_ Table 1 compares them),
    extraction recall (every detected plant, before classification, within the stem gate of
    :func:`~cropsight.eval.scoring.weeding_errors`), then with the shipped classifier of the
    scene's crop crop recall, FDR and stem MAE as ``benchmarks/bench_weeding.py`` defines
    them (:func:`weeding_detection_scores`, pooled over the set); CWFID vegetation IoU
    (real) in the default setting when present."""
    from cropsight.eval.scoring import weeding_errors
    from cropsight.weeding import WeedingConfig, WeedingPipeline

    # each scene is classified with the shipped classifier of its crop (003_ trains one per
    # species); the crop is the scene config's, redrawn from the item's seed
    pipelines: dict[tuple[str, float], Any] = {}
    modes = {m: WeedingPipeline(WeedingConfig().replace(segmentation={"mode": m}))
             for m in WEEDING_COMPARED_MODES}
    first = BENCH_FIRST_SEED["weeding"] + SETTING_SEED_STEP * SETTINGS.index(setting)
    success: dict[str, list[float]] = {m: [] for m in ("auto", *modes)}
    extraction, stem = [], []
    counts = np.zeros(3, np.int64)  # true crops in view, matched crops, false detections
    for i, item in enumerate(items):
        scene = weeding_scene(np.random.default_rng(first + i), setting, 1.0)
        key = (scene.crop, scene.plant_spacing_m)
        if key not in pipelines:
            # the beds' planting distance, as the operator of a weeder enters it
            pipelines[key] = WeedingPipeline(WeedingConfig(
                default_crop=scene.crop, planting={"plant_spacing_m": scene.plant_spacing_m}))
        res = pipelines[key].process(item.frame)
        success["auto"].append(weeding_segmentation_success(res.vegetation, item.labels))
        for m, pipe in modes.items():
            success[m].append(weeding_segmentation_success(pipe.process(item.frame).vegetation,
                                                           item.labels))
        record = res.to_dict()
        extraction.append(weeding_errors(record, item.truth, item.frame.camera.fx)[
            "extraction_recall_ratio"])
        score = weeding_detection_scores(res, item.instances, item.truth, item.frame.camera)
        counts += (score.crops_in_view, score.true_positives, score.false_positives)
        stem.extend(score.stem_errors_mm)
    x, nx = _nanmean(extraction)
    m, nm = _nanmean(stem)
    seen, matched, false = (int(v) for v in counts)
    out = [(f"segmentation success{'' if k == 'auto' else ', ' + k} (%)", 100 * _nanmean(v)[0],
            _nanmean(v)[1]) for k, v in success.items()]
    out += [("extraction recall (%)", 100 * x, nx),
            ("crop recall (%)", 100 * matched / seen if seen else math.nan, seen),
            ("FDR (%)", 100 * false / (matched + false) if matched + false else math.nan,
             matched + false), ("stem MAE (mm)", m, nm)]
    root = data_root()
    if setting == "default" and root is not None and (root / "cwfid-train").is_dir():
        for method, (value, n) in cwfid_vegetation_iou(root / "cwfid-train").items():
            out.append((f"CWFID vegetation IoU, {method}", value, n))
    return _rows_out("weeding", setting, out)


#: segmentation methods scored beside the pipeline's own (auto) in ``bench weeding``
WEEDING_COMPARED_MODES = ("fusion", "colour", "depth")
#: weeding stems: a true plant's nearest crop detection farther than this on the fitted
#: ground plane is no localisation of it (left out of the stem MAE and counted), m
WEEDING_STEM_REACH_M = 0.1


def weeding_segmentation_success(vegetation: np.ndarray | None, labels: np.ndarray) -> float:
    """1.0 when the crop-pixel IoU of ``vegetation`` (H, W) bool (None = nothing) against the
    crop pixels of the class map ``labels`` (H, W) exceeds :data:`SEGMENTATION_SUCCESS_IOU`
    (003_ Eq. 10), else 0.0. Weed pixels count neither for nor against (as in
    ``benchmarks/bench_weeding.py``)."""
    from cropsight.eval.metrics import iou
    from cropsight.synth.weeding import WeedingClass

    truth_crop = labels == WeedingClass.CROP
    veg = vegetation if vegetation is not None else np.zeros_like(truth_crop)
    return float(iou(veg & (labels != WeedingClass.WEED), truth_crop)
                 > SEGMENTATION_SUCCESS_IOU)


@dataclasses.dataclass(frozen=True)
class WeedingDetectionScore:
    """One frame's crop detections against the truth (:func:`weeding_detection_scores`).

    ``crops_in_view`` true crops whose stem is in the image; ``true_positives`` those
    found; ``false_positives`` crop detections on weeds or second pieces of a found crop;
    ``stem_errors_mm`` per true crop in view whose nearest crop detection lies within
    :data:`WEEDING_STEM_REACH_M`, that distance on the fitted ground plane (mm);
    ``nearest`` (T,) for every true crop in view the index of its nearest crop detection
    in ``detections`` (−1 when none); ``far`` the true crops in view without a detection
    within reach; ``detections`` the plant ids of the crop detections."""

    crops_in_view: int
    true_positives: int
    false_positives: int
    stem_errors_mm: tuple[float, ...]
    nearest: tuple[int, ...]
    far: int
    detections: tuple[int, ...]


def weeding_detection_scores(result: Any, instances: np.ndarray, truth: dict[str, Any],
                             camera: Any) -> WeedingDetectionScore:
    """Crop detections of a :class:`~cropsight.weeding.WeedingResult` scored as 003_ §4.3 /
    §3.6 count them (``benchmarks/bench_weeding.py`` uses this too).

    ``result.labels`` (H, W) int32 are its plant ids (0 = none), ``instances`` (H, W)
    the true plant instances (crops 1..P, P = len(truth["plant_heights_m"]), weeds above),
    ``truth["stem_pixels"]`` (P, 2) (None/NaN = out of view), ``camera`` the Intrinsics.
    Matching is one to one by pixels: a crop detection is true when most of its pixels lie
    on crops and its majority crop is not yet found (else it is false: a weed, or a second
    piece of a crop); a found crop whose stem is out of view is neither (its stem cannot
    be scored and it is no weed). Stem errors: each true stem pixel and each crop
    detection's stem pixel meet the result's fitted plane (``result.ground_normal_camera``,
    ``result.camera_height_m``); distances between the points (mm). ``truth`` is a
    SynthFrame's truth dict or a WeedingTruth (``.stem_pixels``, ``.plant_heights_m``).
    """
    from cropsight.weeding.classify import label_plants

    get = truth.get if isinstance(truth, dict) else lambda k: getattr(truth, k)
    n_crop = len(get("plant_heights_m"))
    stems = np.array([[np.nan, np.nan] if s is None or s[0] is None else s
                      for s in get("stem_pixels")], np.float64).reshape(-1, 2)[:n_crop]
    in_view = np.all(np.isfinite(stems), axis=1)
    crops = [p for p in result.plants if p.is_crop is True]
    plant_labels = result.labels
    none = WeedingDetectionScore(int(in_view.sum()), 0, 0, (), (-1,) * int(in_view.sum()),
                                 int(in_view.sum()), ())
    if not crops or plant_labels is None:
        return none
    is_true = label_plants(plant_labels, instances, n_crop)
    found: set[int] = set()
    false = 0
    for p in crops:
        inst = instances[plant_labels == p.plant_id]
        owner = int(np.argmax(np.bincount(inst, minlength=n_crop + 1)[1:n_crop + 1]))
        if not is_true[p.plant_id - 1] or owner in found:
            false += 1
        else:
            found.add(owner)
    tp = sum(bool(in_view[j]) for j in found)
    normal, height = result.ground_normal_camera, float(result.camera_height_m)
    if normal is None or not math.isfinite(height) or not in_view.any():
        return dataclasses.replace(none, true_positives=tp, false_positives=false,
                                   detections=tuple(p.plant_id for p in crops))
    pred = np.array([[p.stem_u_px, p.stem_v_px] for p in crops], np.float64)
    on_plane = [_pixels_on_plane(uv, camera, np.asarray(normal, np.float64), float(height))
                for uv in (pred, stems[in_view])]
    d = np.linalg.norm(on_plane[0][:, None, :] - on_plane[1][None, :, :], axis=2)
    d = np.where(np.isfinite(d), d, np.inf)
    best, nearest = d.min(axis=0), d.argmin(axis=0)
    near = best < WEEDING_STEM_REACH_M
    return WeedingDetectionScore(
        int(in_view.sum()), tp, false, tuple(float(v) for v in 1000 * best[near]),
        tuple(int(j) if ok else -1 for j, ok in zip(nearest, near, strict=True)),
        int(np.sum(~near)), tuple(p.plant_id for p in crops))


def _pixels_on_plane(uv: np.ndarray, camera: Any, normal: np.ndarray, height_m: float
                     ) -> np.ndarray:
    """(K, 2) pixels → (K, 3) camera-frame points where their rays meet the plane
    n · p = −height (``normal`` toward the camera, ``height_m`` the camera's distance)."""
    rays = np.stack([(uv[:, 0] - camera.cx) / camera.fx, (uv[:, 1] - camera.cy) / camera.fy,
                     np.ones(len(uv))], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = -height_m / (rays @ normal)
    return rays * z[:, None]


def cwfid_vegetation_iou(root: Path, folds: int = 5) -> dict[str, tuple[float, int]]:
    """Mean vegetation IoU over CWFID's images (masks: 0 = vegetation) of cropsight's
    per-pixel classifier under ``folds``-fold cross-validation (CWFID's licence is
    research-only: it is never a shipped model's training data) and of the ExG + Otsu
    baseline: {"pixel classifier (CV)": (iou, n), "ExG + Otsu": (iou, n)}."""
    import cv2

    from cropsight.eval.metrics import iou
    from cropsight.vision import otsu_vegetation_mask
    from cropsight.vision.pixel_classifier import PixelVegetationClassifier

    images, masks = [], []
    for path in sorted((root / "images").glob("*_image.png")):
        mask = cv2.imread(str(root / "masks" / path.name.replace("_image", "_mask")),
                          cv2.IMREAD_GRAYSCALE)
        if mask is None:
            continue
        images.append(cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB))
        masks.append(mask == 0)
    if not images:
        return {"pixel classifier (CV)": (math.nan, 0), "ExG + Otsu": (math.nan, 0)}
    fold = np.arange(len(images)) % folds
    ours = []
    for k in range(folds):
        train, test = np.flatnonzero(fold != k), np.flatnonzero(fold == k)
        if train.size == 0 or test.size == 0:
            continue
        clf = PixelVegetationClassifier().fit([images[i] for i in train],
                                              [masks[i] for i in train])
        ours += [iou(clf.predict(images[i]), masks[i]) for i in test]
    otsu = [iou(otsu_vegetation_mask(im), m) for im, m in zip(images, masks, strict=True)]
    return {"pixel classifier (CV)": (float(np.mean(ours)) if ours else math.nan, len(ours)),
            "ExG + Otsu": (float(np.mean(otsu)), len(otsu))}


def bench_greenhouse(items: list[Any], setting: str) -> list[BenchRow]:
    """004_: pot height MAE, RMSE (mm) and R² over the matched pots of every frame: R² of the
    linear fit of estimated on true heights (004_ Fig. 36's "correlation R²", the squared
    Pearson r) and of the 1:1 line (1 − SS_res/SS_tot, which bias also lowers). PEESE
    lettuce (real) in the default setting when present: plants per frame, median height."""
    from cropsight.eval.metrics import mae, r2, rmse
    from cropsight.eval.scoring import greenhouse_errors
    from cropsight.greenhouse import GreenhouseConfig, GreenhouseState, process

    cfg = GreenhouseConfig()
    est, true = [], []
    for item in items:
        res = process(item.frame, GreenhouseState(), cfg)
        _, e, t = greenhouse_errors(res.to_dict(), item.truth, item.frame.camera,
                                    item.T_ground_camera)
        est.append(e)
        true.append(t)
    e, t = np.concatenate(est), np.concatenate(true)
    n = int(e.size)
    nan = math.nan
    out = [("pot height MAE (mm)", 1000 * mae(e, t) if n else nan, n),
           ("pot height RMSE (mm)", 1000 * rmse(e, t) if n else nan, n),
           ("pot height R² (linear fit)", linear_fit_r2(e, t), n),
           ("pot height R² (1:1 line)", r2(e, t) if n > 1 else nan, n)]
    root = data_root()
    if setting == "default" and root is not None and (root / "peese-lettuce-rgbd").is_dir():
        out.extend(peese_lettuce(root / "peese-lettuce-rgbd"))
    return _rows_out("greenhouse", setting, out)


def linear_fit_r2(estimated: np.ndarray, true: np.ndarray) -> float:
    """R² of the least-squares line of ``estimated`` on ``true`` (N,): the squared Pearson
    correlation; NaN with fewer than 2 pairs or no spread."""
    e, t = np.asarray(estimated, np.float64), np.asarray(true, np.float64)
    if e.shape != t.shape:
        raise InputError(f"estimated {e.shape} and true {t.shape} heights differ in shape")
    if e.size < 2 or np.std(e) == 0 or np.std(t) == 0:
        return math.nan
    return float(np.corrcoef(e, t)[0, 1] ** 2)


def peese_lettuce(root: Path) -> list[tuple[str, float, int]]:
    """The greenhouse app on PEESE's dated frames (intrinsics ASSUMED: PEESE_INTRINSICS):
    mean plants per frame, median plant height (mm) in the first and the last frame."""
    from cropsight.camera import Intrinsics
    from cropsight.greenhouse import LettuceRaftsConfig, process
    from cropsight.greenhouse.series import find_series, read_frame

    cam = Intrinsics(**PEESE_INTRINSICS)
    cfg = LettuceRaftsConfig()
    results = [process(read_frame(item, cam), config=cfg) for item in find_series([root])]
    ok = [r for r in results if r.ok and len(r.heights_m)]
    if not ok:
        return [("PEESE plants per frame (fx 385 px assumed)", math.nan, 0)]
    return [("PEESE plants per frame (fx 385 px assumed)",
             float(np.mean([len(r.heights_m) for r in ok])), len(ok)),
            ("PEESE median plant height, first day (mm)",
             1000 * float(np.median(ok[0].heights_m)), len(ok[0].heights_m)),
            ("PEESE median plant height, last day (mm)",
             1000 * float(np.median(ok[-1].heights_m)), len(ok[-1].heights_m))]


@dataclasses.dataclass(frozen=True)
class BenchSpec:
    """An application's bench: its scored function over (set items, setting)."""

    app: str
    run: Callable[[list[Any], str], list[BenchRow]]


#: the one table: application → its bench
BENCHES: dict[str, BenchSpec] = {
    "harvest": BenchSpec("harvest", bench_harvest),
    "rows": BenchSpec("rows", bench_rows),
    "weeding": BenchSpec("weeding", bench_weeding),
    "greenhouse": BenchSpec("greenhouse", bench_greenhouse),
}


def run_bench(apps: tuple[str, ...] | None = None, frames: int = 20,
              settings: tuple[str, ...] = SETTINGS, scale: float = 1.0) -> list[BenchRow]:
    """Every metric of ``apps`` (default: all) on ``frames`` scenes per setting."""
    apps = tuple(apps or BENCHES)
    unknown = [a for a in apps if a not in BENCHES]
    if unknown:
        raise InputError(f"no bench for {', '.join(unknown)}; known: {', '.join(BENCHES)}")
    rows: list[BenchRow] = []
    for app in apps:
        for setting in settings:
            rows.extend(BENCHES[app].run(bench_set(app, setting, frames, scale), setting))
    return rows


def markdown_table(rows: list[BenchRow]) -> str:
    """The rows as a markdown table (ours to 3 significant digits)."""
    lines = ["| app | setting | metric | ours | paper | n |", "|---|---|---|---|---|---|"]
    for r in rows:
        ours = "n/a" if not math.isfinite(r.ours) else f"{r.ours:.3g}"
        lines.append(f"| {r.app} | {r.setting} | {r.metric} | {ours} | {r.paper} | {r.n} |")
    return "\n".join(lines) + "\n"
