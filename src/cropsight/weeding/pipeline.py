"""The weeding pipeline of 003_: pre-process → segment → extract plants → (leaves, veins,
refine) → classify → stems in the ground and tool frames. One call per frame."""

from __future__ import annotations

import time

import cv2
import numpy as np

from cropsight.camera.frame import Frame
from cropsight.camera.intrinsics import Intrinsics
from cropsight.cloud.filters import neighbour_count_filter, usable_area_mask
from cropsight.errors import ConfigError, InputError
from cropsight.threads import threads_limit
from cropsight.vision.colour_logistic import ColourLogisticModel
from cropsight.vision.indices import check_rgb
from cropsight.weeding.config import PlantingPriorConfig, WeedingConfig
from cropsight.weeding.extraction import above_ground_map, extract_plants, regroup_at_crowns
from cropsight.weeding.planting import beyond_row_ends, fit_crop_rows, planting_grid_stems
from cropsight.weeding.preprocess import prefilter_depth, register_colour_to_depth
from cropsight.weeding.result import Plant, WeedingResult
from cropsight.weeding.segmentation import segment_vegetation
from cropsight.weeding.stems import (
    canopy_top_stems,
    crown_points,
    crown_spreads,
    footprint_stems,
    ground_to_pixels,
    ground_to_tool,
    stems_to_ground,
    truncated_crown_stems,
    view_distance,
)

__all__ = ["WeedingPipeline", "process_weeding", "merge_crop_pieces", "crops_touch",
           "off_row_crowns_join"]

_M_TO_MM = 1000.0


class WeedingPipeline:
    """Holds the config, the Eq. 6 colour model and the crop classifier across frames.

    ``classifier`` is a :class:`~cropsight.weeding.classify.CropClassifier` (or None: plants
    are then reported without a class); ``always_features`` computes the plant feature
    matrix even without a classifier (training sets).
    """

    def __init__(self, config: WeedingConfig | None = None,
                 colour_model: ColourLogisticModel | None = None, classifier=None, *,
                 always_features: bool = False) -> None:
        self.config = config if config is not None else WeedingConfig()
        self.always_features = always_features  # the feature matrix even without a classifier
        self.colour_model = colour_model if colour_model is not None else (
            ColourLogisticModel.default(self.config.segmentation.colour))
        if classifier is None and self.config.default_crop is not None:
            from cropsight.weeding.default_model import default_classifier

            classifier = default_classifier(self.config.default_crop)
        self.classifier = classifier
        if classifier is not None and getattr(classifier, "with_leaves", False) != (
                self.config.extract_leaves):
            raise ConfigError(
                f"the crop classifier was trained with extract_leaves="
                f"{classifier.with_leaves} but the config has {self.config.extract_leaves}: "
                "set extract_leaves to match or retrain (`cropsight train weeding`)")

    def _view_edge(self, shape: tuple[int, int]) -> np.ndarray:
        """(H, W) bool: the band of ``view_edge_px`` inside the image border and (when used)
        the usable-area circle; cached per shape."""
        cache = self.__dict__.setdefault("_edge_cache", {})
        if shape not in cache:
            pre = self.config.preprocess
            inside = usable_area_mask(shape, pre.usable_area) if pre.use_usable_area else (
                np.ones(shape, bool))
            inside[0, :] = inside[-1, :] = inside[:, 0] = inside[:, -1] = False
            r = 2 * self.config.extraction.view_edge_px + 1
            core = cv2.erode(inside.astype(np.uint8), np.ones((r, r), np.uint8)).astype(bool)
            cache[shape] = inside & ~core
        return cache[shape]

    def _view_distance(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) distance to the edge of the view (image border and, when used, the
        usable-area circle), px, and (H, W, 2) outward direction; cached per shape."""
        cache = self.__dict__.setdefault("_distance_cache", {})
        if shape not in cache:
            pre = self.config.preprocess
            inside = usable_area_mask(shape, pre.usable_area) if pre.use_usable_area else (
                np.ones(shape, bool))
            cache[shape] = view_distance(inside)
        return cache[shape]

    def _fail(self, t_s: float, reason: str, t0: float, **kw) -> WeedingResult:
        return WeedingResult(t_s=t_s, ok=False, reason=reason,
                             process_time_s=time.perf_counter() - t0, **kw)

    def process(self, frame: Frame) -> WeedingResult:
        """One RGB-D frame → :class:`WeedingResult` (scene failures give ``ok=False``). BLAS
        and the compiled kernels run on ``config.blas_threads`` and ``config.kernel_threads``
        threads meanwhile (:func:`cropsight.threads.threads_limit`)."""
        with threads_limit(self.config.blas_threads, self.config.kernel_threads):
            return self._process(frame)

    def _process(self, frame: Frame) -> WeedingResult:
        t0 = time.perf_counter()
        if not isinstance(frame, Frame):
            raise InputError(f"process needs a cropsight Frame, got {type(frame).__name__}")
        cfg = self.config
        if frame.color is None:
            return self._fail(frame.t_s, "frame has no colour image", t0)
        if frame.depth is None:
            return self._fail(frame.t_s, "frame has no depth: stems in mm need depth", t0)
        if not isinstance(frame.camera, Intrinsics):
            raise InputError("the weeding pipeline needs an RGB-D frame (Intrinsics camera)")
        rgb = check_rgb(frame.color, "frame.color")
        depth = frame.depth
        if frame.depth_camera is not None:
            camera = frame.depth_camera
            rgb = register_colour_to_depth(rgb, frame.camera, depth, camera, frame.T_color_depth)
        else:
            camera = frame.camera
        pre = cfg.preprocess
        saturated = float(np.mean(np.all(rgb >= pre.saturation_level, axis=2)))
        if saturated > pre.max_saturated_ratio:
            return self._fail(frame.t_s, f"colour image saturated ({saturated:.0%} of pixels)", t0)
        unfiltered = prefilter_depth(depth, camera, rgb, pre)
        cloud = neighbour_count_filter(unfiltered, pre.neighbour_count) if (
            pre.use_neighbour_count) else unfiltered
        valid_ratio = cloud.n_valid / depth.size
        if valid_ratio < pre.min_valid_ratio:
            return self._fail(frame.t_s, f"too little valid depth after filtering "
                              f"({valid_ratio:.1%} of pixels)", t0)
        seg = segment_vegetation(cloud, self.colour_model, cfg.segmentation, unfiltered)
        if not seg.ok or seg.ground is None or not seg.ground.ok:
            return self._fail(frame.t_s, seg.reason or "no ground plane", t0,
                              segmentation_mode=seg.mode)
        ground = seg.ground
        pixel_m = ground.camera_height_m / camera.fx
        hmap = above_ground_map(seg.height_m, seg.vegetation)
        ext = extract_plants(hmap, seg.vegetation, pixel_m, cfg.extraction)
        common = dict(
            segmentation_mode=seg.mode, camera_height_m=ground.camera_height_m,
            ground_normal_camera=tuple(float(v) for v in ground.normal),
            T_ground_camera=np.array(ground.T_ground_camera, dtype=np.float64),
            ground_tilt_deg=float(np.degrees(np.arccos(min(1.0, abs(float(ground.normal[2])))))),
            vegetation_ratio=float(seg.vegetation.mean()), vegetation=seg.vegetation,
            labels=ext.labels, assumptions=tuple(frame.meta.get("assumptions", ())),
        )
        if ext.count == 0:
            return self._fail(frame.t_s, "no plants: no vegetation above the ground", t0,
                              **common)
        plants, features, labels = self._plants(ext, seg, hmap, cloud, camera, pixel_m, rgb)
        common["labels"] = labels  # after crop pieces were joined or regrouped
        if features is not None:
            common.update(features=features, leaf_labels=features.leaf_labels)
        reason = seg.reason
        ok = True
        if self.classifier is not None and not any(p.is_crop for p in plants):
            ok, reason = False, f"no crop plant among {len(plants)} plants (all weeds)"
        return WeedingResult(t_s=frame.t_s, ok=ok, reason=reason, plants=tuple(plants),
                             process_time_s=time.perf_counter() - t0, **common)

    def _plants(self, ext, seg, hmap, cloud, camera, pixel_m, rgb):
        """Plants, their features (or None) and the (H, W) plant labels they refer to."""
        cfg = self.config
        k = ext.count
        lab = ext.labels
        stems_px = ext.stems_px
        refined = np.zeros(k, bool)
        leaf_counts = np.zeros(k, int)
        features = None
        if cfg.extract_leaves or self.classifier is not None or self.always_features:
            from cropsight.weeding.features import plant_features

            features = plant_features(rgb, seg, ext, pixel_m, cfg, cloud=cloud, camera=camera)
            stems_px = features.stems_px
            refined = features.refined
            leaf_counts = features.leaf_counts
        ground = seg.ground
        prob = np.full(k, np.nan)
        origin = np.arange(k)  # each plant's row in ext after merging / splitting
        if self.classifier is not None and features is not None:
            prob = self.classifier.predict_proba(features)
            spacing = cfg.extraction.crop_spacing_m
            crop = prob > cfg.classifier.crop_threshold
            # crowns regroup only crops that touch; apart, pieces join by planting distance
            # (regrouping separate young plants let a short one fail the crown height-share
            # test and its pixels, within crown_reach_m, join its neighbour's crown: lettuce
            # bed 50002, two stems 123 px apart became one plant between them)
            if spacing is not None and cfg.extraction.crown_regroup and crops_touch(
                    lab, ext.components, crop, stems_to_ground(stems_px, camera, ground),
                    spacing):
                lab, source, n_crowns = regroup_at_crowns(lab, hmap, crop, pixel_m, spacing,
                                                          cfg.extraction)
                crowns = np.arange(source.size) < n_crowns
                features = _split_features(features, source, crowns)
                prob, leaf_counts, k = prob[source], features.leaf_counts, source.size
                refined = refined[source] & ~crowns
                origin = origin[source]
                stems_px = np.where(crowns[:, None], _image_centroids(lab, k),
                                    stems_px[source])
                if cfg.planting.enabled and cfg.extraction.crown_row_join:
                    owner = off_row_crowns_join(
                        lab, ext.components, n_crowns, canopy_top_stems(
                            lab, cloud.xyz, cloud.valid, k, ground, camera,
                            cfg.extraction.stem_top_share,
                            cfg.extraction.stem_height_power)[0], cfg.planting)
                    # off-row crowns join an on-row one
                    lab, features, prob, refined, origin, stems_px = _join_plants(
                        owner, lab, features, prob, refined, origin, stems_px)
                    leaf_counts, k = features.leaf_counts, prob.size
            elif spacing is not None:
                owner = merge_crop_pieces(
                    stems_to_ground(stems_px, camera, ground), np.bincount(
                        lab.ravel(), minlength=k + 1)[1:], crop, spacing)
                lab, features, prob, refined, origin, stems_px = _join_plants(
                    owner, lab, features, prob, refined, origin, stems_px)
                leaf_counts, k = features.leaf_counts, prob.size
        on = lab > 0
        plant_ids = lab[on]
        area_px = np.bincount(plant_ids, minlength=k + 1)[1:]
        # canopy height from measured depth only: the map fills pixels without depth with
        # the frame's median vegetation height (for the wavelet), which is not this plant's
        measured = on & np.isfinite(seg.height_m)
        hmax_all = np.full(k + 1, -np.inf, np.float32)
        np.maximum.at(hmax_all, lab[measured], hmap[measured])  # no sort needed
        hmax = np.where(np.isfinite(hmax_all[1:]), np.maximum(hmax_all[1:], 0), np.nan)
        p_ground = stems_to_ground(stems_px, camera, ground)
        touches = np.zeros(k + 1, bool)  # plants with pixels on the view's edge band
        touches[np.unique(lab[self._view_edge(lab.shape)])] = True
        cut_by_view = touches[1:]
        if cfg.extraction.stem_from in ("footprint", "canopy_top"):
            if cfg.extraction.stem_from == "footprint":
                foot_g, foot_px = footprint_stems(lab, cloud.xyz, cloud.valid, k, ground, camera)
            elif cfg.extraction.stem_view_truncation:
                dist, out = self._view_distance(lab.shape)
                floor = None
                crown = crown_points(lab, cloud.xyz, cloud.valid, k, ground,
                                     cfg.extraction.stem_top_share,
                                     cfg.extraction.stem_height_power)
                if cfg.extraction.stem_spread_from_whole and np.isfinite(prob).any():
                    # a crown the view cuts spreads at least like the crops seen whole
                    called = prob > cfg.classifier.crop_threshold
                    spread = crown_spreads(lab, cloud.xyz, cloud.valid, k, ground,
                                           cfg.extraction.stem_top_share,
                                           cfg.extraction.stem_height_power, points=crown)
                    ref = spread[called & ~cut_by_view & np.isfinite(spread)]
                    if ref.size:
                        floor = np.where(called & cut_by_view, float(np.median(ref)), 0.0)
                foot_g, foot_px = truncated_crown_stems(
                    lab, cloud.xyz, cloud.valid, k, ground, camera,
                    cfg.extraction.stem_top_share, dist, out,
                    cfg.extraction.stem_truncation_reach_sigmas,
                    height_power=cfg.extraction.stem_height_power, spread_floor_m=floor,
                    points=crown)
                if (cfg.extraction.stem_row_ends and cfg.planting.enabled
                        and np.isfinite(prob).any()):
                    # leaves of a neighbour past the row's end in view leave the end crop
                    T = np.asarray(ground.T_ground_camera, np.float64)
                    gxy = (cloud.xyz.reshape(-1, 3).astype(np.float64) @ T[:2, :3].T
                           + T[:2, 3]).reshape(lab.shape + (2,))
                    gxy[~cloud.valid] = np.nan
                    beyond = beyond_row_ends(lab, gxy, foot_g[:, :2],
                                             prob > cfg.classifier.crop_threshold,
                                             cfg.planting)
                    if beyond.any():
                        foot_g, foot_px = truncated_crown_stems(
                            np.where(beyond, 0, lab), cloud.xyz, cloud.valid, k, ground,
                            camera, cfg.extraction.stem_top_share, dist, out,
                            cfg.extraction.stem_truncation_reach_sigmas,
                            height_power=cfg.extraction.stem_height_power,
                            spread_floor_m=floor)
            else:
                foot_g, foot_px = canopy_top_stems(lab, cloud.xyz, cloud.valid, k, ground,
                                                   camera, cfg.extraction.stem_top_share,
                                                   cfg.extraction.stem_height_power)
            # a plant cut by the edge of the view has a footprint centroid pulled inward;
            # its image centroid (whose parallax points outward) is the better estimate,
            # unless the crown fit took the cut into account
            use = ~refined & np.isfinite(foot_px).all(axis=1)
            if not (cfg.extraction.stem_from == "canopy_top"
                    and cfg.extraction.stem_view_truncation):
                use &= ~cut_by_view
            stems_px = np.where(use[:, None], foot_px, stems_px)
            p_ground = np.where(use[:, None], foot_g, p_ground)
        if (cfg.planting.enabled and cfg.planting.plant_spacing_m is not None
                and np.isfinite(prob).any()):
            # crops on a row stand at the planting distance: stems fused with the grid
            sigma = np.where(cut_by_view, cfg.planting.stem_sigma_m[1],
                             cfg.planting.stem_sigma_m[0])
            fused = planting_grid_stems(p_ground[:, :2], prob > cfg.classifier.crop_threshold,
                                        sigma, cfg.planting)
            moved = np.any(fused != p_ground[:, :2], axis=1)
            if moved.any():
                p_ground = p_ground.copy()
                p_ground[moved] = np.column_stack([fused[moved], np.zeros(int(moved.sum()))])
                stems_px = stems_px.copy()
                stems_px[moved] = ground_to_pixels(
                    p_ground[moved], np.asarray(ground.T_ground_camera, np.float64), camera)
        p_tool = ground_to_tool(p_ground, cfg.tool)
        # canopy radius: bounding circle of the plant's points on the ground plane
        T = ground.T_ground_camera
        sel = cloud.valid & (lab > 0)
        xy = (cloud.xyz[sel] @ T[:3, :3].T.astype(np.float32) + T[:3, 3].astype(np.float32))
        ids = lab[sel]
        order = np.argsort(ids, kind="stable")
        pts_sorted = np.ascontiguousarray(xy[order, :2])
        bounds = np.searchsorted(ids[order], np.arange(1, k + 2))
        radius = np.full(k, np.nan)
        for i in range(k):
            pts = pts_sorted[bounds[i]:bounds[i + 1]]
            if len(pts) >= 3:
                radius[i] = cv2.minEnclosingCircle(pts.astype(np.float32))[1]
        is_crop: list[bool | None] = [None] * k
        if self.classifier is not None and features is not None:
            crop = prob > cfg.classifier.crop_threshold
            if cfg.planting.enabled and crop.any():  # crops off every row are weeds
                idx = np.flatnonzero(crop)
                crop[idx[~fit_crop_rows(p_ground[idx, :2], cfg.planting).on_row]] = False
            is_crop = [bool(c) for c in crop]
        out = []
        for i in range(k):
            out.append(Plant(
                plant_id=i + 1, is_crop=is_crop[i], crop_prob=float(prob[i]),
                stem_u_px=float(stems_px[i, 0]), stem_v_px=float(stems_px[i, 1]),
                stem_x_mm=float(p_ground[i, 0] * _M_TO_MM),
                stem_y_mm=float(p_ground[i, 1] * _M_TO_MM),
                tool_x_mm=float(p_tool[i, 0] * _M_TO_MM), tool_y_mm=float(p_tool[i, 1] * _M_TO_MM),
                canopy_height_m=float(hmax[i]), canopy_radius_m=float(radius[i]),
                area_m2=float(area_px[i] * pixel_m * pixel_m), leaf_count=int(leaf_counts[i]),
                refined=bool(refined[i]), from_wavelet=bool(ext.from_wavelet[origin[i]]),
                area_px=int(area_px[i]), cut_by_view=bool(cut_by_view[i]),
            ))
        return out, features, lab


def crops_touch(labels: np.ndarray, components: np.ndarray, is_crop: np.ndarray,
                stems_ground_m: np.ndarray, spacing_m: float) -> bool:
    """Whether two crops touch: one vegetation component holds two crop plants whose stems
    lie at least ``spacing_m`` apart on the ground (two plants, not two pieces of one).

    Args:
        labels: (H, W) int32 plant k + 1 (0 = none), K plants, each inside one component;
        components: (H, W) int32 connected vegetation components; is_crop: (K,) bool;
        stems_ground_m: (K, 3) ground frame, m (NaN = no stem); spacing_m: the crop's
        planting distance, m.
    """
    if labels.shape != components.shape:
        raise InputError(f"labels {labels.shape} and components {components.shape} must "
                         "match")
    is_crop = np.asarray(is_crop, bool)
    k = is_crop.size
    stems_g = np.asarray(stems_ground_m, np.float64)
    if stems_g.ndim != 2 or stems_g.shape[0] != k or stems_g.shape[1] < 2:
        raise InputError(f"stems must be (K, 2 or 3) ground m for K = {k} plants, got "
                         f"{stems_g.shape}")
    if labels.size and int(labels.max()) > k:
        raise InputError(f"labels hold plant {int(labels.max())} but is_crop has {k}")
    plant_comp = np.zeros(k + 1, np.int64)
    on = labels > 0
    plant_comp[labels[on]] = components[on]
    idx = np.flatnonzero(is_crop & np.isfinite(stems_g[:, :2]).all(axis=1))
    if idx.size < 2:
        return False
    c = plant_comp[idx + 1]
    d = np.hypot(*(stems_g[idx, None, :2] - stems_g[None, idx, :2]).transpose(2, 0, 1))
    return bool(np.any((c[:, None] == c[None, :]) & (d >= spacing_m)))


def off_row_crowns_join(labels: np.ndarray, components: np.ndarray, n_crowns: int,
                        stems_ground_m: np.ndarray, planting: PlantingPriorConfig
                        ) -> np.ndarray:
    """(K,) index of the plant each plant joins (itself when it stays): a crown off every
    row fitted to the crowns' stems joins the nearest on-row crown of its vegetation
    component.

    Args:
        labels: (H, W) int32 plant k + 1 (0 = none), K plants, the first ``n_crowns`` of
        them crowns (:func:`~cropsight.weeding.extraction.regroup_at_crowns`);
        components: (H, W) int32 connected vegetation components; stems_ground_m: (K, 3)
        ground-frame stems, m (NaN = none); planting: the row fit.

    Crops stand on rows, so a crown seed off the row in a canopy that touches on-row crowns
    is a leaf bulge of one of them (a tall broccoli's outer leaves, 23-27 DAT), not a plant;
    the planting prior would call it a weed and drop its leaves from their plant. A crown
    alone in its component stays (a weed the classifier took for a crop: the prior rejects
    it later). Without rows (fewer than ``min_row_crops`` crowns on a line) nothing joins.
    """
    if labels.shape != components.shape:
        raise InputError(f"labels {labels.shape} and components {components.shape} must "
                         "match")
    stems_g = np.asarray(stems_ground_m, np.float64)
    k = stems_g.shape[0]
    if stems_g.ndim != 2 or stems_g.shape[1] < 2 or not 0 <= n_crowns <= k:
        raise InputError(f"stems must be (K, 2 or 3) ground m with n_crowns <= K, got "
                         f"{stems_g.shape} and {n_crowns}")
    owner = np.arange(k)
    if n_crowns < planting.min_row_crops:
        return owner
    rows = fit_crop_rows(stems_g[:n_crowns, :2], planting)
    on = rows.on_row & np.isfinite(stems_g[:n_crowns, :2]).all(axis=1)
    if rows.count == 0 or on.all() or not on.any():
        return owner
    # each crown's component: the one holding most of its pixels
    sel = (labels > 0) & (labels <= n_crowns) & (components > 0)
    pairs = np.stack([labels[sel], components[sel]], axis=1)
    uniq, counts = np.unique(pairs, axis=0, return_counts=True)
    comp = np.zeros(n_crowns + 1, np.int64)
    best = np.zeros(n_crowns + 1, np.int64)
    for (pid, c), n in zip(uniq, counts, strict=True):
        if n > best[pid]:
            best[pid], comp[pid] = n, c
    on_idx = np.flatnonzero(on)
    for i in np.flatnonzero(~on):
        same = on_idx[comp[on_idx + 1] == comp[i + 1]] if comp[i + 1] > 0 else on_idx[:0]
        if same.size and np.isfinite(stems_g[i, :2]).all():
            owner[i] = same[np.argmin(np.hypot(*(stems_g[same, :2] - stems_g[i, :2]).T))]
    return owner


def merge_crop_pieces(stems_ground_m: np.ndarray, area_px: np.ndarray, is_crop: np.ndarray,
                      spacing_m: float) -> np.ndarray:
    """(K,) index of the piece that each plant piece joins (itself when it stays alone):
    crop pieces closer than ``spacing_m`` are one plant.

    Args:
        stems_ground_m: (K, 3) ground-frame stems, m; area_px: (K,) piece areas;
        is_crop: (K,) bool; spacing_m: the crop's planting distance below which two crop
        stems cannot be two plants, m.

    Crop pieces, biggest first, seed a plant unless a seed lies within ``spacing_m``; every
    other crop piece joins its nearest seed. Weeds and pieces without a stem stay alone.
    """
    k = len(area_px)
    xy = np.asarray(stems_ground_m, np.float64).reshape(-1, 3)[:, :2]
    crop = np.asarray(is_crop, bool) & np.isfinite(xy).all(axis=1)
    owner = np.arange(k)
    order = np.flatnonzero(crop)[np.argsort(-np.asarray(area_px)[crop], kind="stable")]
    seeds: list[int] = []
    for i in order:
        if seeds and np.min(np.hypot(*(xy[seeds] - xy[i]).T)) < spacing_m:
            continue
        seeds.append(int(i))
    if seeds:
        s = np.asarray(seeds)
        for i in order:
            owner[i] = s[np.argmin(np.hypot(*(xy[s] - xy[i]).T))]
    return owner


def _image_centroids(labels: np.ndarray, count: int) -> np.ndarray:
    """(K, 2) image centroid (u, v) of plants 1..K of ``labels``, px (NaN when empty)."""
    rr, cc = np.nonzero(labels)
    ids = labels[rr, cc]
    n = np.bincount(ids, minlength=count + 1)[1:count + 1].astype(float)
    n[n == 0] = np.nan
    return np.stack([np.bincount(ids, cc, count + 1)[1:count + 1] / n,
                     np.bincount(ids, rr, count + 1)[1:count + 1] / n], axis=1)


def _split_features(features, source: np.ndarray, crowns: np.ndarray):
    """PlantFeatures after the crown regrouping: each new plant takes the canopy and matrix
    rows of its source plant (the classifier has spoken for it); the leaves go to the first
    new plant that took their plant's row (−1 when none did) and are counted there."""
    import dataclasses

    first = np.full(features.matrix.shape[0], -1)
    order = np.arange(source.size)[::-1]
    first[source[order]] = order
    leaf_plant = first[features.leaf_plant] if features.leaf_plant.size else (
        features.leaf_plant)
    counts = np.bincount(leaf_plant[leaf_plant >= 0], minlength=source.size) if (
        leaf_plant.size) else np.zeros(source.size, int)
    return dataclasses.replace(
        features, canopy=features.canopy[source], matrix=features.matrix[source],
        stems_px=features.stems_px[source], refined=features.refined[source] & ~crowns,
        leaf_counts=counts.astype(int), leaf_plant=leaf_plant)


def _join_plants(owner: np.ndarray, lab: np.ndarray, features, prob: np.ndarray,
                 refined: np.ndarray, origin: np.ndarray, stems_px: np.ndarray):
    """Plants joined into their ``owner`` (K,) plant (an owner owns itself): the relabelled
    (H, W) labels and, per joined plant, its seed's features, P(crop), refined flag, row in
    the extraction and stem (a group of several takes the image centroid of its pixels,
    refined no more). Unchanged when nothing joins."""
    seed, group = np.unique(np.asarray(owner), return_inverse=True)
    if seed.size == group.size:
        return lab, features, prob, refined, origin, stems_px
    lab = np.concatenate([[0], group + 1]).astype(np.int32)[lab]
    joined = np.bincount(group) > 1
    stems_px = np.where(joined[:, None], _image_centroids(lab, seed.size), stems_px[seed])
    return (lab, _merged_features(features, group, seed), prob[seed],
            refined[seed] & ~joined, origin[seed], stems_px)


def _merged_features(features, group: np.ndarray, seed: np.ndarray):
    """PlantFeatures of the merged plants: each group keeps its seed piece's canopy row,
    matrix row and stem (the pipeline replaces the stem of a group of several), leaf counts
    add up and leaves move to their group."""
    import dataclasses

    counts = np.bincount(group, weights=features.leaf_counts, minlength=seed.size)
    leaf_plant = group[features.leaf_plant] if features.leaf_plant.size else features.leaf_plant
    return dataclasses.replace(
        features, canopy=features.canopy[seed], matrix=features.matrix[seed],
        stems_px=features.stems_px[seed], refined=features.refined[seed],
        leaf_counts=counts.astype(int), leaf_plant=leaf_plant)


def process_weeding(frame: Frame, config: WeedingConfig | None = None, **kw) -> WeedingResult:
    """One-shot convenience: ``WeedingPipeline(config, **kw).process(frame)``."""
    return WeedingPipeline(config, **kw).process(frame)
