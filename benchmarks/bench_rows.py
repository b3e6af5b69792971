"""Speed of the whole rows step on a 640×480 synthetic stereo frame with dense disparity
given, against a naive per-row Python implementation of 002_'s navigation (O, A, B); ψ, e
errors in the open loop (12 fixed frames and their mirrored held-out half), on the demo's
rows recording, and CRBD's CRDA.

    python benchmarks/bench_rows.py [crbd | openloop | openloop-wide | demo]
    (none: everything but openloop-wide, 72 frames, ~90 s)
"""

from __future__ import annotations

import sys
import time

import numpy as np

from cropsight.rows import RowsConfig, process
from cropsight.rows.edges import edge_contours
from cropsight.rows.follow import bin_ground_cells
from cropsight.synth.rows import RowsSceneConfig, render_rows

REPEATS = 15
#: CRBD's u of the centre of 0-based pixel column 0 (see :func:`crbd`), px
#: open-loop frames: (path, robot yaw from the rows (deg), robot x (m)); seeds 100 + i
OPEN_LOOP_POSES = [
    ("straight", 0.0, 0.0), ("straight", 4.0, 0.08), ("straight", -6.0, -0.1),
    ("straight", 8.0, -0.05), ("s", 2.0, 0.05), ("s", -4.0, -0.08), ("s", 5.0, 0.12),
    ("s", -1.0, 0.0), ("o", 3.0, 0.05), ("o", -5.0, -0.06), ("o", 6.0, 0.1), ("o", 0.0, -0.12),
]


#: the held-out half: the same poses mirrored (yaw and x negated), seeds 300 + i
HELD_OUT_POSES = [(path, -yaw, -x) for path, yaw, x in OPEN_LOOP_POSES]


def true_canopy_cells(sample, config: RowsConfig) -> np.ndarray:
    """The followed-row fit's input made from the scene itself: every height-field cell of
    a true crop plant above ``follow.min_crop_height_m`` that the left camera sees (in the
    image, in front of it; occlusion ignored), in the rows step's ground frame (origin
    below the camera, y its level forward axis), binned as :func:`crop_ground_cells` bins
    → (M, 3) x, y, mean height. What the fit gives on these is the floor of the
    segmentation, depth and ground steps: the true plants' jitter, gaps and shapes and the
    fit's model are all that is left."""
    from cropsight.synth.rows import RowsClass

    f = config.follow
    scene, c = sample.scene, sample.config
    rows, cols = scene.height_m.shape
    X, Y = np.meshgrid(scene.x0_m + np.arange(cols) * scene.cell_m,
                       scene.y0_m + np.arange(rows) * scene.cell_m)
    plant = scene.height_m - sample.ground_m
    crop = (scene.labels == RowsClass.CROP) & (plant > f.min_crop_height_m)
    pts = np.stack([X[crop], Y[crop], scene.height_m[crop]], axis=1)
    T = sample.render.T_ground_camera
    T_cg = np.linalg.inv(T)
    pc = pts @ T_cg[:3, :3].T + T_cg[:3, 3]
    intr = sample.render.left.intrinsics
    with np.errstate(invalid="ignore", divide="ignore"):
        uv = intr.project(pc)
    seen = (pc[:, 2] > 0) & (uv[:, 0] >= 0) & (uv[:, 0] <= intr.width - 1) & (
        uv[:, 1] >= 0) & (uv[:, 1] <= intr.height - 1)
    yaw = np.radians(c.camera_yaw_deg)  # the ground frame's x, y axes in the scene's
    x_axis, y_axis = np.array([np.cos(yaw), -np.sin(yaw)]), np.array([np.sin(yaw), np.cos(yaw)])
    d = pts[seen, :2] - T[:2, 3]
    g = np.stack([d @ x_axis, d @ y_axis, plant[crop][seen]], axis=1)
    return bin_ground_cells(g, f.window_half_width_m, f.window_near_m, f.window_far_m,
                            f.cell_m)


def mirrored_frame(frame, disparity: np.ndarray):
    """(frame, disparity) seen in a mirror: images and disparity flipped left-right (the
    synthetic rig's principal point is the image centre), attitude M R M with M = diag(−1,
    1, 1). A mirror-symmetric rows step gives −ψ, −e, −d and the same θ on it."""
    from cropsight.camera.frame import Frame

    m = np.diag([-1.0, 1.0, 1.0])
    flip = lambda a: np.ascontiguousarray(a[:, ::-1])  # noqa: E731
    return (Frame(t_s=frame.t_s, camera=frame.camera, left=flip(frame.left),
                  right=flip(frame.right), attitude=m @ frame.attitude @ m), flip(disparity))


def open_loop(poses=OPEN_LOOP_POSES, first_seed: int = 100, label: str = "open loop",
              per_frame: bool = True) -> None:
    """ψ and e errors on fixed 640×480 synthetic frames, exact and SGBM disparity, per frame
    (signed: measured − true), their means over all frames and per row shape, and the floor
    of the same fit on the true canopy (:func:`true_canopy_cells`); the mirror check: the
    exact frame flipped left-right, |ψ + ψ_mirror|, |e + e_mirror| (0 when the step is
    mirror-symmetric), with the default config and with every crop pixel sampled."""
    from cropsight.depth import match_stereo
    from cropsight.rows.follow import fit_followed_row

    config = RowsConfig()
    errors = {"exact": ([], []), "sgbm": ([], []), "floor": ([], [])}
    mirror, mirror_all = ([], []), ([], [])
    # rows.follow samples every sample_stride_px-th crop column from column 0, which a
    # mirrored image samples on other pixels: with every pixel the rest of the step is tested
    every_crop_pixel = RowsConfig(follow={"sample_stride_px": 1})
    for i, (path, yaw, x) in enumerate(poses):
        cfg = RowsSceneConfig(path=path, camera_yaw_deg=yaw, camera_x_m=x, field_far_m=6.0)
        sample = render_rows(cfg, seed=first_seed + i)
        frame = sample.render.to_frame()
        line = []
        for name in errors:
            if name == "floor":
                r = fit_followed_row(true_canopy_cells(sample, config), config.follow,
                                     x_ref_m=config.navigation.robot_offset_right_m,
                                     y_ref_m=config.navigation.robot_offset_forward_m)
            else:
                disparity = (sample.render.disparity.astype(np.float32) if name == "exact"
                             else match_stereo(frame.left, frame.right, "fast",
                                               frame.camera).disparity)
                r = process(frame, config=config, disparity=disparity)
            d_psi = r.psi_deg + sample.truth.navigation_angle_deg
            d_e = r.e_m - sample.truth.lateral_offset_m
            errors[name][0].append(abs(d_psi))
            errors[name][1].append(abs(d_e))
            line.append(f"{name} psi {d_psi:+6.2f} deg e {100 * d_e:+6.2f} cm")
            if name == "exact":
                flipped, flipped_disparity = mirrored_frame(frame, disparity)
                m = process(flipped, config=config, disparity=flipped_disparity)
                mirror[0].append(abs(r.psi_deg + m.psi_deg))
                mirror[1].append(abs(r.e_m + m.e_m))
                a, b = (process(f, config=every_crop_pixel, disparity=d) for f, d in
                        ((frame, disparity), (flipped, flipped_disparity)))
                mirror_all[0].append(abs(a.psi_deg + b.psi_deg))
                mirror_all[1].append(abs(a.e_m + b.e_m))
        if per_frame:
            print(f"  {label} frame {i:2d} ({path:8s} yaw {yaw:+4.1f} deg, x {x:+5.2f} m, seed "
                  f"{first_seed + i}): " + ", ".join(line))
    paths = np.array([p for p, _, _ in poses])
    for name, (psi, e) in errors.items():
        psi, e = np.array(psi), np.array(e)
        shapes = ", ".join(f"{k} {np.nanmean(psi[paths == k]):.2f} deg / "
                           f"{100 * np.nanmean(e[paths == k]):.2f} cm"
                           for k in dict.fromkeys(paths))
        what = ("the same fit on the true canopy (floor)" if name == "floor"
                else f"{name} disparity")
        print(f"{label}, {len(poses)} frames 640x480, {what}: psi error mean "
              f"{np.nanmean(psi):.2f} deg (max {np.nanmax(psi):.2f}), e error mean "
              f"{100 * np.nanmean(e):.2f} cm (max {100 * np.nanmax(e):.2f}) "
              f"(targets 1.5 deg, 2 cm); per shape {shapes}")
    for what, (psi, e) in (("", mirror), (", follow.sample_stride_px 1", mirror_all)):
        print(f"{label}, mirror check (exact disparity, frame flipped left-right{what}): "
              f"|psi + psi_m| mean {np.mean(psi):.3f} deg (max {np.max(psi):.3f}), |e + e_m| "
              f"mean {100 * np.mean(e):.3f} cm (max {100 * np.max(e):.3f})")


def open_loop_wide(seeds_per_pose: int = 3, first_seed: int = 500) -> None:
    """:func:`open_loop` on more plant layouts: the poses of both halves, each with
    ``seeds_per_pose`` fresh seeds (500 + i): one set of 12 frames has a few S frames whose
    floor alone varies 1.5–6° with the seed, so its mean is mostly the seeds' luck."""
    poses = (OPEN_LOOP_POSES + HELD_OUT_POSES) * seeds_per_pose
    open_loop(poses, first_seed, f"wide open loop (both halves' poses, seeds {first_seed}-"
              f"{first_seed + len(poses) - 1})", per_frame=False)


def demo_rows_config(scene: RowsSceneConfig) -> RowsConfig:
    """The rows stage's config with the mount of the recording's camera (``scene``: its yaw
    on the vehicle, pitch and height), which the cell history carries the cells with."""
    return RowsConfig(follow={"camera_yaw_on_vehicle_deg": scene.camera_yaw_deg},
                      ground={"camera_pitch_deg": scene.camera_pitch_deg,
                              "camera_height_m": scene.camera_height_m})


def demo_scene(frames: int = 4) -> None:
    """ψ and e of ``cropsight demo``'s rows recording (straight rows, seed 7, 480×360, a
    vehicle driving with attitude jitter), exact disparity: each frame alone (no pose) and
    the run with the cell history (poses), against the truth of each frame."""
    import dataclasses

    from cropsight.rows import RowsState
    from cropsight.synth.demo import DEMO_SEED, DEMO_WIDTH_PX
    from cropsight.synth.export import synth_frames

    cfg = RowsSceneConfig(width_px=DEMO_WIDTH_PX, height_px=DEMO_WIDTH_PX * 3 // 4)
    rows = demo_rows_config(cfg)
    state = RowsState.for_config(rows)
    for k, item in enumerate(synth_frames("rows", frames=frames, seed=DEMO_SEED, config=cfg)):
        disparity = item.disparity.astype(np.float32)
        alone = process(dataclasses.replace(item.frame, pose=None), None, rows,
                        disparity=disparity)
        carried = process(item.frame, state, rows, disparity=disparity)
        psi_true = -float(item.truth["navigation_angle_deg"])
        e_true = float(item.truth["lateral_offset_m"])
        print(f"  demo rows frame {k}: true psi {psi_true:+.2f} deg e {100 * e_true:+.2f} cm; "
              f"alone psi {alone.psi_deg:+.2f} e {100 * alone.e_m:+.2f}; with history psi "
              f"{carried.psi_deg:+.2f} e {100 * carried.e_m:+.2f}")


def naive_navigation(rgb: np.ndarray, disparity: np.ndarray) -> tuple[float, float]:
    """002_ read naively: per-pixel loops for the column density and the edge search."""
    region = edge_contours(rgb).region
    h, w = region.shape
    elevated = np.isfinite(disparity) & (region > 0)
    density = [sum(bool(elevated[v, u]) for v in range(0, h, 4)) for u in range(w)]
    u_o = int(np.argmax(density))
    v_o = int(0.75 * (h - 1))
    a = u_o
    while a > 0 and region[v_o, a - 1]:
        a -= 1
    b = u_o
    while b < w - 1 and region[v_o, b + 1]:
        b += 1
    return float(abs(a - u_o) - abs(b - u_o)), float(u_o)


def crbd() -> None:
    """CRDA (Vidović et al. 2016, CRDA.m rule) of our row lines and of the naive baseline
    on CRBD, all images and per half (the first half was used for tuning), with the CPU
    and wall time per image, ours and naive interleaved. Columns are converted to CRBD's u
    (from the left image edge, pixel centre at i + 0.5: ``crbd_u_from_columns``); the score
    of the unconverted columns (half a pixel to the left) is printed below for comparison."""
    import cv2

    from cropsight.eval.bench import data_root
    from cropsight.eval.metrics import crbd_u_from_columns, crda_crbd, read_crbd_gt
    from cropsight.rows import detect_row_lines, naive_row_lines

    root = data_root()
    if root is None or not (root / "crbd-odd").is_dir():
        print("CRBD: crbd-odd not found, skipped")
        return
    root = root / "crbd-odd"
    methods = {"ours": lambda rgb: detect_row_lines(rgb).u_px,
               "naive": lambda rgb: naive_row_lines(rgb).u_px}
    scores = {name: [] for name in methods}
    unconverted = {name: [] for name in methods}
    cpu = {name: [] for name in methods}
    wall = {name: [] for name in methods}
    paths = sorted((root / "images").iterdir())
    from threadpoolctl import threadpool_limits

    blas = threadpool_limits(1)  # one BLAS thread: the small products gain nothing from more
    for path in paths:
        gt = read_crbd_gt(root / "gt" / f"{path.stem}.crp")
        rgb = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
        for name, method in methods.items():
            t_wall, t_cpu = time.perf_counter(), time.process_time()
            u = method(rgb)
            cpu[name].append(time.process_time() - t_cpu)
            wall[name].append(time.perf_counter() - t_wall)
            scores[name].append(crda_crbd(crbd_u_from_columns(u), gt))
            unconverted[name].append(crda_crbd(u, gt))
    blas.restore_original_limits()
    half = len(paths) // 2
    for name in methods:
        s = np.array(scores[name])
        print(f"CRBD CRDA {name}: all {len(s)} {s.mean():.3f}, first half ({half}, tuning) "
              f"{s[:half].mean():.3f}, second half ({len(s) - half}) {s[half:].mean():.3f}; "
              f"per 320x240 image CPU {1000 * np.median(cpu[name]):.1f} ms, wall "
              f"{1000 * np.median(wall[name]):.1f} ms (medians, 1 BLAS thread, load "
              f"{_load_average()}) (target CRDA 0.85)")
    for name in methods:
        s = np.array(unconverted[name])
        print(f"CRBD CRDA {name}, columns not converted to CRBD's u (half a pixel left): "
              f"all {s.mean():.3f}, first half {s[:half].mean():.3f}, second half "
              f"{s[half:].mean():.3f}")


def _load_average() -> str:
    """The 1-minute load average (Linux), or '?' where /proc is absent."""
    try:
        with open("/proc/loadavg") as f:
            return f.read().split()[0]
    except OSError:
        return "?"


def main() -> None:
    sample = render_rows(RowsSceneConfig(), seed=0)
    frame = sample.render.to_frame()
    disparity = sample.render.disparity.astype(np.float32)
    cfg = RowsConfig()
    process(frame, config=cfg, disparity=disparity)
    times = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        process(frame, config=cfg, disparity=disparity)
        times.append(time.perf_counter() - t)
    ours = float(np.median(times))
    t = time.perf_counter()
    naive_navigation(frame.left, disparity)
    naive = time.perf_counter() - t
    print(f"rows step 640x480, disparity given: ours {ours * 1000:.1f} ms (median of "
          f"{REPEATS} warm runs), naive {naive * 1000:.1f} ms, ratio {naive / ours:.1f}x "
          f"(load average {_load_average()}; target 40 ms)")
    open_loop()
    open_loop(HELD_OUT_POSES, 300, "held-out open loop (mirrored poses)")
    demo_scene()
    crbd()


SECTIONS = {"crbd": crbd, "demo": demo_scene, "openloop-wide": open_loop_wide,
            "openloop": lambda: (open_loop(), open_loop(HELD_OUT_POSES, 300,
                                                        "held-out open loop (mirrored poses)"))}

if __name__ == "__main__":
    if len(sys.argv) == 2 and sys.argv[1] in SECTIONS:
        SECTIONS[sys.argv[1]]()
    elif sys.argv[1:]:
        sys.exit(f"usage: bench_rows.py [{' | '.join(SECTIONS)}] (none: everything)")
    else:
        main()
