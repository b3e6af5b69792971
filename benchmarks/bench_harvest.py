"""Harvest step on 960×540 synthetic frames: accuracy set, per-stage speed, naive peer ratio.

Frames: seeds 20000+ (distinct from the tests' 31/32 and the default model's 910000+),
random light, crop colour, lodging, cut edge and attitude jitter (pitch 18 ± 3°, roll
± 2.5°). Depth: SGBM ("fast" preset) on the rendered pair, not GT. Prints superpixel F1
(unharvested positive, majority labels), route angle / offset error, mean |height error|
per 10 cm ROI cell vs the GT mean canopy top (from a cold start on every frame, carried over
the run — the terrain slope is tracked over the run —, and against the level plane without
the terrain slope), lodging share error per state, the same with the IMU correction off,
and timings (disparity given / SGBM included; the first frame is a
warm-up and is left out of the medians).

Lodging shares are scored for four sources of the upright height H: on-line from a cold
start on every frame (one frame alone: a view that is all inclined or all lodged has no
upright cell to learn from), on-line carried over the run (one HarvestState for all
frames, as on a machine), configured at the field's nominal 1.05 m (001_ measures H by
hand), and the scene's drawn H (an oracle, to separate H errors from surface errors).

The naive peer of 000_ (scikit-image SLIC at 960×540, a per-superpixel Python feature
loop, scikit-learn AdaBoost 15 × depth 15 trained the same way on naive features of 8
synthetic scenes, seeds 910000+) runs on every ``--peer-every``-th frame of the same run;
the ratio of medians is printed.

Run: python benchmarks/bench_harvest.py [--frames N] [--peer-every K]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import cv2
import numpy as np

from cropsight.depth import match_stereo
from cropsight.harvest import HarvestConfig, HarvestState, default_model, process
from cropsight.harvest.default_model import random_scene_config, scene_mask
from cropsight.harvest.segmentation import segment, superpixel_majority_labels
from cropsight.harvest.truth import truth_on_grid, truth_shares
from cropsight.synth import render_harvest
from cropsight.vision.boosting import make_boosted_trees

sys.path.insert(0, os.path.dirname(__file__))
from bench_harvest_segmentation import peer_segment, peer_training_features  # noqa: E402

FIRST_SEED = 20_000
PEER_TRAIN_SEED, PEER_TRAIN_SCENES = 910_000, 8
NOMINAL_H_M = 1.05
STATES = ("upright_ratio", "inclined_ratio", "lodged_ratio")
H_MODES = ("on-line, cold start per frame", "on-line, carried over the run",
           f"configured {NOMINAL_H_M} m (nominal)", "scene's drawn H (oracle)")


def evaluate(res, sample, cfg):
    t = sample.truth
    out = {}
    if res.route["ok"]:
        x_true = t.route_offset_m + np.tan(np.radians(t.route_angle_deg)) * cfg.route.reference_y_m
        out["angle"] = abs(res.route["ground_angle_deg"] - t.route_angle_deg)
        out["offset"] = abs(res.route["ground_offset_m"] - x_true)
    g = res.grid
    if g is not None and g.ok:
        gt_h, gt_s = truth_on_grid(sample, g.origin_xy_m, g.cell_m, g.shape)
        cells = g.valid & (gt_s > 0)
        if cells.any():
            out["height"] = float(np.mean(np.abs(g.mean_m - gt_h)[cells]))
            out["height_bias"] = float(np.mean((g.mean_m - gt_h)[cells]))
        if res.lodging.get("ok") and cells.any():
            ts = truth_shares(gt_s, cells)
            est = {k: float(np.mean(res.states[cells] == i + 1)) for i, k in enumerate(STATES)}
            out["shares"] = [abs(est[k] - ts[k]) for k in STATES]
    return out


def superpixel_counts(model, image, labels_gt):
    seg = segment(image, model.classifier, model.segmentation)
    mask = cv2.resize(scene_mask(labels_gt), seg.labels.shape[::-1],
                      interpolation=cv2.INTER_NEAREST)
    y = superpixel_majority_labels(seg.labels, mask, model.segmentation)
    k = y >= 0
    pred, truth = seg.classes[k] != 0, y[k] == 1
    return np.array([(pred & truth).sum(), (pred & ~truth).sum(), (~pred & truth).sum()])


def f1_of(c):
    return 2 * c[0] / max(2 * c[0] + c[1] + c[2], 1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--peer-every", type=int, default=5)
    args = ap.parse_args()
    n = args.frames
    model = default_model()
    print(f"model: {model.metadata.get('trained_on')}; selected "
          f"{model.report.selected if model.report else '?'}; "
          f"{model.metadata.get('estimators_fitted_count')} trees fitted")
    cfg = HarvestConfig()
    cfg_noimu = cfg.replace(mount=cfg.mount.replace(use_imu=False))
    cfg_level = cfg.replace(height=cfg.height.replace(terrain_slope=False))
    cfg_nominal = cfg.replace(lodging=cfg.lodging.replace(upright_height_m=NOMINAL_H_M))
    run_state = HarvestState(cfg, model)

    print("training the naive peer ...", flush=True)
    xs, ys = peer_training_features(
        [render_harvest(random_scene_config(np.random.default_rng(s), 960), seed=s)
         for s in range(PEER_TRAIN_SEED, PEER_TRAIN_SEED + PEER_TRAIN_SCENES)], cfg.segmentation)
    peer_clf = make_boosted_trees(15, 15, 0).fit(xs, ys)

    acc = {"on": [], "off": [], "warm": [], "level": []}
    shares = {m: [] for m in H_MODES}
    ours_counts, peer_counts = np.zeros(3, int), np.zeros(3, int)
    t_given, t_sgbm, t_seg, t_peer, t_ours_same = [], [], [], [], []
    stages: dict[str, list[float]] = {}
    for i in range(n):
        seed = FIRST_SEED + i
        sc = random_scene_config(np.random.default_rng(seed), 960)
        sample = render_harvest(sc, seed=seed)
        frame = sample.render.to_frame(float(i))
        res_sgbm = process(frame, HarvestState(cfg, model), cfg)  # SGBM inside
        disp = match_stereo(frame.left, frame.right, cfg.height.stereo_preset,
                            rig=frame.camera).disparity.astype(np.float32)
        res_given = process(frame, HarvestState(cfg, model), cfg, disparity=disp)
        if i > 0:
            for key, value in res_given.timings.items():
                stages.setdefault(key, []).append(value)
            t_sgbm.append(res_sgbm.timings["total_s"])
            t_given.append(res_given.timings["total_s"])
            t_seg.append(res_given.timings["segmentation_s"])
        on = evaluate(res_sgbm, sample, cfg)
        acc["on"].append(on)
        acc["off"].append(evaluate(process(frame, HarvestState(cfg_noimu, model), cfg_noimu,
                                           disparity=disp), sample, cfg_noimu))
        known = cfg.replace(lodging=cfg.lodging.replace(
            upright_height_m=sample.truth.canopy_height_drawn_m))
        runs = (on, evaluate(process(frame, run_state, cfg, disparity=disp), sample, cfg),
                evaluate(process(frame, HarvestState(cfg_nominal, model), cfg_nominal,
                                 disparity=disp), sample, cfg_nominal),
                evaluate(process(frame, HarvestState(known, model), known, disparity=disp),
                         sample, known))
        acc["warm"].append(runs[1])
        acc["level"].append(evaluate(process(frame, HarvestState(cfg_level, model), cfg_level,
                                             disparity=disp), sample, cfg_level))
        for mode, r in zip(H_MODES, runs, strict=True):
            if "shares" in r:
                shares[mode].append(r["shares"])
        ours_counts += superpixel_counts(model, frame.left, sample.render.labels)
        if i % args.peer_every == 0:
            t0 = time.perf_counter()
            labels, pred = peer_segment(frame.left, peer_clf)
            t_peer.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            segment(frame.left, model.classifier, model.segmentation)
            t_ours_same.append(time.perf_counter() - t0)
            truth = superpixel_majority_labels(labels, scene_mask(sample.render.labels),
                                               cfg.segmentation)
            k = truth >= 0
            p, t = pred[k] == 1, truth[k] == 1
            peer_counts += [(p & t).sum(), (p & ~t).sum(), (~p & t).sum()]
        route = (f"angle err {on['angle']:.2f} deg, offset err {100 * on['offset']:.1f} cm"
                 if "angle" in on else f"no route ({res_sgbm.route['reason']})")
        print(f"  frame {i}: {route}, height err {100 * on.get('height', np.nan):.1f} cm",
              flush=True)

    print(f"frames {n} (960x540, seeds {FIRST_SEED}..{FIRST_SEED + n - 1}, SGBM depth); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"superpixel F1 (unharvested +): ours {f1_of(ours_counts):.3f} "
          f"(000_: 0.896; target 0.93); naive peer {f1_of(peer_counts):.3f} "
          f"on {len(t_peer)} frames")
    for key, label in (("on", "IMU correction on, cold start"),
                       ("warm", "IMU correction on, state carried over the run"),
                       ("level", "IMU correction on, cold, level reference (no terrain slope)"),
                       ("off", "IMU correction off, cold start")):
        rows = acc[key]
        ang = [r["angle"] for r in rows if "angle" in r]
        off = [r["offset"] for r in rows if "offset" in r]
        hgt = [r["height"] for r in rows if "height" in r]
        bias = [r["height_bias"] for r in rows if "height_bias" in r]
        print(f"[{label}] route found {len(ang)}/{n}: angle err mean {np.mean(ang):.2f} deg "
              f"(target 1.0), offset err mean {100 * np.mean(off):.1f} cm (target 5)")
        print(f"[{label}] height err mean {100 * np.mean(hgt):.1f} cm (bias "
              f"{100 * np.mean(bias):+.1f} cm) over {len(hgt)} frames (target 3 cm)")
    for mode in H_MODES:
        sh = np.array(shares[mode]).reshape(-1, 3)
        print(f"[IMU on, H {mode}] share err mean (upright, inclined, lodged) "
              f"{np.round(100 * sh.mean(axis=0), 1).tolist()} points over {sh.shape[0]} "
              "frames (target 5)")
    print(f"time per frame (medians of {len(t_given)} warm frames): segmentation "
          f"{1e3 * np.median(t_seg):.0f} ms (target 40), whole step disparity given "
          f"{1e3 * np.median(t_given):.0f} ms (target 80), with SGBM "
          f"{1e3 * np.median(t_sgbm):.0f} ms (target 150)")
    print("  stages, disparity given (median ms): " + ", ".join(
        f"{k.removesuffix('_s')} {1e3 * np.median(v):.1f}" for k, v in stages.items()))
    ours_ms, peer_ms = 1e3 * np.median(t_ours_same), 1e3 * np.median(t_peer)
    print(f"segmentation, same {len(t_peer)} frames: ours {ours_ms:.0f} ms, naive peer "
          f"(skimage SLIC + per-segment loop + sklearn AdaBoost) {peer_ms:.0f} ms, "
          f"ratio peer/ours {peer_ms / ours_ms:.1f}x")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"bench wall time {time.perf_counter() - t0:.0f} s")
