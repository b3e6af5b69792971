"""The greenhouse pipeline per frame (004_ §3.1–3.7).

depth cut-off (Eq. 2) → ROI cuboid (Eq. 3) → statistical outlier removal (Eq. 4) → MSAC
bench plane with a normal prior (§3.4) or the saved calibration → levelling (Eq. 15–18,
``cropsight.cloud.ground.levelling_transform``) → hue band ∧ depth band (§3.6) → clusters →
height above the reference (Eq. 22 generalised), robust and raw, with σ.

Frames wider than ``max_working_width_px`` are decimated by an integer stride (no depth
mixing across edges); rays of the working camera are cached in the state.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from cropsight.camera.frame import Frame, check_transform
from cropsight.camera.intrinsics import Intrinsics
from cropsight.cloud.cloud import Cloud
from cropsight.cloud.filters import RangeCutoffConfig, range_cutoff, roi_crop
from cropsight.cloud.ground import fit_ground
from cropsight.cloud.outliers import statistical_outlier_mask
from cropsight.errors import InputError
from cropsight.greenhouse.config import GreenhouseConfig
from cropsight.greenhouse.height import (
    height_above_bench,
    local_ground,
    local_references,
    measure_correlation_px,
    reference_level,
    robust_field,
    support_levels,
)
from cropsight.greenhouse.pots import ground_cells, group_height, label_plants, measure_plants
from cropsight.greenhouse.refine import refine_tops
from cropsight.greenhouse.result import GreenhouseResult
from cropsight.greenhouse.segmentation import depth_band_mask, hue_band_mask, open_mask
from cropsight.threads import threads_limit

__all__ = ["GreenhouseState", "process", "working_camera", "plane_sample"]

#: percentile of valid depth taken as the bench depth when no sensor height is known
_BENCH_DEPTH_PERCENTILE = 90.0
#: that percentile is taken over every n-th row and column
_BENCH_DEPTH_STRIDE_PX = 4


@dataclasses.dataclass
class GreenhouseState:
    """Per-run state: a saved mount (``T_ground_camera`` from ``cropsight calibrate ground``,
    reused instead of refitting, 004_ §3.5), a learnt hue band, working cameras (ray cache)
    and notes to attach to every result (e.g. 'intrinsics assumed')."""

    T_ground_camera: np.ndarray | None = None
    hue_band: tuple[float, float] | None = None
    notes: tuple[str, ...] = ()
    cameras: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.T_ground_camera is not None:
            self.T_ground_camera = check_transform(self.T_ground_camera, "T_ground_camera")


def working_camera(
    camera: Intrinsics, factor: int, state: GreenhouseState | None = None
) -> Intrinsics:
    """The camera seen through a stride-``factor`` decimation (pixel j ↔ input pixel j·factor)."""
    if factor == 1:
        return camera
    key = (camera, factor)
    if state is not None and key in state.cameras:
        return state.cameras[key]
    cam = Intrinsics(
        camera.fx / factor,
        camera.fy / factor,
        camera.cx / factor,
        camera.cy / factor,
        camera.width // factor,
        camera.height // factor,
        camera.distortion,
    )
    if state is not None:
        state.cameras[key] = cam
    return cam


def plane_sample(cloud: Cloud, sample_count: int) -> Cloud:
    """The cloud on a strided pixel grid of about ``sample_count`` pixels (every s-th row and
    column, s ≥ 1): what the bench plane is fitted on (MSAC is robust; 8k points fix a plane
    to well under a millimetre)."""
    h, w = cloud.shape
    s = max(1, int(math.sqrt(h * w / sample_count)))
    if s == 1:
        return cloud
    return Cloud(np.ascontiguousarray(cloud.xyz[::s, ::s]),
                 np.ascontiguousarray(cloud.valid[::s, ::s]), cloud.frame)


def _image_roi_box(
    shape: tuple[int, int], roi: tuple[float, float, float, float]
) -> tuple[int, int, int, int]:
    """(v0, u0, v1, u1) pixel bounds (end exclusive) of the (u0, v0, u1, v1) image rectangle
    given as fractions of an (H, W) image."""
    u0, v0, u1, v1 = roi
    if not (0.0 <= u0 < u1 <= 1.0 and 0.0 <= v0 < v1 <= 1.0):
        raise InputError(
            f"image_roi_ratio must be (u0, v0, u1, v1) with 0 ≤ u0 < u1 ≤ 1 and 0 ≤ v0 < v1 ≤ 1, "
            f"got {roi}"
        )
    h, w = shape
    return int(round(v0 * h)), int(round(u0 * w)), int(round(v1 * h)), int(round(u1 * w))


def _image_roi_mask(shape: tuple[int, int], roi: tuple[float, float, float, float]) -> np.ndarray:
    """(H, W) bool: inside the (u0, v0, u1, v1) image rectangle given as fractions."""
    v0, u0, v1, u1 = _image_roi_box(shape, roi)
    m = np.zeros(shape, bool)
    m[v0:v1, u0:u1] = True
    return m


def _odd(size_px: float) -> int:
    """The nearest odd integer ≥ 1 (a window side)."""
    return max(1, int(round(size_px)) // 2 * 2 + 1)


def _object_supports(
    height: np.ndarray, valid: np.ndarray, low_m: float, cam: Intrinsics, bench_z: float,
    config: GreenhouseConfig,
) -> tuple[np.ndarray, int]:
    """(H, W) float32 rim level (m above the bench) of the object standing on the bench under
    each pixel (NaN off objects and on objects without a flat level), and how many objects
    of at least ``pots.min_area_m2`` had none. Objects: 8-connected pixels higher than
    ``low_m`` above the bench (the plant band's start: above the depth noise)."""
    with np.errstate(invalid="ignore"):
        above = valid & (height > low_m)
    n, objects = cv2.connectedComponents(above.view(np.uint8), connectivity=8,
                                         ltype=cv2.CV_32S)
    levels = support_levels(height, objects, n - 1, config.height)
    min_px = config.pots.min_area_m2 * cam.fx * cam.fy / bench_z**2
    big = np.bincount(objects.ravel(), minlength=n) >= min_px
    big[0] = False
    return levels.astype(np.float32)[objects], int(np.count_nonzero(big & ~np.isfinite(levels)))


def _fail(frame: Frame, reason: str, notes: tuple[str, ...], **kw) -> GreenhouseResult:
    return GreenhouseResult(t_s=frame.t_s, ok=False, reason=reason, notes=notes, **kw)


def process(
    frame: Frame, state: GreenhouseState | None = None, config: GreenhouseConfig | None = None
) -> GreenhouseResult:
    """Plant heights per pot/group in one RGB-D (or depth-only) frame.

    Raises InputError for bad input (no depth, stereo frame, wrong sizes/units); scene-level
    failure (no valid depth, no bench, no plant) is ``ok=False`` with the reason. BLAS and
    the compiled kernels run on ``config.blas_threads`` and ``config.kernel_threads``
    threads meanwhile (:func:`cropsight.threads.threads_limit`).
    """
    config = config or GreenhouseConfig()
    state = state if state is not None else GreenhouseState()
    with threads_limit(config.blas_threads, config.kernel_threads):
        return _process(frame, state, config)


def _process(frame: Frame, state: GreenhouseState, config: GreenhouseConfig) -> GreenhouseResult:
    if not isinstance(frame, Frame):
        raise InputError(f"process needs a Frame, got {type(frame).__name__}")
    if frame.depth is None or not isinstance(frame.camera, Intrinsics):
        raise InputError(
            "the greenhouse stage needs an RGB-D or depth-only frame (depth + Intrinsics); "
            "compute depth from a stereo pair with cropsight.depth first"
        )
    if frame.depth_camera is not None and frame.T_color_depth is not None:
        raise InputError(
            "depth is not registered to colour: align it first (cropsight.sources.alignment)"
        )
    notes = tuple(state.notes)
    seg, hc = config.segmentation, config.height
    cam_in = frame.camera
    depth_in = frame.depth
    if depth_in.shape != cam_in.shape:
        raise InputError(
            f"depth is {depth_in.shape[1]}x{depth_in.shape[0]} but the intrinsics are "
            f"{cam_in.width}x{cam_in.height}: use the intrinsics of the depth stream"
        )

    # --- working resolution ---------------------------------------------------------------
    k = max(1, math.ceil(cam_in.width / config.max_working_width_px))
    cam = working_camera(cam_in, k, state)
    depth = depth_in[: cam.height * k : k, : cam.width * k : k] if k > 1 else depth_in
    color = frame.color
    if color is not None and k > 1:
        color = cv2.resize(
            color[: cam.height * k, : cam.width * k], cam.size, interpolation=cv2.INTER_AREA
        )
    use_colour = seg.mode == "colour" or (seg.mode == "auto" and color is not None)
    if use_colour and color is None:
        raise InputError("segmentation mode 'colour' needs a colour image; use 'depth_only'")

    cloud = Cloud.from_depth(np.ascontiguousarray(depth), cam)  # checks dtype, units, size
    n_px = depth.size
    if cloud.n_valid < config.min_valid_ratio * n_px:
        return _fail(
            frame,
            f"too few valid depth pixels ({cloud.n_valid} of {n_px})",
            notes,
            decimation_count=k,
        )

    # --- 004_ §3.3: cut-off, ROI, outliers -----------------------------------------------
    if config.sensor_height_m is not None:
        sensor_h = config.sensor_height_m
    elif state.T_ground_camera is not None:
        sensor_h = float(state.T_ground_camera[2, 3])
    else:
        sub = depth[::_BENCH_DEPTH_STRIDE_PX, ::_BENCH_DEPTH_STRIDE_PX]
        sub = sub[np.isfinite(sub)]
        if sub.size == 0:
            sub = depth[cloud.valid]
        sensor_h = float(np.percentile(sub, _BENCH_DEPTH_PERCENTILE))
    cut = RangeCutoffConfig(
        min_depth_m=config.min_depth_m, sensor_height_m=sensor_h, margin_m=config.cutoff_margin_m
    )
    cloud = range_cutoff(cloud, cut)
    if np.isfinite(config.roi.bounds()).any():
        cloud = roi_crop(cloud, config.roi)
    if cloud.n_valid < config.min_valid_ratio * n_px:
        return _fail(
            frame,
            f"too few points left after the cut-off and ROI ({cloud.n_valid} of {n_px})",
            notes,
            decimation_count=k,
        )

    # --- 004_ §3.4–3.5: bench plane and levelling ---------------------------------------
    if state.T_ground_camera is not None:
        T = state.T_ground_camera
        up_used, inlier_ratio, plane_sigma = "calibration", float("nan"), 0.0
    else:
        fit = fit_ground(plane_sample(cloud, config.plane_sample_count), config.ground,
                         rng=config.seed)
        if not fit.ok:
            return _fail(frame, f"no bench plane: {fit.reason}", notes, decimation_count=k)
        T = fit.T_ground_camera
        up_used, inlier_ratio = "fitted bench normal", fit.inlier_ratio
        plane_sigma = fit.rms_residual_m / math.sqrt(max(fit.n_inliers, 1))
    tilt_deg = math.degrees(math.acos(min(1.0, abs(float(T[2, 2])))))  # normal vs optical axis
    height = height_above_bench(cloud.xyz, T, hc.levelling)
    height[~cloud.valid] = np.nan

    # --- 004_ §3.6: plant pixels ------------------------------------------------------------
    colour_mask = None
    band = state.hue_band or (seg.hue_min_ratio, seg.hue_max_ratio)
    if use_colour:
        colour_mask = hue_band_mask(color, seg, band)
    ref_m, ref_note = reference_level(height, hc, None if colour_mask is None else ~colour_mask)
    if ref_note:
        notes = notes + (ref_note,)
    low = seg.min_height_m
    bench_z = float(T[2, 3])
    px_per_m = cam.fx / bench_z  # image pixels per metre on the bench
    if not use_colour:
        low = max(low, seg.noise_sigmas * hc.depth_noise_per_m * bench_z**2)
    local = hc.reference == "local"  # a reference per plant, from its ring
    supports = None  # 'rim' around_plant: (H, W) rim level of the object under each pixel
    if hc.reference == "rim" and hc.rim_detection == "around_plant":
        supports, n_unsupported = _object_supports(height, cloud.valid, low, cam, bench_z,
                                                   config)
        if n_unsupported:
            notes = notes + (f"{n_unsupported} object(s) on the bench without a flat rim "
                             "level: not measured",)
        plant = depth_band_mask(height - supports, 0.0, low, seg.max_height_m)
    elif local and use_colour:  # floating rafts: colour decides, the band only bounds it
        plant = depth_band_mask(height, 0.0, -hc.local_search_below_m, seg.max_height_m)
    elif local:  # depth only: what stands above the rasterised local ground
        win = _odd(hc.local_ground_window_m * px_per_m)
        plant = depth_band_mask(height - local_ground(height, win), 0.0, low, seg.max_height_m)
    else:
        plant = depth_band_mask(height, ref_m, low, seg.max_height_m)
    plant &= cloud.valid
    if colour_mask is not None:
        plant &= colour_mask
    candidates = plant.copy()
    plant &= _image_roi_mask(plant.shape, config.image_roi_ratio)
    # --- 004_ §3.3.3: statistical outliers, judged where a height will be read -----------
    if config.remove_outliers and cloud.n_valid > config.outliers.k:
        keep = statistical_outlier_mask(
            cloud,
            config.outliers,
            where=plant if config.outliers_band_only else None,
            statistics_stride_px=config.outlier_statistics_stride_px,
        )
        plant &= keep
        if not config.outliers_band_only:
            cloud = cloud.masked(keep)
            height[~keep] = np.nan
    plant = open_mask(plant, seg.opening_px)
    R, t = T[:3, :3].astype(np.float32), T[:3, 3].astype(np.float32)
    xy = (cloud.xyz.reshape(-1, 3) @ np.ascontiguousarray(R[:2].T) + t[:2]).reshape(
        *cloud.shape, 2)  # a contiguous (3, 2): the transposed view takes numpy's slow path
    mode = "colour" if use_colour else "depth_only"
    common = dict(
        reference=hc.reference,
        reference_height_m=ref_m,
        camera_height_m=float(T[2, 3]),
        bench_tilt_deg=tilt_deg,
        bench_inlier_ratio=inlier_ratio,
        levelled=hc.levelling,
        up=up_used,
        segmentation=mode,
        hue_band_ratio=tuple(band) if use_colour else (float("nan"), float("nan")),
        decimation_count=k,
        T_ground_camera=T,
    )
    if not plant.any():
        what = f"hue band {band[0]:.2f}–{band[1]:.2f}" if use_colour else "the depth band"
        return _fail(
            frame,
            f"no plant pixels in {what} between {ref_m + low:.3f} and "
            f"{ref_m + seg.max_height_m:.3f} m above the bench",
            notes,
            plant_mask=plant,
            height_map_m=height,
            **common,
        )

    # --- 004_ §3.7: clusters and heights --------------------------------------------------
    z = cloud.xyz[..., 2]
    footprint = np.where(cloud.valid, z * z / np.float32(cam.fx * cam.fy), 0.0)
    pc = config.pots
    split = (
        (pc.split_min_distance_m * px_per_m, pc.split_min_radius_m * px_per_m)
        if pc.split_touching
        else None
    )
    labels, n = label_plants(plant, footprint, pc, split, pc.join_gap_m * px_per_m,
                             pc.merge_gap_m * px_per_m, pc.min_half_width_m * px_per_m)
    if n == 0:
        return _fail(
            frame,
            f"plant pixels found but no cluster reaches {config.pots.min_area_m2} m²",
            notes,
            plant_mask=plant,
            height_map_m=height,
            **common,
        )
    plant = labels > 0
    refs: float | np.ndarray = ref_m
    if supports is not None:
        count = np.bincount(labels.ravel(), minlength=n + 1)
        level = np.bincount(labels.ravel(), weights=np.where(plant, supports, 0.0).ravel(),
                            minlength=n + 1)
        refs = level[1:] / np.maximum(count[1:], 1)  # one object under each cluster
        ref_m = float(np.median(refs))
        common["reference_height_m"] = ref_m
    elif local:
        refs = local_references(
            height,
            labels,
            n,
            cloud.valid & ~candidates,
            hc.local_ring_gap_m * px_per_m,
            hc.local_ring_width_m * px_per_m,
            hc.local_min_ring_pixels_count,
        )
        missing = int(np.count_nonzero(~np.isfinite(refs)))
        if missing:
            notes = notes + (f"{missing} plant(s) without a ring of background: measured from "
                             "the bench plane",)
        refs = np.where(np.isfinite(refs), refs, 0.0)
        ref_m = float(np.median(refs))
        common["reference_height_m"] = ref_m
    corr_px = hc.depth_correlation_px
    if corr_px is None:  # from the bench residuals, sill = the sensor model at the bench
        sigma_bench = hc.depth_noise_per_m * bench_z**2
        corr_px = measure_correlation_px(height, cloud.valid & ~candidates, sigma_bench,
                                         hc.correlation_max_px)
        if not np.isfinite(corr_px):
            corr_px = 0.0
            notes = notes + ("too little bare bench to measure the depth-noise correlation: "
                             "pixels taken as independent",)
    common["depth_correlation_px"] = float(corr_px)
    robust = robust_field(height, plant, hc)
    cells = ground_cells(cloud.valid, xy, config.pots.group_cell_m,
                         config.pots.cell_count_stride_px)
    plants = measure_plants(
        height,
        robust,
        labels,
        n,
        z,
        xy,
        footprint,
        cloud.valid,
        refs,
        plane_sigma,
        float(k),
        hc,
        config.pots,
        cells,
        corr_px,
        _image_roi_box(plant.shape, config.image_roi_ratio),
    )
    if k > 1 and hc.refine_full_resolution:
        plants = refine_tops(plants, labels, k, depth_in, cam_in, T, (low, seg.max_height_m),
                             plane_sigma, hc, corr_px)
    g, g_n, maxima = group_height(robust, cloud.valid, xy, plant, config.pots, cells)
    g_sigma = float("nan")
    if g_n:
        s = np.array([p.height_sigma_m for p in plants])
        g_sigma = float(
            np.hypot(np.std(maxima, ddof=1) / math.sqrt(g_n) if g_n > 1 else 0.0, np.median(s))
        )
    return GreenhouseResult(
        t_s=frame.t_s,
        ok=True,
        reason="",
        plants=tuple(plants),
        group_height_m=g - ref_m,
        group_height_sigma_m=g_sigma,
        notes=notes,
        plant_mask=plant,
        height_map_m=height,
        labels=labels,
        **common,
    )
