"""Stereo benchmark on Middlebury Cones: accuracy of the presets and time vs raw cv2.StereoSGBM.

Prints bad-1/bad-2 on non-occluded pixels (invalid counted as wrong) and density for both
presets and a plain SGBM, then median wall and CPU times of ``fast`` and ``quality``
against a raw ``cv2.StereoSGBM.compute`` with the same matching settings (same SGBM
parameters, same uint8 input: grey for ``fast``, RGB for ``quality``), run interleaved, on
the 450×375 pair and on the pair upscaled to 960×540 (disparities ×2.13, 128 searched).
Both sides' times include the int16 → float32 pixel conversion (NaN where invalid), which
any usable result needs. A third timing, the raw SGBM on the pair padded as the preset
pads it, shows how much of the ratio the padding alone costs.
Cones: Scharstein & Szeliski, CVPR 2003.
Run: ``python benchmarks/bench_stereo.py [DATA_ROOT]``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from cropsight.depth import StereoConfig, create_sgbm, left_padding_px, match_stereo
from cropsight.eval.metrics import bad_pixel_rate, disparity_density

REPEATS = 21
BIG_SIZE = (960, 540)
BIG_NUM_DISPARITIES = 128
SGBM_DISPARITY_SCALE = 16.0


def _data_root() -> Path:
    if len(sys.argv) > 1:
        return Path(sys.argv[1])
    env = os.environ.get("CROPSIGHT_DATA")
    return Path(env) if env else Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _rgb(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return cv2.cvtColor(np.clip(bgr, 0, 255).astype(np.uint8), cv2.COLOR_BGR2RGB)


def _interleaved_times_s(*fns) -> tuple[list[float], list[float]]:
    """Median wall and CPU (process, all threads) times of each of ``fns``, run in turn
    ``REPEATS`` times so a load change on a shared machine hits all: (walls, cpus)."""
    for fn in fns:
        fn()
    wall = [[] for _ in fns]
    cpu = [[] for _ in fns]
    for _ in range(REPEATS):
        for i, fn in enumerate(fns):
            c0, t0 = time.process_time(), time.perf_counter()
            fn()
            wall[i].append(time.perf_counter() - t0)
            cpu[i].append(time.process_time() - c0)
    return [float(np.median(w)) for w in wall], [float(np.median(c)) for c in cpu]


def _raw_sgbm(config: StereoConfig, left: np.ndarray, right: np.ndarray, pad: int = 0):
    """The peer: one plain SGBM run with the preset's matching settings, no filters, then
    the same int16 → float32 pixels (NaN where invalid) conversion as ours. With ``pad``
    the pair is first padded on the left as the preset pads it (padding cost alone)."""
    sgbm = create_sgbm(config, 3 if left.ndim == 3 else 1)
    invalid_below = config.min_disparity_px * SGBM_DISPARITY_SCALE
    if pad:
        left, right = (cv2.copyMakeBorder(x, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
                       for x in (left, right))

    def run() -> np.ndarray:
        raw = sgbm.compute(left, right)[:, pad:]
        disparity = np.multiply(raw, np.float32(1.0 / SGBM_DISPARITY_SCALE), dtype=np.float32)
        np.copyto(disparity, np.float32(np.nan), where=raw < invalid_below)
        return disparity

    return run


def main() -> None:
    root = _data_root() / "middlebury-cones"
    left, right = _rgb(root / "left_rgb.tif"), _rgb(root / "right_rgb.tif")
    gt = cv2.imread(str(root / "Cones_LEFT_GT.tif"), cv2.IMREAD_UNCHANGED)
    nonocc = cv2.imread(str(root / "Occlusion_LEFT.png"), cv2.IMREAD_GRAYSCALE) == 255
    evaluated = nonocc & (gt > 0)
    print(f"Middlebury Cones {left.shape[1]}x{left.shape[0]}, GT max {gt.max():.1f} px, "
          f"OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads")
    print(f"{'method':34s} {'bad-1 %':>8s} {'bad-2 %':>8s} {'density %':>10s}")
    plain = StereoConfig().replace(pad_left_border=False)
    rows = [("plain SGBM (fast settings)", plain)] + [
        (f"cropsight {name}", StereoConfig.preset(name)) for name in ("fast", "quality")
    ] + [("fast, whole band padded", StereoConfig.preset("fast").replace(pad_left_fraction=1.0))]
    for label, cfg in rows:
        d = match_stereo(left, right, cfg).disparity
        b1, b2 = (100 * bad_pixel_rate(d, gt, t, mask=nonocc) for t in (1.0, 2.0))
        print(f"{label:34s} {b1:8.2f} {b2:8.2f} {100 * disparity_density(d, evaluated):10.1f}")

    big_l = cv2.resize(left, BIG_SIZE, interpolation=cv2.INTER_CUBIC)
    big_r = cv2.resize(right, BIG_SIZE, interpolation=cv2.INTER_CUBIC)
    print(f"\n{REPEATS} interleaved runs each, medians; {cv2.getNumThreads()} OpenCV threads for "
          "all; CPU = process time (all threads), less sensitive to other load than wall; "
          "'raw+pad' = the raw SGBM on the pair padded as the preset pads it")
    for name in ("fast", "quality"):  # ours and the peer build their SGBM the same way
        cfg = StereoConfig.preset(name)
        sgbm = create_sgbm(cfg, 3 if cfg.use_color else 1)
        print(f"  {name} SGBM (both sides): {'RGB' if cfg.use_color else 'grey'} uint8, "
              f"blockSize {sgbm.getBlockSize()}, P1 {sgbm.getP1()}, P2 {sgbm.getP2()}, "
              f"numDisparities {sgbm.getNumDisparities()} (128 at 960x540), mode {cfg.mode}, "
              f"uniquenessRatio {sgbm.getUniquenessRatio()}, disp12MaxDiff "
              f"{sgbm.getDisp12MaxDiff()}, speckle {sgbm.getSpeckleWindowSize()}/"
              f"{sgbm.getSpeckleRange()}, preFilterCap {sgbm.getPreFilterCap()}")
    header = (f"{'input':8s} {'preset':8s} {'pad':>4s} {'ours ms':>8s} {'raw ms':>7s} "
              f"{'ratio':>6s} {'ours CPU':>9s} {'raw CPU':>8s} {'ratio':>6s} "
              f"{'raw+pad CPU':>12s}")
    print(f"{header} target")
    for size_label, (rgb_l, rgb_r), extra in (
        ("450x375", (left, right), {}),
        ("960x540", (big_l, big_r), {"num_disparities": BIG_NUM_DISPARITIES}),
    ):
        for name, target in (("fast", 1.2), ("quality", 3.0)):
            cfg = StereoConfig.preset(name).replace(**extra)
            a, b = rgb_l, rgb_r
            if not cfg.use_color:  # both sides get the grey pair they match on
                a, b = (cv2.cvtColor(x, cv2.COLOR_RGB2GRAY) for x in (a, b))
            pad = left_padding_px(cfg)
            (w_ours, w_raw, _), (c_ours, c_raw, c_pad) = _interleaved_times_s(
                lambda cfg=cfg, a=a, b=b: match_stereo(a, b, cfg),
                _raw_sgbm(cfg, a, b), _raw_sgbm(cfg, a, b, pad),
            )
            print(f"{size_label:8s} {name:8s} {pad:4d} {1e3 * w_ours:8.1f} {1e3 * w_raw:7.1f} "
                  f"{w_ours / w_raw:6.2f} {1e3 * c_ours:9.1f} {1e3 * c_raw:8.1f} "
                  f"{c_ours / c_raw:6.2f} {c_pad / c_raw:11.2f}× ≤ {target}")


if __name__ == "__main__":
    main()
