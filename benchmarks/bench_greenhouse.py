"""Greenhouse benchmark: accuracy on rendered benches (levelling on vs off) and time per frame
at 640x480 and 3840x2160, ours against a naive peer from the same run.

The peer is 004_'s pipeline written straight at full resolution: every pixel back-projected,
the depth cut-off, Open3D's statistical outlier removal (k = 30, α = 1) and RANSAC
``segment_plane`` (2 cm, 1000 trials) on the whole cloud, the axis–angle levelling of all
points, the hue ∧ depth band, 8-connected clusters and the highest point of each above the
pot (Eq. 22). Without open3d the peer is our own stage at full resolution with the k-d tree
SOR on the whole frame. Ours and the peer run in turns; wall
times are medians (and minima) of the repeats, CPU times (time.process_time) medians: the
figure a shared machine's load does not inflate. The real 4K depth-only tomato frame is timed
too when ../shared/data is there, the PEESE lettuce series (clusters, border cuts, tracks,
rates, stress flags, σ against the tracks' scatter) and the σ calibration on noisy synthetic
benches (independent and correlated depth noise). Run: python benchmarks/bench_greenhouse.py
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "greenhouse"))

from scenes import POT_HEIGHT_M, d435, grid_pots, render_bench  # noqa: E402

from cropsight.camera.transforms import rotation_between  # noqa: E402
from cropsight.eval.metrics import mae, r2, rmse  # noqa: E402
from cropsight.greenhouse import GreenhouseConfig, GreenhouseState, process  # noqa: E402
from cropsight.greenhouse.segmentation import hue_band_mask  # noqa: E402

HAS_OPEN3D = importlib.util.find_spec("open3d") is not None


def _match_uv(tops_uv: np.ndarray, heights: np.ndarray, render) -> np.ndarray:
    """Heights ordered like the GT pots: the cluster whose top is nearest each pot's centre."""
    T_cg = np.linalg.inv(render.T_ground_camera)
    cam = render.frame.camera
    out = []
    for pot in render.pots:
        uv = cam.project((T_cg @ np.array([pot.x_m, pot.y_m, POT_HEIGHT_M, 1.0]))[None, :3])[0]
        j = int(np.argmin(np.hypot(tops_uv[:, 0] - uv[0], tops_uv[:, 1] - uv[1])))
        out.append(heights[j])
    return np.array(out)


def _ours(res, render) -> np.ndarray:
    tops = np.array([[p.top_u_px, p.top_v_px] for p in res.plants])
    return _match_uv(tops, np.array([p.height_m for p in res.plants]), render)


def naive_peer(frame) -> tuple[np.ndarray, np.ndarray]:
    """004_ as written, full resolution, Open3D filters: (tops (N, 2) px, heights (N,) m)."""
    import open3d as o3d

    cam, depth = frame.camera, frame.depth
    valid = np.isfinite(depth)
    sensor_h = float(np.percentile(depth[valid], 90.0))
    valid &= (depth > 0.2) & (depth < sensor_h + 0.2)  # Eq. 2
    vv, uu = np.nonzero(valid)
    z = depth[vv, uu].astype(np.float64)
    pts = np.stack([(uu - cam.cx) / cam.fx * z, (vv - cam.cy) / cam.fy * z, z], axis=1)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pc, keep = pc.remove_statistical_outlier(nb_neighbors=30, std_ratio=1.0)  # Eq. 4
    keep = np.asarray(keep)
    pts, vv, uu = pts[keep], vv[keep], uu[keep]
    (a, b, c, d), _ = pc.segment_plane(0.02, 3, 1000)  # §3.4
    n = np.array([a, b, c])
    if d < 0:
        n, d = -n, -d
    R = rotation_between(n / np.linalg.norm(n), [0.0, 0.0, 1.0])  # Eq. 15–18
    h = pts @ R[2] + d / np.linalg.norm(n)
    green = hue_band_mask(frame.color)[vv, uu]
    band = green & (h > POT_HEIGHT_M + 0.005) & (h <= POT_HEIGHT_M + 0.30)  # §3.6.3
    img = np.zeros(depth.shape, np.uint8)
    img[vv[band], uu[band]] = 1
    hmap = np.full(depth.shape, -np.inf)
    hmap[vv[band], uu[band]] = h[band]
    k, lab, stats, _ = cv2.connectedComponentsWithStats(img, connectivity=8)
    tops, heights = [], []
    min_px = 4e-4 * cam.fx * cam.fy / sensor_h**2
    for i in range(1, k):
        if stats[i, cv2.CC_STAT_AREA] < min_px:
            continue
        hm = np.where(lab == i, hmap, -np.inf)
        v, u = np.unravel_index(int(np.argmax(hm)), hm.shape)
        tops.append((u, v))
        heights.append(hm[v, u] - POT_HEIGHT_M)  # Eq. 22
    return np.array(tops, float).reshape(-1, 2), np.array(heights)


def _interleaved(fns: dict, reps: dict) -> dict:
    """Each fn warmed up once, then run in turns (one repeat of each per round, a fn stops
    after its ``reps[name]``): {name: (median wall s, min wall s, median CPU s)}. CPU time
    (time.process_time, all threads of this process) is the figure a shared machine's load
    does not inflate."""
    for fn in fns.values():
        fn()  # warm-up (kernel compile, ray cache)
    wall = {k: [] for k in fns}
    cpu = {k: [] for k in fns}
    for i in range(max(reps.values())):
        for name, fn in fns.items():
            if i >= reps[name]:
                continue
            t, c = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - t)
            cpu[name].append(time.process_time() - c)
    return {k: (float(np.median(wall[k])), float(np.min(wall[k])), float(np.median(cpu[k])))
            for k in fns}


def _tomato() -> None:
    """The real 4K depth-only frame (../shared/data/wur-tomato-depth): decode and process."""
    root = Path(__file__).resolve().parents[2] / "shared" / "data" / "wur-tomato-depth"
    if not root.is_dir():
        print("wur-tomato-depth not found: real 4K frame skipped")
        return
    from cropsight.camera import Frame
    from cropsight.camera.calibration_io import read_device_intrinsics
    from cropsight.units import depth_mm_u16_to_m

    cam = read_device_intrinsics(root / "oak-d-s2-poe_conf.json", "color_int")
    png = str(root / "A_1a111b40_depth.png")

    def load():
        return Frame(t_s=0.0, camera=cam, depth=depth_mm_u16_to_m(
            cv2.imread(png, cv2.IMREAD_UNCHANGED)))

    frame = load()
    cfg = GreenhouseConfig().replace(  # as tests/greenhouse/test_rim_and_refine.py
        max_working_width_px=640, segmentation={"max_height_m": 0.8},
        height={"reference": "rim", "rim_detection": "around_plant", "rim_search_m": 0.03},
        image_roi_ratio=(0.3, 0.2, 0.75, 0.78))
    st = GreenhouseState()
    res = process(frame, st, cfg)
    p = res.plants[0]
    t = _interleaved({"decode": load, "process": lambda: process(frame, st, cfg)},
                     {"decode": 9, "process": 15})
    print(f"wur-tomato 3840x2160 depth-only: {p.height_m * 1e3:.1f} ± "
          f"{p.height_sigma_m * 1e3:.1f} mm above the box top ({p.reference_m * 1e3:.0f} mm "
          "above the table); process "
          f"{t['process'][0] * 1e3:.1f} ms wall (min {t['process'][1] * 1e3:.1f}), CPU "
          f"{t['process'][2] * 1e3:.1f} ms; PNG decode {t['decode'][0] * 1e3:.1f} ms wall, "
          f"CPU {t['decode'][2] * 1e3:.1f} ms")


def _peese() -> None:
    """The real 640x480 lettuce series (../shared/data/peese-lettuce-rgbd, 5 dates, ~45-75
    clusters each): median time per frame over the dates."""
    root = Path(__file__).resolve().parents[2] / "shared" / "data" / "peese-lettuce-rgbd"
    if not root.is_dir():
        print("peese-lettuce-rgbd not found: real 640x480 series skipped")
        return
    from cropsight.camera import Intrinsics
    from cropsight.greenhouse import LettuceRaftsConfig
    from cropsight.greenhouse.series import find_series, read_frame

    LETTUCE = LettuceRaftsConfig()

    cam = Intrinsics(385.0, 385.0, 319.5, 239.5, 640, 480)  # assumed, as in the tests
    frames = [read_frame(i, cam) for i in find_series([root])]
    fns = {f"date {i}": (lambda f=f: process(f, config=LETTUCE)) for i, f in enumerate(frames)}
    t = _interleaved(fns, dict.fromkeys(fns, 5))
    res = [process(f, config=LETTUCE) for f in frames]
    print("peese 640x480 per date: " + "; ".join(
        f"{len(r.plants)} plants ({sum(p.touches_border for p in r.plants)} cut by the border) "
        f"{v[0] * 1e3:.0f} ms wall, CPU {v[2] * 1e3:.0f} ms"
        for r, v in zip(res, t.values(), strict=True)))
    from cropsight.greenhouse import track_growth

    table = track_growth(res, LETTUCE.growth)
    rated = [x for x in table.tracks if np.isfinite(x.rate_m_per_day)]
    chi = []
    for x in rated:  # scatter of the uncut heights about their line, in units of their σ
        u = ~np.array(x.touches_border)
        if u.sum() >= 4:
            d = (np.array(x.t_s)[u] - x.t_s[0]) / 86400.0
            h, s = np.array(x.height_m)[u], np.array(x.sigma_m)[u]
            c = np.polyfit(d, h, 1, w=1.0 / s)
            chi.append(float(np.sum(((h - np.polyval(c, d)) / s) ** 2) / (u.sum() - 2)))
    print(f"peese growth: {len(table.tracks)} tracks, {sum(len(x.t_s) == 5 for x in table.tracks)} "
          f"on all 5 dates, {len(rated)} with a rate (uncut dates), median rate "
          f"{np.median([x.rate_m_per_day for x in rated]) * 1e3:.2f} mm/day, "
          f"{sum(x.stressed for x in table.tracks)} stress flag(s); depth correlation "
          f"{np.median([r.depth_correlation_px for r in res]):.1f} px, median height σ "
          f"{np.median([p.height_sigma_m for r in res for p in r.plants]) * 1e3:.1f} mm, "
          f"χ²/dof of the tracks' scatter about their line: median {np.median(chi):.2f} "
          f"({len(chi)} tracks with ≥ 4 uncut dates)")


def _sigma_calibration() -> None:
    """Stated robust-height σ against the repeat variation over noise draws of the same
    benches (6 pots × 4 scenes × 6 draws), with independent and correlated (ℓ = 4 px) depth
    noise, σ counting effective samples (ℓ measured) or every pixel as independent."""
    cases = ((320, 0.0, None), (320, 4.0, None), (320, 4.0, 0.0), (640, 4.0, None))
    for w, ell, fixed in cases:
        cfg = GreenhouseConfig() if fixed is None else GreenhouseConfig().replace(
            height={"depth_correlation_px": fixed})
        rng = np.random.default_rng(0)
        err, sig, dev, ells = [], [], [], []
        for scene in range(4):
            hs = rng.uniform(0.05, 0.25, 6)
            reps = []
            for rep in range(6):
                r = render_bench(grid_pots(3, 2, 0.2, hs), tilt_x_deg=2.0, tilt_y_deg=-3.0,
                                 intrinsics=d435(w, w * 3 // 4), seed=scene,
                                 noise_correlation_px=ell, noise_seed=1000 * scene + rep)
                res = process(r.frame, config=cfg)
                ells.append(res.depth_correlation_px)
                tops = np.array([[p.top_u_px, p.top_v_px] for p in res.plants])
                h = _match_uv(tops, np.array([p.height_m for p in res.plants]), r)
                s = _match_uv(tops, np.array([p.height_sigma_m for p in res.plants]), r)
                err += list(h - r.truth_m)
                sig += list(s)
                reps.append(h)
            reps = np.array(reps)
            dev += list(((reps - reps.mean(axis=0)) * np.sqrt(6 / 5)).ravel())
        err, sig, dev = np.array(err), np.array(sig), np.array(dev)
        how = "ℓ measured" if fixed is None else f"ℓ fixed at {fixed:g} px (independent)"
        print(f"σ calibration {w}x{w * 3 // 4}, noise ℓ = {ell:g} px, {how} "
              f"(median {np.median(ells):.2f}): median σ {np.median(sig) * 1e3:.2f} mm, "
              f"repeat SD {np.std(dev) * 1e3:.2f} mm, "
              f"|repeat dev| ≤ σ {np.mean(np.abs(dev) <= sig):.0%}, "
              f"|error vs GT| ≤ σ {np.mean(np.abs(err) <= sig):.0%} "
              f"(bias {np.mean(err) * 1e3:+.2f} mm, MAE {np.mean(np.abs(err)) * 1e3:.2f} mm; "
              f"n = {err.size})")


def main() -> None:
    rng = np.random.default_rng(0)
    for w, h, n_scenes in ((640, 480, 4), (3840, 2160, 2)):
        est_on, est_off, est_peer, truth = [], [], [], []
        frame = None
        for seed in range(n_scenes):
            heights = rng.uniform(0.05, 0.30, 6)
            tilt = rng.uniform(-1, 1, 2) * np.array([5.0, 3.0])
            r = render_bench(grid_pots(3, 2, 0.2, heights), tilt_x_deg=tilt[0],
                             tilt_y_deg=tilt[1], intrinsics=d435(w, h), seed=seed)
            frame = r.frame
            on = process(r.frame)
            off = process(r.frame, config=GreenhouseConfig().replace(height={"levelling": False}))
            est_on.append(_ours(on, r))
            est_off.append(_ours(off, r))
            if HAS_OPEN3D:
                est_peer.append(_match_uv(*naive_peer(r.frame), r))
            truth.append(r.truth_m)
        t = np.concatenate(truth)
        for name, est in (("ours, levelling on", est_on), ("ours, levelling off", est_off),
                          ("naive peer", est_peer)):
            if not est:
                continue
            e = np.concatenate(est)
            print(f"{w}x{h} {name}: n={t.size} pots, MAE {mae(e, t) * 1e3:.2f} mm, "
                  f"RMSE {rmse(e, t) * 1e3:.2f} mm, R² {r2(e, t):.4f}")
        st = GreenhouseState()
        fns = {"ours": lambda f=frame, s=st: process(f, s)}
        reps = {"ours": 31 if w == 640 else 9}
        if HAS_OPEN3D:
            peer_name = "naive 004_ (Open3D SOR + segment_plane, full res)"
            fns["peer"] = lambda f=frame: naive_peer(f)
        else:
            peer_name = "our stage at full resolution with k-d tree SOR on the whole frame"
            cfg = GreenhouseConfig().replace(
                max_working_width_px=w, outliers_band_only=False, outlier_statistics_stride_px=1,
                outliers={"method": "knn"})
            fns["peer"] = lambda f=frame, c=cfg: process(f, config=c)
        reps["peer"] = 5 if w == 640 else 1
        t = _interleaved(fns, reps)
        ours, peer = t["ours"], t["peer"]
        print(f"{w}x{h}: ours {ours[0] * 1e3:.1f} ms wall (min {ours[1] * 1e3:.1f}), CPU "
              f"{ours[2] * 1e3:.1f} ms; peer [{peer_name}] {peer[0] * 1e3:.0f} ms wall (CPU "
              f"{peer[2] * 1e3:.0f}); ratio wall {peer[0] / ours[0]:.1f}x, CPU "
              f"{peer[2] / ours[2]:.1f}x (min-wall ratio {peer[1] / ours[1]:.1f}x)")
    _tomato()
    _peese()
    _sigma_calibration()
    print(f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
