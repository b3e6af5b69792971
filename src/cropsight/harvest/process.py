"""One harvest step per frame: segmentation → route → crop height → lodging → set-point → map.

``process(frame, state, config)`` returns a :class:`~cropsight.harvest.result.HarvestResult`;
the per-run state (route tracker, on-line upright height, field map, the classifier) lives
in a :class:`HarvestState` the caller keeps. Scene-level failures (all stubble, all
standing crop, sky or dust, no valid depth) give ``ok=False`` with the reason; they never
raise. Bad inputs (a grey-only frame, an unrectified rig) raise as everywhere else.
"""

from __future__ import annotations

import math
import time

import cv2
import numpy as np

from cropsight.camera.frame import Frame
from cropsight.depth import (
    StereoConfig,
    disparity_to_depth,
    match_stereo,
    rig_disparity_geometry,
)
from cropsight.errors import InputError
from cropsight.harvest.config import HarvestConfig
from cropsight.harvest.field_map import FieldMap
from cropsight.harvest.height import (
    CropHeightGrid,
    RouteStrip,
    crop_height_grid,
    ground_transform,
    refine_route_with_height,
    terrain_slope,
    track_terrain_slope,
)
from cropsight.harvest.lodging import LodgingState, assess_lodging, update_upright_height
from cropsight.harvest.model import HarvestModel
from cropsight.harvest.result import HarvestResult
from cropsight.harvest.route import (
    GroundRoute,
    RouteTracker,
    detect_route,
    route_region_mask,
    route_to_ground_with_depth,
)
from cropsight.harvest.segmentation import segment
from cropsight.harvest.setpoint import header_setpoint
from cropsight.threads import threads_limit

__all__ = ["HarvestState", "process"]

#: overlay colours (RGB): harvested tint, crop tint, route line, ROI cells per lodging state
HARVESTED_TINT = np.array([255, 80, 40], np.float32)
CROP_TINT = np.array([40, 220, 80], np.float32)
TINT_WEIGHT = 0.35
ROUTE_RGB = (255, 0, 255)
#: SGBM searches disparities in multiples of this many pixels (OpenCV)
SGBM_DISPARITY_STEP = 16
STATE_OVERLAY_RGB = {LodgingState.UPRIGHT: (0, 200, 255), LodgingState.INCLINED: (255, 220, 0),
                     LodgingState.LODGED: (255, 0, 0), LodgingState.NONE: (128, 128, 128)}


class HarvestState:
    """Per-run state: classifier, route tracker, on-line upright height, terrain slope,
    field map."""

    def __init__(self, config: HarvestConfig = HarvestConfig(),
                 model: HarvestModel | None = None) -> None:
        if model is None:
            from cropsight.harvest.default_model import default_model

            model = default_model()
        self.model = model
        self.tracker = RouteTracker(config.tracker, config.tracker.jump_offset_m)
        self.field_map = FieldMap(config.field_map)
        self.upright_height_m: float | None = config.lodging.upright_height_m
        #: the run's terrain slope (x, y) rise/run from the harvested side and the frames
        #: behind it (:func:`~cropsight.harvest.height.track_terrain_slope`); None = none yet
        self.ground_slope_xy_ratio: tuple[float, float, int] | None = None
        self.crop_side: str = ""
        self.last_pose: np.ndarray | None = None
        self.last_t_s: float = math.nan


def _speed_mps(frame: Frame, state: HarvestState, default: float) -> float:
    speed = frame.meta.get("speed_mps")
    if speed is not None:
        return float(speed)
    if frame.pose is not None and state.last_pose is not None and frame.t_s > state.last_t_s:
        step = np.linalg.norm(frame.pose[:2, 3] - state.last_pose[:2, 3])
        return float(step / (frame.t_s - state.last_t_s))
    return default


def _depth_of(frame: Frame, disparity, config: HarvestConfig, intr):
    """(depth (H, W) float32 m, fx·b or None, seconds spent matching)."""
    if frame.depth is not None:
        return frame.depth, None, 0.0
    t0 = time.perf_counter()
    matched_scale = 1.0
    if disparity is None:
        disparity, matched_scale = _match(frame, config)
    cam, baseline, doffs = rig_disparity_geometry(frame.camera)
    depth = disparity_to_depth(np.asarray(disparity, np.float32), cam.fx, baseline, doffs)
    if depth.shape != intr.shape:
        raise InputError(f"disparity is {depth.shape[::-1]} but the camera is {intr.size}")
    # σ of a disparity matched at scale s is s⁻¹ full-size pixels: fx·b at the matched size
    return depth, cam.fx * baseline * matched_scale, time.perf_counter() - t0


def _match(frame: Frame, config: HarvestConfig) -> tuple[np.ndarray, float]:
    """(disparity (H, W) float32 full-size px, the scale it was matched at) of a stereo frame,
    matched at ``config.height.stereo_scale`` of its size (NaN = no match)."""
    scale = config.height.stereo_scale
    H, W = frame.left.shape[:2]
    small = (max(1, round(W * scale)), max(1, round(H * scale)))
    if scale >= 1 or small == (W, H):
        return match_stereo(frame.left, frame.right, config.height.stereo_preset,
                            rig=frame.camera).disparity, 1.0
    rig_disparity_geometry(frame.camera)  # the full-size rig must be rectified
    preset = StereoConfig.preset(config.height.stereo_preset)
    step = SGBM_DISPARITY_STEP
    preset = preset.replace(
        min_disparity_px=math.floor(preset.min_disparity_px * scale),
        num_disparities=max(step, math.ceil(preset.num_disparities * scale / step) * step))
    left = cv2.resize(frame.left, small, interpolation=cv2.INTER_AREA)
    right = cv2.resize(frame.right, small, interpolation=cv2.INTER_AREA)
    low = match_stereo(left, right, preset).disparity
    full = cv2.resize(low, (W, H), interpolation=cv2.INTER_LINEAR)  # NaN spreads: holes grow
    full *= np.float32(W / small[0])
    return full, small[0] / W


def _upright_estimate_surfaces(grid: CropHeightGrid, depth, intr, T, strip: RouteStrip, crop,
                               config: HarvestConfig, slope) -> list[np.ndarray]:
    """Cell surfaces (NaN = none) to estimate H from, in order: the wider crop view of
    ``config.lodging.estimate_across_m`` (when set and it has heights), then the ROI's
    (taken when the wider view gives no estimate, e.g. its top percentile is an outlier)."""
    lod = config.lodging
    roi = np.where(grid.valid, grid.surface_m, np.nan)
    if lod.estimate_across_m is None:
        return [roi]
    wide_cfg = config.height.replace(
        edge_margin_m=lod.estimate_across_m[0], header_width_m=lod.estimate_across_m[1],
        look_ahead_m=lod.estimate_y_m, stride_px=lod.estimate_stride_px, surface_filter=False,
        min_covered_ratio=0.0)
    wide = crop_height_grid(depth, intr, T, strip, crop, wide_cfg, ground_slope_xy_ratio=slope)
    if not wide.ok:
        return [roi]
    return [np.where(wide.valid, wide.surface_m, np.nan), roi]


def _plausible_or(refined: GroundRoute, route: GroundRoute, config: HarvestConfig):
    """The refined route unless it turns further from travel than a route may."""
    if abs(refined.angle_deg) > config.route.max_route_angle_deg:
        return route
    return refined


def _route_dict(img_route, ground: GroundRoute, tracked) -> dict:
    return {
        "ok": bool(img_route.ok and ground.ok), "reason": img_route.reason or ground.reason,
        "angle_deg": img_route.angle_deg, "offset_px": img_route.offset_px,
        "endpoints_px": [list(p) for p in img_route.endpoints_px],
        "inlier_ratio": img_route.inlier_ratio, "unharvested_ratio": img_route.unharvested_ratio,
        "unharvested_side": img_route.unharvested_side,
        "ground_angle_deg": ground.angle_deg, "ground_offset_m": ground.offset_m,
        "ground_endpoints_m": [list(p) for p in ground.endpoints_m],
        "tracked_ok": tracked.ok, "tracked_angle_deg": tracked.angle_deg,
        "tracked_offset_m": tracked.offset, "tracked_rejected": tracked.rejected,
        "tracked_reason": tracked.reason,
    }


def process(
    frame: Frame,
    state: HarvestState,
    config: HarvestConfig = HarvestConfig(),
    *,
    disparity: np.ndarray | None = None,
    overlays: bool = False,
) -> HarvestResult:
    """Run the harvest step on one frame (stereo pair, or colour + depth).

    ``disparity`` (H, W) float32 px of the rectified left image skips stereo matching when
    the camera already gives it. ``overlays`` adds debug images (segmentation, route,
    ROI cells) to the result. BLAS and the compiled kernels run on ``config.blas_threads``
    and ``config.kernel_threads`` threads meanwhile (:func:`cropsight.threads.threads_limit`).
    """
    with threads_limit(config.blas_threads, config.kernel_threads):
        return _process(frame, state, config, disparity, overlays)


def _process(frame: Frame, state: HarvestState, config: HarvestConfig,
             disparity: np.ndarray | None, overlays: bool) -> HarvestResult:
    if not isinstance(frame, Frame):
        raise InputError(f"process needs a Frame, got {type(frame).__name__}")
    timings: dict[str, float] = {}
    t_start = time.perf_counter()
    image = frame.left if frame.is_stereo else frame.color
    if image is None or image.ndim != 3:
        raise InputError("harvest needs a colour image (RGB left image or colour frame)")
    if frame.is_stereo:
        intr, _, _ = rig_disparity_geometry(frame.camera)
    else:
        intr = frame.camera.undistorted() if frame.camera.distortion else frame.camera
    H_img, W_img = image.shape[:2]
    T, up_source = ground_transform(frame.attitude, config.mount)

    t0 = time.perf_counter()
    seg = segment(image, state.model.classifier, state.model.segmentation)
    timings["segmentation_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    prob = seg.probability_map()
    h, w = prob.shape
    region = route_region_mask(intr, T, (w, h), config.route)
    img_route = detect_route(prob, config.route, frame_size=(W_img, H_img), valid=region)
    timings["route_s"] = time.perf_counter() - t0
    depth = fxb = None
    timings["depth_s"] = 0.0
    ground = GroundRoute(False, img_route.reason)
    if img_route.ok:
        depth, fxb, timings["depth_s"] = _depth_of(frame, disparity, config, intr)
        t0 = time.perf_counter()
        ground = route_to_ground_with_depth(img_route, depth, intr, T, config.route)
        timings["route_s"] += time.perf_counter() - t0
    if ground.ok:
        if config.refine.enabled:
            t0 = time.perf_counter()
            ref = config.refine
            passes = [ref]
            if ref.coarse_half_width_m > ref.half_width_m:  # wide, sparse pass first
                passes.insert(0, ref.replace(half_width_m=ref.coarse_half_width_m,
                                             stride_px=ref.coarse_stride_px))
            for cfg_pass in passes:
                strip0 = RouteStrip.from_route(ground, img_route.unharvested_side,
                                               config.route.reference_x_m,
                                               config.route.reference_y_m)
                ground = _plausible_or(
                    refine_route_with_height(ground, strip0, depth, intr, T, cfg_pass,
                                             config.route.reference_x_m,
                                             config.route.reference_y_m), ground, config)
            timings["route_s"] += time.perf_counter() - t0
    has = ground.ok
    tracked = state.tracker.update(frame.t_s, ground.angle_deg if has else None,
                                   ground.offset_m if has else None)
    if has:
        state.crop_side = img_route.unharvested_side

    strip = None
    if has:
        strip = RouteStrip.from_route(ground, img_route.unharvested_side,
                                      config.route.reference_x_m, config.route.reference_y_m)
    elif tracked.ok and state.crop_side:
        strip = RouteStrip.from_route(GroundRoute(True, "", tracked.angle_deg, tracked.offset),
                                      state.crop_side, config.route.reference_x_m,
                                      config.route.reference_y_m)

    grid: CropHeightGrid | None = None
    lodging = None
    setpoint = None
    if strip is None:
        height_reason = "no route: the ROI (crop side of the cut edge) is undefined"
    else:
        if depth is None:
            depth, fxb, timings["depth_s"] = _depth_of(frame, disparity, config, intr)
        t0 = time.perf_counter()
        crop = seg.class_map((W_img, H_img)) != 0
        slope = (0.0, 0.0)
        if config.height.terrain_slope:
            fit = terrain_slope(depth, intr, T, strip, ~crop, config.height)
            state.ground_slope_xy_ratio = track_terrain_slope(state.ground_slope_xy_ratio, fit,
                                                              config.height)
            if state.ground_slope_xy_ratio is not None:
                slope = state.ground_slope_xy_ratio[:2]
        grid = crop_height_grid(depth, intr, T, strip, crop, config.height, fx_baseline_m=fxb,
                                up_source=up_source, ground_slope_xy_ratio=slope)
        timings["height_s"] = time.perf_counter() - t0
        height_reason = grid.reason

        t0 = time.perf_counter()
        if config.lodging.upright_height_m is None and grid.ok:
            for surface in _upright_estimate_surfaces(grid, depth, intr, T, strip, crop, config,
                                                      slope):
                state.upright_height_m = update_upright_height(
                    surface, state.upright_height_m, config.lodging)
                if state.upright_height_m is not None:
                    break
        lodging = assess_lodging(grid.surface_m, grid.valid, grid.origin_xy_m, grid.cell_m,
                                 config.lodging, state.upright_height_m)
        timings["lodging_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        speed = _speed_mps(frame, state, config.setpoint.default_speed_mps)
        _, cy = grid.cell_centres()
        setpoint = header_setpoint(lodging.states, grid.surface_m, cy, lodging.upright_height_m,
                                   speed, config.setpoint, config.height)
        timings["setpoint_s"] = time.perf_counter() - t0

        if frame.pose is not None and config.field_map.enabled and grid.ok:
            t0 = time.perf_counter()
            cx, cy = grid.cell_centres()
            state.field_map.add(frame.pose, cx, cy, np.where(grid.valid, grid.mean_m, np.nan),
                                lodging.states)
            timings["field_map_s"] = time.perf_counter() - t0
    if frame.pose is not None:
        state.last_pose, state.last_t_s = frame.pose, frame.t_s

    overlay_images = None
    if overlays:
        overlay_images = _overlays(image, seg.class_map((W_img, H_img)), img_route, grid,
                                   lodging, intr, T)
    timings["total_s"] = time.perf_counter() - t_start

    reasons = [r for r in (img_route.reason if not img_route.ok else ground.reason,
                           "" if grid is not None and grid.ok else height_reason) if r]
    route_ok = img_route.ok and ground.ok
    return HarvestResult(
        t_s=frame.t_s, ok=bool(route_ok and grid is not None and grid.ok),
        reason="; ".join(reasons),
        route=_route_dict(img_route, ground, tracked),
        height=grid.summary() if grid is not None else {"ok": False, "reason": height_reason},
        lodging=lodging.summary() if lodging is not None else {"ok": False,
                                                              "reason": height_reason},
        polygons=[r.to_dict() for r in lodging.regions] if lodging is not None else [],
        setpoint=setpoint.to_dict() if setpoint is not None else {"ok": False,
                                                                  "reason": height_reason},
        timings=timings, up_source=up_source, grid=grid,
        states=lodging.states if lodging is not None else None, overlays=overlay_images,
    )


def _overlays(image, class_map, img_route, grid, lodging, intr, T) -> dict[str, np.ndarray]:
    """Segmentation tint + route line; ROI cell centres coloured by lodging state."""
    tint = np.where((class_map != 0)[..., None], CROP_TINT, HARVESTED_TINT)
    seg = (image.astype(np.float32) * (1 - TINT_WEIGHT) + tint * TINT_WEIGHT).astype(np.uint8)
    if img_route.ok and len(img_route.endpoints_px) == 2:
        a, b = img_route.endpoints_px
        cv2.line(seg, tuple(int(round(c)) for c in a), tuple(int(round(c)) for c in b),
                 ROUTE_RGB, 2, cv2.LINE_AA)
    out = {"segmentation": seg}
    if grid is not None:
        roi = image.copy()
        cx, cy = grid.cell_centres()
        X, Y = np.meshgrid(cx, cy)
        Z = np.nan_to_num(grid.surface_m, nan=0.0)
        sel = grid.in_roi
        pts = np.stack([X[sel], Y[sel], Z[sel]], 1)
        T_cg = np.linalg.inv(T)
        cam = pts @ T_cg[:3, :3].T + T_cg[:3, 3]
        front = cam[:, 2] > 0
        uv = intr.project(cam[front])
        states = (lodging.states[sel][front] if lodging is not None
                  else np.zeros(int(front.sum()), np.uint8))
        for (u, v), s in zip(uv, states, strict=True):  # one marker per ROI cell (a few hundred)
            if np.isfinite(u) and np.isfinite(v):
                cv2.circle(roi, (int(u), int(v)), 2, STATE_OVERLAY_RGB[LodgingState(int(s))], -1)
        out["roi_cells"] = roi
    return out


#: `cropsight demo`: frames of the synthetic harvest run (480×270, seed distinct from tests)
DEMO_FRAMES_COUNT = 3
DEMO_SEED = 7
DEMO_STEP_M = 0.5


def demo_tiles() -> list[tuple[str, np.ndarray]]:
    """`cropsight demo` step: harvest on a short synthetic run → overlays and field map tiles."""
    from cropsight.synth.harvest import HarvestSceneConfig, render_harvest

    cfg = HarvestConfig()
    state = HarvestState(cfg)
    res = None
    for i in range(DEMO_FRAMES_COUNT):
        scene = HarvestSceneConfig(width_px=480, height_px=270,
                                   route_offset_m=0.8, lodged_patches=2)
        s = render_harvest(scene, seed=DEMO_SEED)
        f = s.render.to_frame(float(i))
        pose = np.eye(4)
        pose[1, 3] = i * DEMO_STEP_M
        frame = Frame(t_s=f.t_s, camera=f.camera, left=f.left, right=f.right,
                      attitude=f.attitude, pose=pose)
        res = process(frame, state, cfg, overlays=True)
    tiles = [("harvest: segmentation + route", res.overlays["segmentation"])]
    if "roi_cells" in res.overlays:
        tiles.append((f"ROI cells (lodged {res.lodging.get('lodged_ratio', 0):.0%})",
                      res.overlays["roi_cells"]))
    if state.field_map.frames_count:
        tiles.append(("field map", state.field_map.image(pixels_per_cell=4)))
    return tiles
