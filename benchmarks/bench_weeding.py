"""Weeding (003_ Gai, Tang & Steward 2020): accuracy on synthetic beds, CWFID, PEESE, speed.

1. Synthetic beds (cropsight.synth.weeding, Kinect-v2 depth model): lettuce and broccoli,
   003_'s five growth bins (3-7 … 23-27 DAT, weed cover rising with them), cloudy and
   sunny. Segmentation success rate (share of images with crop IoU > 75 %, 003_ Eq. 10,
   weed pixels excluded) for fusion, colour-only, depth-only and auto; crop detection
   recall and false-discovery rate with a classifier trained on other seeds and an Eq. 6
   colour model fitted per crop on three more beds (as 003_ did), matched one to one (a
   second detection of a crop is a false one; recall over the crops whose stem is in
   view); stem MAE (mm, pixel error mapped through the fitted ground plane, as 003_ §4.3;
   per true plant its nearest crop detection, errors of 0.1 m or more left out and
   counted). The pipeline is given the beds' planting distance (0.3 m, --plant-spacing;
   planting.plant_spacing_m has no default), as a weeder's operator enters it.
2. CWFID (Haug & Ostermann 2014; research-only licence, evaluation only): vegetation IoU
   by k-fold CV of the per-pixel classifier against ExG+Otsu and a CV-tuned fixed raw ExG
   threshold; crop/weed classification of the annotated plants (2D shape and colour
   features, eight classifiers, CV accuracy and per-class recall).
3. PEESE lettuce RGB-D (RealSense, intrinsics NOT published: fx = fy = 385 px, centred
   principal point assumed): the pipeline on the five frames, overlays written to --out.
4. Speed on a 512×424 frame: ours end to end (canopy only / with leaves) and the Mexican
   hat step against a direct spatial-convolution implementation (the naive peer).

1b. Stem estimators on the crops the pipeline found (shipped classifier): image centroid,
   footprint centroid, height-weighted footprint, crown top (footprint centroid of the
   highest 15 / 30 / 50 % of points), the top 30 % with the view's cut modelled
   (stems.truncated_crown_stems), the top stem_top_share = 50 % weighed by
   height^stem_height_power = 3 with the view's cut modelled (the pipeline's default adds
   the σ floor of the crops seen whole and the row-end masks), wavelet peak at the canopy
   scale;
   per growth bin, plants cut by the view apart. --stem-truncation off: the image centroid
   for crowns the view cuts.

1c. What limits the stems (limits): the view-truncated crown stem with each crop's true
   visible pixels as its plant (no segmentation, classification or grouping error), plants
   whole / cut by the view, and the cut ones by where their crown apex (the stem raised by
   0.9 x the plant height) falls: more than a quarter canopy radius inside the view, within
   a quarter radius of its edge, or beyond.

1d. Tracked over a pass (tracked): each evaluation bed driven over in --pass-frames frames
   --pass-step m apart, the plants fused over frames by weeding.StemTracker (true camera
   pose as odometry); the stem error of the crop tracks against the per-frame stems.

Run: python benchmarks/bench_weeding.py [--scenes-per-cell N]
     [--skip synth,stems,limits,tracked,cwfid,peese,speed]
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import cv2
import numpy as np

from cropsight.camera.frame import Frame
from cropsight.camera.intrinsics import Intrinsics
from cropsight.eval.bench import weeding_detection_scores
from cropsight.eval.metrics import iou
from cropsight.units import depth_mm_u16_to_m
from cropsight.vision import (
    PixelClassifierConfig,
    PixelVegetationClassifier,
    identical_red_blue,
    otsu_vegetation_mask,
)
from cropsight.weeding import (
    DAT_BINS,
    ClassifierConfig,
    CropClassifier,
    WeedingConfig,
    WeedingPipeline,
    compare_classifiers,
    default_classifier,
    draw_weeding_overlay,
    format_comparison,
    mexican_hat_responses,
    scene_colour_model,
    scene_training_set,
    stems_to_ground,
)
from cropsight.weeding.stems import crown_spreads, truncated_crown_stems

DATA = Path(os.environ.get("CROPSIGHT_DATA",
                          Path(__file__).resolve().parents[2] / "shared" / "data"))
EVAL_SEED = 50_000  # evaluation scenes; the classifier trains on seeds 60_000+
TRAIN_SEED = 60_000
COLOUR_SEED = 70_000  # per-crop Eq. 6 colour model (003_ fitted one per crop)
COLOUR_SCENES = 3
#: the beds' in-row planting distance (WeedingSceneConfig.plant_spacing_m, 003_'s 0.3 m),
#: given to the pipeline as a weeder's operator enters it (--plant-spacing none: not given)
PLANT_SPACING_M: float | None = 0.3


def _planted(cfg: WeedingConfig) -> WeedingConfig:
    """``cfg`` with the beds' planting distance (PLANT_SPACING_M)."""
    return cfg.replace(planting=cfg.planting.replace(
        plant_spacing_m=PLANT_SPACING_M).model_dump())


# --- 1. synthetic beds ------------------------------------------------------------------
WEATHERS = ("cloudy", "sunny")


def evaluation_beds(crop: str, dat_bin: int, weather: str, count: int) -> list:
    """The fixed evaluation beds of one cell (DAT bin index into DAT_BINS, weather): seeds
    EVAL_SEED + ((2 · bin + weather index) · count) + i, the DAT drawn from each seed."""
    from cropsight.synth.weeding import WeedingSceneConfig, render_weeding

    lo, hi = DAT_BINS[dat_bin]
    first = EVAL_SEED + (len(WEATHERS) * dat_bin + WEATHERS.index(weather)) * count
    beds = []
    for seed in range(first, first + count):
        dat = float(np.random.default_rng(seed).uniform(lo, hi))
        beds.append(render_weeding(WeedingSceneConfig(
            crop=crop, days_after_transplanting=dat, weather=weather), seed=seed))
    return beds


def synthetic(scenes_per_cell: int, train_scenes: int, crops: list[str],
              default_model: bool = False, stem_from: str | None = None,
              split: bool | None = None, rows: bool = False,
              spacing: float | None = None, truncation: bool | None = None) -> None:

    for crop in crops:
        t0 = time.perf_counter()
        colour = scene_colour_model(COLOUR_SCENES, crop, COLOUR_SEED)
        if default_model:  # the shipped classifier (canopy features, seeds 920 000+)
            base = _planted(WeedingConfig())
            clf = default_classifier(crop)
            if stem_from is not None:
                base = base.replace(extraction=base.extraction.replace(
                    stem_from=stem_from).model_dump())
            if split is not None:
                base = base.replace(extraction=base.extraction.replace(
                    crown_regroup=split).model_dump())
            if truncation is not None:
                base = base.replace(extraction=base.extraction.replace(
                    stem_view_truncation=truncation).model_dump())
            if rows:
                base = base.replace(planting={"enabled": True})
            if spacing is not None:
                base = base.replace(extraction=base.extraction.replace(
                    crop_spacing_m=spacing).model_dump())
            print(f"\n[{crop}] shipped default classifier: {clf.trained_on}")
        else:
            base = _planted(WeedingConfig(extract_leaves=True))
            X, y, _ = scene_training_set(train_scenes, crop, TRAIN_SEED, base)
            clf_cfg = ClassifierConfig()
            print(f"\n[{crop}] classifier training set: {len(y)} plants ({int(y.sum())} "
                  f"crops) from {train_scenes} beds ({time.perf_counter() - t0:.0f} s)")
            print(format_comparison(compare_classifiers(X, y, clf_cfg)))
            clf = CropClassifier(clf_cfg).fit(X, y, with_leaves=True)
        pipes = {m: WeedingPipeline(base.replace(segmentation=base.segmentation.replace(
            mode=m).model_dump()), colour_model=colour, classifier=clf if m == "auto" else None)
            for m in ("auto", "fusion", "colour", "depth")}
        header = f"{'DAT':>7} {'weather':>7} " + " ".join(f"{m:>7}" for m in pipes)
        print(f"\n[{crop}] segmentation success (crop IoU > 75 %), per cell of {scenes_per_cell}")
        print(header + "  recall   FDR  stem MAE mm")
        totals = {m: [] for m in pipes}
        tp = fp = fn = 0
        stem_err, stem_cut, stem_bin = [], [], []
        far = 0
        for b, (lo, hi) in enumerate(DAT_BINS):
            for weather in WEATHERS:
                cell = {m: [] for m in pipes}
                ctp = cfp = cfn = 0
                cell_err = []
                for s in evaluation_beds(crop, b, weather, scenes_per_cell):
                    frame = s.render.to_frame()
                    tr = s.truth
                    n_crop = len(tr.plant_heights_m)
                    crop_mask = (tr.plant_instances >= 1) & (tr.plant_instances <= n_crop)
                    weed = tr.plant_instances > n_crop
                    for m, pipe in pipes.items():
                        r = pipe.process(frame)
                        veg = r.vegetation
                        cell[m].append(veg is not None and iou(veg & ~weed, crop_mask) > 0.75)
                        if m != "auto":
                            continue
                        # one-to-one by pixels; stems on the fitted plane (003_ §4.3)
                        sc = weeding_detection_scores(r, tr.plant_instances, tr,
                                                      frame.camera)
                        ctp += sc.true_positives
                        cfp += sc.false_positives
                        cfn += sc.crops_in_view - sc.true_positives
                        stem_err.extend(sc.stem_errors_mm)
                        cell_err.extend(sc.stem_errors_mm)
                        far += sc.far
                        # the nearest detection touches the view's edge: cut by it
                        cut_ids = {p.plant_id for p in r.plants if p.cut_by_view}
                        stem_cut.extend(sc.detections[j] in cut_ids for j in sc.nearest
                                        if j >= 0)
                        stem_bin.extend([b] * len(sc.stem_errors_mm))
                tp, fp, fn = tp + ctp, fp + cfp, fn + cfn
                rec = ctp / max(ctp + cfn, 1)
                fdr = cfp / max(ctp + cfp, 1)
                print(f"{lo:>3.0f}-{hi:<3.0f} {weather:>7} " + " ".join(
                    f"{100 * np.mean(cell[m]):6.0f}%" for m in pipes)
                    + f"  {100 * rec:5.1f}% {100 * fdr:5.1f}%  "
                    + (f"{np.mean(cell_err):6.1f}" if cell_err else "   nan"))
                for m in pipes:
                    totals[m] += cell[m]
        print("average          " + " ".join(f"{100 * np.mean(totals[m]):6.1f}%" for m in pipes)
              + f"  {100 * tp / max(tp + fn, 1):5.1f}% {100 * fp / max(tp + fp, 1):5.1f}%"
              + f"  {np.mean(stem_err) if stem_err else float('nan'):6.1f}"
              + f"  ({len(stem_err)} plants; {far} with no crop detection within 0.1 m)")
        err, cut, dat = np.asarray(stem_err), np.asarray(stem_cut, bool), np.asarray(stem_bin)
        if err.size:
            print(f"stem MAE of plants whose detection the view cuts (Plant.cut_by_view): "
                  f"{_mean(err[cut])} mm ({int(cut.sum())}), whole: {_mean(err[~cut])} mm "
                  f"({int((~cut).sum())}), all: {_mean(err)} mm")
            print(f"{'stem MAE mm by DAT':<18}" + "".join(f"{lo:>5.0f}-{hi:<3.0f}"
                                                          for lo, hi in DAT_BINS))
            for name, sel in (("whole", ~cut), ("cut by the view", cut), ("all", cut | ~cut)):
                print(f"  {name:<16}" + "".join(
                    f"{_mean(err[sel & (dat == k)]):>9}" for k in range(len(DAT_BINS))))


def _mean(values: np.ndarray) -> str:
    """Mean of a few stem errors as text ('nan' when there are none)."""
    return f"{np.mean(values):.1f}" if np.size(values) else "nan"


def _majority_crop(instances: np.ndarray, n_crop: int) -> int:
    return int(np.argmax(np.bincount(instances, minlength=n_crop + 1)[1:n_crop + 1]))


# --- 1b. stem estimators -----------------------------------------------------------------
STEM_ESTIMATORS = ("image centroid", "footprint", "height-weighted", "crown top 15 %",
                   "crown top 30 %", "crown top 50 %", "crown 30 %, view-truncated",
                   "crown 50 % h^3, view-trunc.", "wavelet peak (canopy scale)")


def stem_estimators(scenes_per_cell: int, crops: list[str]) -> None:
    """Stem error (mm, on the fitted plane) of each estimator on the crops the pipeline
    (shipped classifier) found, per growth bin; plants cut by the view apart."""
    from cropsight.weeding import above_ground_map, preprocess_depth, segment_vegetation

    for crop in crops:
        pipe = WeedingPipeline(WeedingConfig(default_crop=crop),
                               colour_model=scene_colour_model(COLOUR_SCENES, crop, COLOUR_SEED))
        errs: dict[tuple[str, int, bool], list[float]] = {}
        for b in range(len(DAT_BINS)):
            for weather in WEATHERS:
                for s in evaluation_beds(crop, b, weather, scenes_per_cell):
                    fr, tr = s.render.to_frame(), s.truth
                    r = pipe.process(fr)
                    cloud = preprocess_depth(fr.depth, fr.camera, fr.color, pipe.config.preprocess)
                    seg = segment_vegetation(cloud, pipe.colour_model, pipe.config.segmentation)
                    if not r.plants or seg.ground is None or not seg.ground.ok:
                        continue
                    g, cam = seg.ground, fr.camera
                    T = g.T_ground_camera
                    n_crop = len(tr.plant_heights_m)
                    in_view = np.isfinite(tr.stem_pixels).all(axis=1)
                    truth = stems_to_ground(np.nan_to_num(tr.stem_pixels), cam, g)[:, :2]
                    hmap = above_ground_map(seg.height_m, seg.vegetation)
                    edge = pipe._view_edge(r.labels.shape)
                    pixel_m = g.camera_height_m / cam.fx
                    # top 30 % with the view's cut modelled (the default before
                    # stem_height_power), and the default: stem_top_share, stem_height_power
                    xcfg = pipe.config.extraction
                    trunc_g, _ = truncated_crown_stems(
                        r.labels, cloud.xyz, cloud.valid, len(r.plants), g, cam, 0.3,
                        *pipe._view_distance(r.labels.shape))
                    default_g, _ = truncated_crown_stems(
                        r.labels, cloud.xyz, cloud.valid, len(r.plants), g, cam,
                        xcfg.stem_top_share, *pipe._view_distance(r.labels.shape),
                        xcfg.stem_truncation_reach_sigmas,
                        height_power=xcfg.stem_height_power)
                    for p in r.crops:
                        m = r.labels == p.plant_id
                        j = _majority_crop(tr.plant_instances[m], n_crop)
                        if not in_view[j] or np.mean(tr.plant_instances[m] == j + 1) < 0.5:
                            continue
                        sel = m & cloud.valid
                        pt = cloud.xyz[sel].astype(np.float64)
                        gp = pt @ T[:3, :3].T + T[:3, 3]
                        w = pt[:, 2] ** 2
                        h = np.clip(gp[:, 2], 0, None)
                        rr, cc = np.nonzero(m)
                        est = {"image centroid": stems_to_ground(
                            np.array([[cc.mean(), rr.mean()]]), cam, g)[0, :2]}
                        for name, wt in (("footprint", w), ("height-weighted", w * h)):
                            est[name] = (gp[:, :2] * wt[:, None]).sum(0) / wt.sum()
                        for q in (15, 30, 50):
                            top = h >= np.quantile(h, 1 - q / 100)
                            est[f"crown top {q} %"] = (gp[top, :2] * w[top, None]).sum(0) / (
                                w[top].sum())
                        radius = cv2.minEnclosingCircle(gp[:, :2].astype(np.float32))[1]
                        resp = mexican_hat_responses(np.where(m, hmap, 0).astype(np.float32),
                                                     np.array([radius / pixel_m / math.sqrt(2)]))
                        v, u = np.unravel_index(np.argmax(np.where(m, resp[0], -np.inf)),
                                                m.shape)
                        est["crown 30 %, view-truncated"] = trunc_g[p.plant_id - 1, :2]
                        est["crown 50 % h^3, view-trunc."] = default_g[p.plant_id - 1, :2]
                        est["wavelet peak (canopy scale)"] = stems_to_ground(
                            np.array([[u, v]]), cam, g)[0, :2]
                        cut = bool((m & edge).any())
                        for name, e in est.items():
                            errs.setdefault((name, b, cut), []).append(
                                1e3 * float(np.hypot(*(e - truth[j]))))
        print(f"\n[{crop}] stem error (mm) by estimator on the detected crops, per DAT bin "
              "(plants not cut by the view), then all not cut / cut")
        print(f"{'estimator':<28}" + "".join(f"{lo:>4.0f}-{hi:<3.0f}" for lo, hi in DAT_BINS)
              + "  not cut    cut")
        for name in STEM_ESTIMATORS:
            row = [np.mean(errs.get((name, b, False), [np.nan])) for b in range(len(DAT_BINS))]
            inner = sum((errs.get((name, b, False), []) for b in range(len(DAT_BINS))), [])
            cut = sum((errs.get((name, b, True), []) for b in range(len(DAT_BINS))), [])
            print(f"{name:<28}" + "".join(f"{v:8.1f}" for v in row)
                  + f"  {np.mean(inner):7.1f} {np.mean(cut) if cut else float('nan'):6.1f}"
                  + f"  ({len(inner)} / {len(cut)} plants)")


# --- 1c. what limits the stems --------------------------------------------------------------
#: crown apex: the stem raised by this share of the plant height; "in view" / "beyond": more
#: than this share of the canopy radius inside / outside the view's edge
APEX_HEIGHT_SHARE = 0.9
APEX_MARGIN_RADII = 0.25


def stem_limits(scenes_per_cell: int, crops: list[str]) -> None:
    """Stem error (mm, on the fitted plane) of the default view-truncated crown stem when
    each crop's true visible pixels are its plant, by growth bin, whole / cut by the view,
    and the cut ones by where the crown apex lies relative to the view's edge."""
    from cropsight.synth.weeding import CROP_SHAPE
    from cropsight.weeding import preprocess_depth, segment_vegetation

    for crop in crops:
        pipe = WeedingPipeline(WeedingConfig(default_crop=crop),
                               colour_model=scene_colour_model(COLOUR_SCENES, crop, COLOUR_SEED))
        cfg = pipe.config.extraction
        errs: dict[tuple[int, bool], list[float]] = {}
        apex: dict[str, list[float]] = {}
        for b in range(len(DAT_BINS)):
            for weather in WEATHERS:
                for s in evaluation_beds(crop, b, weather, scenes_per_cell):
                    fr, tr = s.render.to_frame(), s.truth
                    cloud = preprocess_depth(fr.depth, fr.camera, fr.color, pipe.config.preprocess)
                    seg = segment_vegetation(cloud, pipe.colour_model, pipe.config.segmentation)
                    if seg.ground is None or not seg.ground.ok:
                        continue
                    g, cam = seg.ground, fr.camera
                    n_crop = len(tr.plant_heights_m)
                    inst = tr.plant_instances
                    lab = np.where((inst >= 1) & (inst <= n_crop), inst, 0).astype(np.int32)
                    in_view = np.isfinite(tr.stem_pixels).all(axis=1)
                    truth = stems_to_ground(np.nan_to_num(tr.stem_pixels), cam, g)[:, :2]
                    edge = pipe._view_edge(lab.shape)
                    floor = None
                    if cfg.stem_spread_from_whole:  # as the pipeline: σ ≥ the whole crops'
                        touches = np.zeros(n_crop + 1, bool)
                        touches[np.unique(lab[edge])] = True
                        cut_j = touches[1:]
                        spread = crown_spreads(lab, cloud.xyz, cloud.valid, n_crop, g,
                                               cfg.stem_top_share, cfg.stem_height_power)
                        ref = spread[~cut_j & np.isfinite(spread)]
                        if ref.size:
                            floor = np.where(cut_j, float(np.median(ref)), 0.0)
                    est, _ = truncated_crown_stems(
                        lab, cloud.xyz, cloud.valid, n_crop, g, cam, cfg.stem_top_share,
                        *pipe._view_distance(lab.shape), cfg.stem_truncation_reach_sigmas,
                        height_power=cfg.stem_height_power, spread_floor_m=floor)
                    T_camera_ground = np.linalg.inv(g.T_ground_camera)
                    pixel_m = g.camera_height_m / cam.fx
                    for j in range(n_crop):
                        m = lab == j + 1
                        if not in_view[j] or m.sum() * pixel_m**2 < cfg.min_component_area_m2:
                            continue
                        e = 1e3 * float(np.hypot(*(est[j, :2] - truth[j])))
                        cut = bool((m & edge).any())
                        errs.setdefault((b, cut), []).append(e)
                        if not cut:
                            continue
                        h = float(tr.plant_heights_m[j])
                        p = T_camera_ground @ np.array([*truth[j], APEX_HEIGHT_SHARE * h, 1.0])
                        u = cam.fx * p[0] / p[2] + cam.cx
                        v = cam.fy * p[1] / p[2] + cam.cy
                        inside_m = min(u, v, cam.width - 1 - u, cam.height - 1 - v) * (
                            p[2] / cam.fx)
                        reach = APEX_MARGIN_RADII * CROP_SHAPE[crop]["radius_per_height"] * h
                        where = ("in view" if inside_m > reach else
                                 "at the edge" if inside_m > -reach else "beyond the edge")
                        apex.setdefault(where, []).append(e)
        print(f"\n[{crop}] stem error (mm) of the view-truncated crown on the true crop "
              "pixels (no segmentation / grouping error), per DAT bin")
        print(f"{'plants':<28}" + "".join(f"{lo:>4.0f}-{hi:<3.0f}" for lo, hi in DAT_BINS)
              + "      all")
        for name, cut in (("whole", False), ("cut by the view", True)):
            row = [_mean(np.asarray(errs.get((b, cut), []))) for b in range(len(DAT_BINS))]
            pooled = sum((errs.get((b, cut), []) for b in range(len(DAT_BINS))), [])
            print(f"{name:<28}" + "".join(f"{v:>8}" for v in row)
                  + f" {_mean(np.asarray(pooled)):>8}  ({len(pooled)} plants)")
        pooled = sum(errs.values(), [])
        print(f"{'all':<28}" + " " * 8 * len(DAT_BINS) + f" {_mean(np.asarray(pooled)):>8}"
              f"  ({len(pooled)} plants)")
        for where in ("in view", "at the edge", "beyond the edge"):
            v = np.asarray(apex.get(where, []))
            print(f"  cut, crown apex {where:<16} {_mean(v):>6} mm ({v.size} plants)")


# --- 1d. tracked over a pass ---------------------------------------------------------------
def tracked_passes(scenes_per_cell: int, crops: list[str], frames: int, step_m: float) -> None:
    """Stem error (mm) of plants tracked over a pass (StemTracker): each evaluation bed's
    seed rendered as ``frames`` frames ``step_m`` apart (the seeds and growth stages of
    section 1; the bed is longer, so frame 0 is not section 1's bed), the camera's true
    pose as odometry; per true crop whose stem is in view in some frame, its crop track
    (one to one, within 0.1 m), against the per-frame stems of the same frames. Tracks
    seen whole at least once apart from those only ever cut by the view."""
    from scipy.optimize import linear_sum_assignment

    from cropsight.synth.weeding import WeedingSceneConfig, render_weeding_sequence
    from cropsight.weeding import StemTracker, ground_pose_in_world

    for crop in crops:
        pipe = WeedingPipeline(_planted(WeedingConfig(default_crop=crop)),
                               colour_model=scene_colour_model(COLOUR_SCENES, crop, COLOUR_SEED))
        rows: dict[str, dict[int, list[float]]] = {
            k: {} for k in ("per frame, frame 0", "per frame, all frames", "tracked, all",
                            "tracked, seen whole", "tracked, only cut")}
        for b, (lo, hi) in enumerate(DAT_BINS):
            for weather in WEATHERS:
                first = EVAL_SEED + (len(WEATHERS) * b + WEATHERS.index(weather)) * (
                    scenes_per_cell)
                for seed in range(first, first + scenes_per_cell):
                    dat = float(np.random.default_rng(seed).uniform(lo, hi))
                    seq = render_weeding_sequence(WeedingSceneConfig(
                        crop=crop, days_after_transplanting=dat, weather=weather),
                        frames=frames, step_m=step_m, seed=seed)
                    tracker = StemTracker(pipe.config.tracking,
                                          pipe.config.classifier.crop_threshold)
                    seen: set[int] = set()
                    for k, s in enumerate(seq):
                        fr = s.render.to_frame(t_s=0.1 * k)
                        r = pipe.process(fr)
                        sc = weeding_detection_scores(r, s.truth.plant_instances, s.truth,
                                                      fr.camera)
                        rows["per frame, all frames"].setdefault(b, []).extend(
                            sc.stem_errors_mm)
                        if k == 0:
                            rows["per frame, frame 0"].setdefault(b, []).extend(
                                sc.stem_errors_mm)
                        seen |= set(np.flatnonzero(
                            np.isfinite(s.truth.stem_pixels).all(axis=1)).tolist())
                        if r.T_ground_camera is not None:
                            tracker.update(r, ground_pose_in_world(
                                r, s.render.view.T_ground_camera))
                    tracker.flush()
                    tracks = [t for t in tracker.finished if t.is_crop]
                    if not tracks or not seen:
                        continue
                    truth = seq[0].truth.stem_positions_m[sorted(seen), :2]
                    est = np.array([t.stem_xy_m for t in tracks])
                    d = np.hypot(*(truth[:, None] - est[None]).transpose(2, 0, 1))
                    for i, j in zip(*linear_sum_assignment(d), strict=True):
                        if d[i, j] >= 0.1:
                            continue
                        e = 1e3 * float(d[i, j])
                        rows["tracked, all"].setdefault(b, []).append(e)
                        key = "tracked, seen whole" if tracks[j].whole_hits else (
                            "tracked, only cut")
                        rows[key].setdefault(b, []).append(e)
        print(f"\n[{crop}] stem error (mm) over passes of {frames} frames {step_m} m apart "
              f"({scenes_per_cell} beds per cell), per DAT bin")
        print(f"{'stems':<24}" + "".join(f"{lo:>4.0f}-{hi:<3.0f}" for lo, hi in DAT_BINS)
              + "      all")
        for name, per_bin in rows.items():
            pooled = np.asarray(sum(per_bin.values(), []))
            print(f"{name:<24}" + "".join(f"{_mean(np.asarray(per_bin.get(b, []))):>8}"
                                          for b in range(len(DAT_BINS)))
                  + f" {_mean(pooled):>8}  ({pooled.size})")


# --- 2. CWFID -----------------------------------------------------------------------------
def cwfid(folds: int) -> None:
    root = DATA / "cwfid-train"
    if not root.is_dir():
        print("CWFID not found, skipped")
        return
    imgs, vegs, annos = [], [], []
    for p in sorted((root / "images").glob("*_image.png")):
        imgs.append(cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB))
        vegs.append(cv2.imread(str(root / "masks" / p.name.replace("_image", "_mask")), 0) == 0)
        annos.append(cv2.cvtColor(cv2.imread(str(root / "annotations" / p.name.replace(
            "_image", "_annotation"))), cv2.COLOR_BGR2RGB))
    print(f"\nCWFID: {len(imgs)} images {imgs[0].shape[1]}x{imgs[0].shape[0]}; R == B in "
          f"{sum(identical_red_blue(i) for i in imgs)} of them (false-colour composite)")
    fold = np.arange(len(imgs)) % folds
    res = {"ExG + Otsu": [], "fixed raw ExG (CV-tuned)": [], "pixel classifier (CV)": []}
    raw = [2 * i[..., 1].astype(np.int16) - i[..., 0] - i[..., 2] for i in imgs]
    t_fit = t_pred = 0.0
    for k in range(folds):
        tr, te = np.flatnonzero(fold != k), np.flatnonzero(fold == k)
        ths = np.arange(0, 160, 2)
        best = max(ths, key=lambda t: np.mean([iou(raw[i] > t, vegs[i]) for i in tr]))
        t = time.perf_counter()
        clf = PixelVegetationClassifier(PixelClassifierConfig()).fit(
            [imgs[i] for i in tr], [vegs[i] for i in tr])
        t_fit += time.perf_counter() - t
        for i in te:
            res["ExG + Otsu"].append(iou(otsu_vegetation_mask(imgs[i]), vegs[i]))
            res["fixed raw ExG (CV-tuned)"].append(iou(raw[i] > best, vegs[i]))
            t = time.perf_counter()
            res["pixel classifier (CV)"].append(iou(clf.predict(imgs[i]), vegs[i]))
            t_pred += time.perf_counter() - t
    print(f"vegetation IoU, {folds}-fold CV over images (mean / min):")
    for name, v in res.items():
        print(f"  {name:<28} {np.mean(v):.3f} / {np.min(v):.3f}")
    print(f"  pixel classifier: fit {t_fit / folds:.1f} s per fold, predict "
          f"{1e3 * t_pred / len(imgs):.0f} ms per 1296x966 image")
    # crop / weed classification of the annotated plants
    X, y = [], []
    for img, anno in zip(imgs, annos, strict=True):
        for colour, is_crop in (((0, 255, 0), True), ((255, 0, 0), False)):
            mask = np.all(anno == colour, axis=2).astype(np.uint8)
            n, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
            for j in range(1, n):
                if stats[j, cv2.CC_STAT_AREA] < 50:
                    continue
                X.append(_mask_features(img, lab == j))
                y.append(is_crop)
    X, y = np.asarray(X), np.asarray(y)
    print(f"\nCWFID crop/weed: {len(y)} annotated plants ({int(y.sum())} crop), "
          "10-fold CV on 2D shape + colour features")
    rows = compare_classifiers(X, y, ClassifierConfig(cv_folds=10))
    print(format_comparison(rows))
    for r in rows:
        print(f"  {r.model:<9} accuracy {100 * (1 - r.cv_error_ratio):5.1f}%  crop recall "
              f"{100 * r.crop_recall_ratio:5.1f}%  weed recall {100 * r.weed_recall_ratio:5.1f}%")


def _mask_features(rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Area, perimeter, roundness, rectangularity, aspect, solidity, mean chromatic g, ExG."""
    m = mask.astype(np.uint8)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(contours, key=cv2.contourArea)
    area = float(m.sum())
    perim = cv2.arcLength(c, True)
    (_, _), (w, h), _ = cv2.minAreaRect(c)
    hull = cv2.contourArea(cv2.convexHull(c))
    px = rgb[mask].astype(float)
    s = px.sum(1) + 1e-6
    g = px[:, 1] / s
    return np.array([math.log(area), perim / math.sqrt(area), 4 * math.pi * area / perim**2,
                     area / max(w * h, 1), max(w, h) / max(min(w, h), 1), area / max(hull, 1),
                     g.mean(), (2 * g - px[:, 0] / s - px[:, 2] / s).mean()])


# --- 3. PEESE -----------------------------------------------------------------------------
def peese(out: Path, docs: Path | None = None) -> None:
    root = DATA / "peese-lettuce-rgbd"
    if not root.is_dir():
        print("PEESE not found, skipped")
        return
    out.mkdir(parents=True, exist_ok=True)
    cam = Intrinsics(385.0, 385.0, 319.5, 239.5, 640, 480)
    base = WeedingConfig(extract_leaves=True)
    # RealSense at ~2.1 m: no Kinect corner noise (no usable-area circle); depth σ is
    # centimetres there, so the vegetation threshold is raised to 25 mm. Red lettuce covers a
    # third of the bed and the colour model calls it ground, so the first plane runs through
    # its tops: the ground is refitted on each tile's lowest points (lower envelope), and
    # fusion is used throughout (auto's roughness test is fooled by the same plants)
    cfg = base.replace(preprocess=base.preprocess.replace(use_usable_area=False).model_dump(),
                       segmentation=base.segmentation.replace(
                           height_threshold_m=0.025, lower_envelope=True,
                           mode="fusion").model_dump())
    pipe = WeedingPipeline(cfg)
    print("\nPEESE lettuce (fx = fy = 385 px, centred principal point ASSUMED):")
    for p in sorted((root / "rgb").glob("*.png")):
        rgb = cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB)
        d = cv2.imread(str(root / "depth" / p.name.replace("image_", "depthimg_")),
                       cv2.IMREAD_UNCHANGED)
        r = pipe.process(Frame(0.0, cam, color=rgb, depth=depth_mm_u16_to_m(d)))
        big = [q for q in r.plants if q.canopy_height_m > 0.03 and q.area_m2 > 2e-3]
        print(f"  {p.name}: ok={r.ok} mode={r.segmentation_mode} camera {r.camera_height_m:.3f} m"
              f" above the fitted bed, {len(r.plants)} plants ({len(big)} taller than 30 mm and "
              f"over 20 cm²), {1e3 * r.process_time_s:.0f} ms {r.reason}")
        over = draw_weeding_overlay(rgb, r)
        cv2.imwrite(str(out / f"peese_{p.stem}.png"),
                    cv2.cvtColor(np.concatenate([rgb, over], axis=1), cv2.COLOR_RGB2BGR))
        if docs is not None:  # small copies for the README: overlay at 480x360, 128 colours
            from PIL import Image

            docs.mkdir(parents=True, exist_ok=True)
            small = cv2.resize(over, (480, 360), interpolation=cv2.INTER_AREA)
            Image.fromarray(small).quantize(128).save(
                docs / f"weeding_peese_{p.stem.replace('image_', '')}.png", optimize=True)
    print(f"  overlays in {out}" + (f" and {docs}" if docs is not None else ""))


# --- 4. speed -----------------------------------------------------------------------------
def speed(repeats: int) -> None:
    from cropsight.synth.weeding import WeedingSceneConfig, render_weeding

    s = render_weeding(WeedingSceneConfig(crop="lettuce", days_after_transplanting=15), seed=7)
    frame = s.render.to_frame()
    print(f"\nspeed on one {frame.color.shape[1]}x{frame.color.shape[0]} frame, median of "
          f"{repeats} (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores):")
    for leaves, crop in ((False, None), (False, "lettuce"), (True, None)):
        pipe = WeedingPipeline(_planted(WeedingConfig(extract_leaves=leaves,
                                                      default_crop=crop)))
        pipe.process(frame)
        ts, cpu = [], []
        for _ in range(repeats):
            c = time.process_time()
            ts.append(pipe.process(frame).process_time_s)
            cpu.append(time.process_time() - c)
        what = "with leaves/veins" if leaves else (
            "canopy + default classifier" if crop else "canopy only")
        print(f"  ours end to end ({what}): {1e3 * np.median(ts):.1f} ms wall, "
              f"{1e3 * np.median(cpu):.1f} ms CPU")
    hmap = np.random.default_rng(0).random(frame.depth.shape).astype(np.float32) * 0.1
    scales = np.array([0.02, 0.03, 0.045, 0.065, 0.09, 0.13]) / math.sqrt(2) / 0.002
    t = time.perf_counter()
    for _ in range(repeats):
        ours = mexican_hat_responses(hmap, scales)
    ours_t = (time.perf_counter() - t) / repeats
    t = time.perf_counter()
    peer = []
    for s_px in scales:
        r = int(math.ceil(4 * s_px))
        yy, xx = np.mgrid[-r:r + 1, -r:r + 1].astype(np.float32)
        q = (xx**2 + yy**2) / s_px**2
        kern = (2 - q) * np.exp(-q / 2) / s_px**2 / (2 * math.pi)
        peer.append(cv2.filter2D(hmap, -1, kern, borderType=cv2.BORDER_CONSTANT))
    peer_t = time.perf_counter() - t
    diff = max(float(np.abs(o - p)[40:-40, 40:-40].max()) for o, p in zip(ours, peer,
               strict=True))
    print(f"  Mexican hat, 6 scales, full resolution: ours (analytic spectrum FFT) "
          f"{1e3 * ours_t:.1f} ms, peer (direct cv2.filter2D) {1e3 * peer_t:.1f} ms, "
          f"ratio {peer_t / ours_t:.1f}x; max |difference| {diff:.2e} m")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes-per-cell", type=int, default=2)
    ap.add_argument("--train-scenes", type=int, default=15)
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--skip", default="")
    ap.add_argument("--crops", default="lettuce,broccoli")
    ap.add_argument("--out", type=Path, default=Path("/tmp/cropsight-bench-weeding"))
    ap.add_argument("--docs", type=Path, default=None,
                    help="PEESE: also write small overlay PNGs there (e.g. docs)")
    ap.add_argument("--default-model", action="store_true",
                    help="synthetic beds: classify with the shipped default model")
    ap.add_argument("--stem-from", default=None,
                    help="synthetic beds with --default-model: override extraction.stem_from")
    ap.add_argument("--crown-regroup", choices=("on", "off"), default=None,
                    help="synthetic beds with --default-model: override extraction.crown_regroup")
    ap.add_argument("--stem-truncation", choices=("on", "off"), default=None,
                    help="synthetic beds with --default-model: override "
                    "extraction.stem_view_truncation (crowns cut by the view)")
    ap.add_argument("--rows", action="store_true",
                    help="synthetic beds with --default-model: planting-row prior on")
    ap.add_argument("--plant-spacing", default="0.3",
                    help="the beds' planting distance given to the pipeline, m (synth, "
                         "tracked, speed), or none")
    ap.add_argument("--crop-spacing", type=float, default=None,
                    help="synthetic beds with --default-model: extraction.crop_spacing_m")
    ap.add_argument("--pass-frames", type=int, default=5,
                    help="tracked section: frames per pass over each bed")
    ap.add_argument("--pass-step", type=float, default=0.1,
                    help="tracked section: travel between the frames of a pass, m")
    a = ap.parse_args()
    global PLANT_SPACING_M
    PLANT_SPACING_M = None if a.plant_spacing.lower() == "none" else float(a.plant_spacing)
    skip = set(a.skip.split(","))
    if "speed" not in skip:
        speed(a.repeats)
    if "cwfid" not in skip:
        cwfid(a.folds)
    if "peese" not in skip:
        peese(a.out, a.docs)
    if "stems" not in skip:
        stem_estimators(a.scenes_per_cell, a.crops.split(","))
    if "limits" not in skip:
        stem_limits(a.scenes_per_cell, a.crops.split(","))
    if "tracked" not in skip:
        tracked_passes(a.scenes_per_cell, a.crops.split(","), a.pass_frames, a.pass_step)
    if "synth" not in skip:
        synthetic(a.scenes_per_cell, a.train_scenes, a.crops.split(","), a.default_model,
                  a.stem_from, None if a.crown_regroup is None else a.crown_regroup == "on",
                  a.rows, a.crop_spacing,
                  None if a.stem_truncation is None else a.stem_truncation == "on")


if __name__ == "__main__":
    main()
