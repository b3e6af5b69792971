"""Closed-loop crop-row following (002_ §4): six runs each on S and O rows.

Each run drives 002_'s robot (107 × 82.3 cm, differential drive, 0.4 m/s, 5 Hz frames)
through its own synthetic field (seeds ``SEEDS``, distinct from the test seeds 0-11),
rendering 320×240 RGB-D frames (exact depth) and steering with the rows stage's pure
pursuit (goal point on the fitted centre curve). Printed per run and pooled: max / mean /
SD of |e|, SD of e, mean steering error against pure pursuit with its goal on the true
path, and the mean |measured − true| of e and ψ (at the robot centre, ~1 m behind the
nearest ground the camera sees: extrapolations the steering does not use).

Targets (issue 6): |e| ≤ 10 cm at every step, mean |e| ≤ 2.5 cm, SD ≤ 2 cm, steering
error ≤ 0.7° mean; 002_ reported 3.85 / 3.00 cm mean and 2.44 / 1.92 cm SD (O / S).

    python benchmarks/bench_closedloop.py [--steps-s 100] [--steps-o 160] [--sensor rgbd]
                                          [--camera-forward 0.535] [--lookahead 1.0]
                                          [--pitch 38] [--goal-smoothing 1] [--history-frames 10]
                                          [--local-fit-joint 0] [--no-odometry] [--seeds 6]
                                          [--seed-list 2001,...,2006] [--paths s,o]
                                          [--floors]

``--floors`` also replays each run's trajectory with the references of
:mod:`cropsight.eval.steering_floor` (the stage's estimator on the true plant centres; the
field generator's own row family fitted to every plant centre in the window; the true
shape with only its offset fitted) and prints their steering error against the same
pure-pursuit reference: how much of the error the plants' jitter leaves to any estimator.

``--no-odometry --goal-smoothing 0.5`` reproduces the stage before the odometry carry-over.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cropsight.eval.closedloop import ClosedLoopConfig, simulate_rows
from cropsight.eval.steering_floor import FLOOR_ESTIMATORS, replay_floors
from cropsight.rows import RowsConfig

#: field seeds of the six runs per path (tests use 0-11)
SEEDS = (1001, 1002, 1003, 1004, 1005, 1006)
TARGET_MAX_E_CM = 10.0
TARGET_MEAN_E_CM = 2.5
TARGET_SD_E_CM = 2.0
TARGET_STEER_DEG = 0.7
PAPER = {"o": (3.85, 2.44), "s": (3.00, 1.92)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps-s", type=int, default=100, help="steps of an S run (100 = 8 m)")
    ap.add_argument("--steps-o", type=int, default=160, help="steps of an O run (160 ≈ ½ lap)")
    ap.add_argument("--sensor", default="rgbd", help="rgbd, stereo_exact or stereo_sgbm")
    ap.add_argument("--camera-forward", type=float, default=None,
                    help="camera ahead of the robot centre, m (default: the config's)")
    ap.add_argument("--lookahead", type=float, default=None,
                    help="pure pursuit look-ahead L_d, m (default: the config's 1.0; the "
                         "steering reference uses the same L_d)")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--pitch", type=float, default=None,
                    help="camera pitch below the horizon, deg (default: the config's)")
    ap.add_argument("--goal-smoothing", type=float, default=None,
                    help="tracking.goal_smoothing gain (1 = none; default: the config's)")
    ap.add_argument("--history-frames", type=int, default=None,
                    help="follow.history_frames (0 = no carry-over; default: the config's)")
    ap.add_argument("--local-fit-joint", type=int, choices=(0, 1), default=None,
                    help="follow.local_fit_joint (1: the goal's local re-fit uses every fitted "
                         "row; default: the config's)")
    ap.add_argument("--no-odometry", action="store_true",
                    help="frames carry no pose (the rows stage then keeps no cell history)")
    ap.add_argument("--seeds", type=int, default=len(SEEDS), help="runs per path (≤ 6)")
    ap.add_argument("--seed-list", default=None,
                    help="comma-separated field seeds instead of SEEDS (e.g. the held-out "
                         "2001,2002,...,2006); --seeds then takes the first n of them")
    ap.add_argument("--paths", default="s,o", help="comma-separated paths (s, o, straight)")
    ap.add_argument("--floors", action="store_true",
                    help="also print the steering-error floors replayed along each run")
    args = ap.parse_args()
    extra = {} if args.camera_forward is None else {"camera_forward_m": args.camera_forward}
    if args.pitch is not None:
        extra["camera_pitch_deg"] = args.pitch
    extra["odometry"] = not args.no_odometry
    rows = RowsConfig()
    if args.lookahead is not None:
        rows = rows.replace(steering=rows.steering.replace(lookahead_m=args.lookahead))
    if args.goal_smoothing is not None:
        rows = rows.replace(tracking=rows.tracking.replace(goal_smoothing=args.goal_smoothing))
    if args.history_frames is not None:
        rows = rows.replace(follow=rows.follow.replace(history_frames=args.history_frames))
    if args.local_fit_joint is not None:
        rows = rows.replace(follow=rows.follow.replace(local_fit_joint=bool(args.local_fit_joint)))
    extra["rows_config"] = rows
    seeds = SEEDS if args.seed_list is None else tuple(
        int(v) for v in args.seed_list.split(",") if v.strip())
    steps_of = {"s": args.steps_s, "o": args.steps_o, "straight": args.steps_s}
    for path in args.paths.split(","):
        steps = steps_of[path]
        pooled_e, rows, floors = [], [], {k: [] for k in FLOOR_ESTIMATORS}
        started = time.perf_counter()
        for seed in seeds[:args.seeds]:
            cfg = ClosedLoopConfig(path=path, steps=steps, seed=seed, sensor=args.sensor,
                                   width_px=args.width, height_px=args.height, **extra)
            run = simulate_rows(cfg)
            s = run.summary
            pooled_e.append(np.array([r["e_true_m"] for r in run.series]))
            rows.append(s)
            flag = " ABORTED" if s["aborted"] else ""
            print(f"{path} seed {seed}: {s['steps_count']:4d} steps{flag}"
                  f"  |e| max {100 * s['max_abs_e_m']:6.2f} cm  mean {100 * s['mean_abs_e_m']:5.2f}"
                  f" cm  SD|e| {100 * s['sd_abs_e_m']:5.2f} cm  SD e {100 * s['sd_e_m']:5.2f} cm"
                  f"  steer err {s['steering_error_mean_deg']:5.2f}° (bias "
                  f"{s['steering_bias_deg']:+5.2f}°)  meas err e "
                  f"{100 * s['e_measure_error_mean_m']:5.2f} cm ψ "
                  f"{s['psi_measure_error_mean_deg']:5.2f}°  ok {s['ok_ratio']:.2f}", flush=True)
            if args.floors:
                f = replay_floors(run)
                err = {k: f[k] - f["reference"] for k in FLOOR_ESTIMATORS}
                for k in FLOOR_ESTIMATORS:
                    floors[k].append(float(np.nanmean(np.abs(err[k]))))
                print("    floors (steering error, bias): " + "  ".join(
                    f"{k} {np.nanmean(np.abs(v)):.2f}° ({np.nanmean(v):+.2f}°)"
                    for k, v in err.items()), flush=True)
        e = np.abs(np.concatenate(pooled_e)) * 100
        steer = np.mean([s["steering_error_mean_deg"] for s in rows])
        took = time.perf_counter() - started
        print(f"{path.upper()} pooled ({len(rows)} runs, {e.size} steps, {took:.0f} s): "
              f"max |e| {e.max():.2f} cm (target ≤ {TARGET_MAX_E_CM}), mean |e| {e.mean():.2f} cm "
              f"(≤ {TARGET_MEAN_E_CM}; 002_ {PAPER[path][0]}), SD |e| {e.std():.2f} cm "
              f"(≤ {TARGET_SD_E_CM}; 002_ {PAPER[path][1]}), steering error {steer:.2f}° "
              f"(≤ {TARGET_STEER_DEG}); runs within ±10 cm: "
              f"{sum(s['max_abs_e_m'] <= TARGET_MAX_E_CM / 100 for s in rows)}/{len(rows)}",
              flush=True)
        if args.floors:
            print(f"{path.upper()} floors, mean steering error over the runs: " + "  ".join(
                f"{k} {np.mean(v):.2f}°" for k, v in floors.items()), flush=True)


if __name__ == "__main__":
    main()
