"""Harvest step on 960×540 synthetic frames: accuracy set, per-stage speed, naive peer ratio.

Frames: :func:`cropsight.eval.bench.scene_frame` ("harvest", seeds 20000+, default setting)
— the one scene definition ``cropsight bench harvest`` uses too (there: seeds 50000+), so
the two differ only in their seeds: random light, crop colour, lodging, cut edge, camera
attitude (pitch 18 ± 3°, roll ± 2.5°) and the vehicle's pitch/roll bumps with a noisy IMU.
Every frame is an independent scene, processed from a cold start (a fresh HarvestState):
nothing learnt on one scene is carried to another. Scored with
:func:`cropsight.eval.scoring.harvest_errors` (the scorer of ``cropsight bench``): route
angle / offset error in the ground frame at the true pose, mean |height error| per 10 cm
ROI cell against the GT mean canopy top, lodging share error per state over the same cells.

Depth: SGBM inside ``process`` (``HarvestConfig.height.stereo_scale``) for the headline;
the variants (IMU correction off, level reference without the terrain slope, upright
height H configured / oracle) run with a full-resolution SGBM disparity given, as a camera
that outputs disparity would; the cold run is repeated on it to show what the matching
scale costs.

Within-recording figures: ``--recordings`` synthetic recordings (seeds 21000+, the same
scene definition) of ``--recording-frames`` consecutive frames of one field each (the
vehicle driving on at 1 m/s, 10 Hz): one HarvestState per recording, so the terrain slope
and the upright height are carried over that recording's frames only; the same frames
from a cold start are printed beside them.

Lodging shares are scored for the sources of the upright height H: on-line from a cold
start (one frame alone: a view that is all inclined or all lodged has no upright cell to
learn from), configured at the field's nominal 1.05 m (001_ measures H by hand), and the
scene's drawn H (an oracle, to separate H errors from surface errors).

The naive peer of 000_ (scikit-image SLIC at 960×540, a per-superpixel Python feature
loop, scikit-learn AdaBoost 15 × depth 15 trained the same way on naive features of 8
synthetic scenes, seeds 910000+) runs on every ``--peer-every``-th frame of the same run,
interleaved with ours on the same frame; the ratio of medians is printed, wall and CPU
(``time.process_time``) time. ``--bench-set`` also scores superpixel F1 on ``cropsight
bench harvest``'s default set (seeds 50000+, 20 frames, from its cache).

Run: python benchmarks/bench_harvest.py [--frames N] [--peer-every K] [--recordings R]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import cv2
import numpy as np

from cropsight.depth import match_stereo
from cropsight.eval.bench import bench_set, scene_frame
from cropsight.eval.scoring import HARVEST_STATES, harvest_errors
from cropsight.harvest import HarvestConfig, HarvestState, default_model, process
from cropsight.harvest.default_model import random_scene_config, scene_mask
from cropsight.harvest.segmentation import segment, superpixel_majority_labels
from cropsight.synth import render_harvest
from cropsight.vision.boosting import make_boosted_trees

sys.path.insert(0, os.path.dirname(__file__))
from bench_harvest_segmentation import peer_segment, peer_training_features  # noqa: E402

FIRST_SEED = 20_000
RECORDING_FIRST_SEED = 21_000
PEER_TRAIN_SEED, PEER_TRAIN_SCENES = 910_000, 8
NOMINAL_H_M = 1.05
H_MODES = ("on-line, cold start", f"configured {NOMINAL_H_M} m (nominal)",
           "scene's drawn H (oracle)")


def score(res, item, cfg) -> dict[str, float]:
    """harvest_errors of one result (NaN where the frame gave no route / grid)."""
    return harvest_errors(res.to_dict(), item.truth, item.T_ground_camera, config=cfg,
                          grid=res.grid, states=res.states if res.lodging.get("ok") else None)


def superpixel_counts(model, image, labels_gt):
    """(TP, FP, FN) of the superpixel classes, unharvested positive, GT majority labels."""
    seg = segment(image, model.classifier, model.segmentation)
    mask = cv2.resize(scene_mask(labels_gt), seg.labels.shape[::-1],
                      interpolation=cv2.INTER_NEAREST)
    y = superpixel_majority_labels(seg.labels, mask, model.segmentation)
    k = y >= 0
    pred, truth = seg.classes[k] != 0, y[k] == 1
    return np.array([(pred & truth).sum(), (pred & ~truth).sum(), (~pred & truth).sum()])


def f1_of(c):
    return 2 * c[0] / max(2 * c[0] + c[1] + c[2], 1)


def timed(fn):
    """(result, wall s, CPU s) of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def summary(rows: list[dict[str, float]], label: str, n: int) -> None:
    """Print route / height / share means of scored rows."""
    def col(key):
        a = np.array([r[key] for r in rows], np.float64)
        return a[np.isfinite(a)]

    ang, off, hgt, bias = (col(k) for k in ("route_angle_error_deg", "route_offset_error_m",
                                            "cell_height_error_m", "cell_height_bias_m"))
    sh = np.array([[r[f"{k}_share_error_ratio"] for k in HARVEST_STATES] for r in rows])
    sh = sh[np.isfinite(sh).all(axis=1)]
    print(f"[{label}] route found {ang.size}/{n}: angle err mean {np.mean(ang):.2f} deg "
          f"(target 1.0), offset err mean {100 * np.mean(off):.1f} cm (target 5)")
    print(f"[{label}] height err mean {100 * np.mean(hgt):.2f} cm (bias "
          f"{100 * np.mean(bias):+.2f} cm) over {hgt.size} frames (target 3 cm); share err "
          f"mean (upright, inclined, lodged) {np.round(100 * sh.mean(axis=0), 1).tolist()} "
          f"points over {sh.shape[0]} frames (target 5)")


def recordings(model, cfg, count: int, frames: int) -> None:
    """Within-recording (state carried over one field's frames) vs cold, same frames."""
    warm, cold = [], []
    for r in range(count):
        items = scene_frame("harvest", RECORDING_FIRST_SEED + r, frames=frames)
        state = HarvestState(cfg, model)
        for item in items:
            warm.append(score(process(item.frame, state, cfg), item, cfg))
            cold.append(score(process(item.frame, HarvestState(cfg, model), cfg), item, cfg))
    n = count * frames
    print(f"recordings: {count} x {frames} consecutive frames (seeds {RECORDING_FIRST_SEED}.."
          f"{RECORDING_FIRST_SEED + count - 1}, SGBM inside process)")
    summary(warm, "recording, state carried over its frames", n)
    summary(cold, "recording, same frames, cold start each", n)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--peer-every", type=int, default=5)
    ap.add_argument("--recordings", type=int, default=5)
    ap.add_argument("--recording-frames", type=int, default=10)
    ap.add_argument("--bench-set", action="store_true",
                    help="also score superpixel F1 on cropsight bench's default set")
    args = ap.parse_args()
    n = args.frames
    model = default_model()
    print(f"model: {model.metadata.get('trained_on')}; selected "
          f"{model.report.selected if model.report else '?'}; "
          f"{model.metadata.get('estimators_fitted_count')} trees fitted")
    cfg = HarvestConfig()
    variants = {
        "IMU on, cold, full-resolution SGBM disparity given": cfg,
        "IMU correction off, cold, disparity given": cfg.replace(
            mount=cfg.mount.replace(use_imu=False)),
        "IMU on, cold, level reference (no terrain slope), disparity given": cfg.replace(
            height=cfg.height.replace(terrain_slope=False)),
    }
    cfg_nominal = cfg.replace(lodging=cfg.lodging.replace(upright_height_m=NOMINAL_H_M))

    print("training the naive peer ...", flush=True)
    xs, ys = peer_training_features(
        [render_harvest(random_scene_config(np.random.default_rng(s), 960), seed=s)
         for s in range(PEER_TRAIN_SEED, PEER_TRAIN_SEED + PEER_TRAIN_SCENES)], cfg.segmentation)
    peer_clf = make_boosted_trees(15, 15, 0).fit(xs, ys)

    head: list[dict[str, float]] = []
    acc: dict[str, list[dict[str, float]]] = {k: [] for k in variants}
    shares: dict[str, list[dict[str, float]]] = {m: [] for m in H_MODES}
    ours_counts, peer_counts = np.zeros(3, int), np.zeros(3, int)
    times: dict[str, list[float]] = {}
    stages: dict[str, list[float]] = {}

    def keep_time(key, wall, cpu):
        times.setdefault(key + " wall", []).append(wall)
        times.setdefault(key + " cpu", []).append(cpu)

    for i in range(n):
        item = scene_frame("harvest", FIRST_SEED + i)
        frame = item.frame
        res_sgbm, w_sgbm, c_sgbm = timed(lambda f=frame: process(f, HarvestState(cfg, model),
                                                                 cfg))
        disp = match_stereo(frame.left, frame.right, cfg.height.stereo_preset,
                            rig=frame.camera).disparity.astype(np.float32)
        res_given, w_given, c_given = timed(
            lambda f=frame, d=disp: process(f, HarvestState(cfg, model), cfg, disparity=d))
        _, w_seg, c_seg = timed(lambda f=frame: segment(f.left, model.classifier,
                                                        model.segmentation))
        if i > 0:  # the first frame warms caches up
            keep_time("step, SGBM inside", w_sgbm, c_sgbm)
            keep_time("step, disparity given", w_given, c_given)
            keep_time("segmentation", w_seg, c_seg)
            for key, value in res_given.timings.items():
                stages.setdefault(key, []).append(value)
        on = score(res_sgbm, item, cfg)
        head.append(on)
        for key, vcfg in variants.items():
            res = res_given if vcfg is cfg else process(frame, HarvestState(vcfg, model), vcfg,
                                                        disparity=disp)
            acc[key].append(score(res, item, vcfg))
        known = cfg.replace(lodging=cfg.lodging.replace(
            upright_height_m=float(item.truth["canopy_height_drawn_m"])))
        shares[H_MODES[0]].append(on)
        for mode, mcfg in zip(H_MODES[1:], (cfg_nominal, known), strict=True):
            shares[mode].append(score(process(frame, HarvestState(mcfg, model), mcfg,
                                              disparity=disp), item, mcfg))
        ours_counts += superpixel_counts(model, frame.left, item.labels)
        if i % args.peer_every == 0:  # interleaved: ours then the peer on the same frame
            _, w, c = timed(lambda f=frame: segment(f.left, model.classifier,
                                                    model.segmentation))
            keep_time("segmentation, peer frames", w, c)
            (labels, pred), w, c = timed(lambda f=frame: peer_segment(f.left, peer_clf))
            keep_time("peer segmentation", w, c)
            truth = superpixel_majority_labels(labels, scene_mask(item.labels), cfg.segmentation)
            k = truth >= 0
            p, t = pred[k] == 1, truth[k] == 1
            peer_counts += [(p & t).sum(), (p & ~t).sum(), (~p & t).sum()]
        route = (f"angle err {on['route_angle_error_deg']:.2f} deg, offset err "
                 f"{100 * on['route_offset_error_m']:.1f} cm"
                 if np.isfinite(on["route_angle_error_deg"])
                 else f"no route ({res_sgbm.route['reason']})")
        print(f"  frame {i}: {route}, height err {100 * on['cell_height_error_m']:.1f} cm",
              flush=True)

    print(f"frames {n} (960x540, seeds {FIRST_SEED}..{FIRST_SEED + n - 1}, independent "
          f"scenes, cold start each); load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")
    peer_frames = len(times.get("peer segmentation wall", []))
    print(f"superpixel F1 (unharvested +): ours {f1_of(ours_counts):.3f} "
          f"(000_: 0.896; target 0.93); naive peer {f1_of(peer_counts):.3f} "
          f"on {peer_frames} frames")
    if args.bench_set:
        counts = np.zeros(3, int)
        for item in bench_set("harvest", "default", 20):
            counts += superpixel_counts(model, item.frame.left, item.labels)
        print(f"superpixel F1 on cropsight bench harvest's default set (seeds 50000..50019): "
              f"{f1_of(counts):.3f}")
    summary(head, f"IMU on, cold, SGBM at scale {cfg.height.stereo_scale:g} inside process", n)
    for key, rows in acc.items():
        summary(rows, key, n)
    for mode in H_MODES:
        sh = np.array([[r[f"{k}_share_error_ratio"] for k in HARVEST_STATES]
                       for r in shares[mode]])
        sh = sh[np.isfinite(sh).all(axis=1)]
        print(f"[IMU on, H {mode}] share err mean (upright, inclined, lodged) "
              f"{np.round(100 * sh.mean(axis=0), 1).tolist()} points over {sh.shape[0]} "
              "frames (target 5)")
    if args.recordings > 0:
        recordings(model, cfg, args.recordings, args.recording_frames)
    med = {k: 1e3 * float(np.median(v)) for k, v in times.items()}
    print(f"time per frame, medians of {len(times['segmentation wall'])} frames (wall / CPU "
          f"ms; the machine is shared and loaded, wall is noisy):")
    for key, target in (("segmentation", 40), ("step, disparity given", 80),
                        ("step, SGBM inside", 150)):
        print(f"  {key}: {med[key + ' wall']:.0f} / {med[key + ' cpu']:.0f} ms "
              f"(target {target})")
    print("  stages, disparity given (median wall ms): " + ", ".join(
        f"{k.removesuffix('_s')} {1e3 * np.median(v):.1f}" for k, v in stages.items()))
    o_w, o_c = med["segmentation, peer frames wall"], med["segmentation, peer frames cpu"]
    p_w, p_c = med["peer segmentation wall"], med["peer segmentation cpu"]
    print(f"segmentation, same {peer_frames} frames interleaved: ours {o_w:.0f} / {o_c:.0f} "
          f"ms, naive peer (skimage SLIC + per-segment loop + sklearn AdaBoost) {p_w:.0f} / "
          f"{p_c:.0f} ms (wall / CPU); ratio peer/ours {p_w / o_w:.1f}x wall, "
          f"{p_c / o_c:.1f}x CPU")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"bench wall time {time.perf_counter() - t0:.0f} s")
