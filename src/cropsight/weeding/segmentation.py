"""003_ §3.2 vegetation segmentation: colour-weighted RANSAC ground, colour-only, depth-only.

Fusion (003_): weights w = 1 + P(ground | colour) (Eq. 5) enter the RANSAC cost (Eq. 4,
done by :func:`cropsight.cloud.fit_ground`); vegetation = valid points whose distance to
the plane divided by w exceeds ``height_threshold_m``. Colour-only: P(ground) < 0.5
(003_ §4.2). Depth-only: plain RANSAC, distance > threshold. ``auto`` runs fusion and
falls back to colour-only when the plants are lower than the soil roughness (early
growth; 003_ §5.1 found colour better for broccoli < 7 DAT and lettuce < 12 DAT).
"""

from __future__ import annotations

import dataclasses
import warnings

import cv2
import numpy as np

from cropsight.cloud import Cloud, GroundFit, fit_ground, height_above_plane
from cropsight.errors import InputError
from cropsight.vision.colour_logistic import ColourLogisticModel
from cropsight.weeding.config import SegmentationConfig

__all__ = ["Segmentation", "segment_vegetation"]

#: median |x| of a zero-mean Gaussian is 0.6745 σ, so σ = 1.4826 · median|x|
_MAD_TO_SIGMA = 1.4826


@dataclasses.dataclass(frozen=True, eq=False)
class Segmentation:
    """Vegetation mask and what produced it.

    ``vegetation`` (H, W) bool; ``height_m`` (H, W) float32 distance above the fitted ground
    (NaN where no depth or no plane); ``p_ground`` (H, W) float32 (Eq. 6) or None in depth
    mode; ``ground`` the plane fit or None; ``mode`` the method that made the mask;
    ``roughness_m`` / ``plant_height_m`` the auto-mode evidence (NaN when not measured).
    """

    ok: bool
    reason: str
    vegetation: np.ndarray
    height_m: np.ndarray
    p_ground: np.ndarray | None
    ground: GroundFit | None
    mode: str
    roughness_m: float = float("nan")
    plant_height_m: float = float("nan")


def _fill_missing_depth(veg: np.ndarray, valid: np.ndarray, fill_veg: np.ndarray,
                        distance_px: int) -> np.ndarray:
    """Pixels without depth (sensor drop-outs at leaf edges and on thin lobes, flying pixels
    removed by the neighbour count) within ``distance_px`` of depth vegetation take
    ``fill_veg`` (H, W) bool (the colour rule, or the fusion rule on unfiltered depth);
    0 = off."""
    if distance_px <= 0 or not veg.any():
        return veg
    k = 2 * distance_px + 1
    near = cv2.dilate(veg.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    return veg | (near & ~valid & fill_veg)


def _lower_envelope_fit(cloud: Cloud, first: GroundFit, weights, cfg: SegmentationConfig
                       ) -> GroundFit:
    """The ground refitted on each tile's lowest points (``envelope_quantile`` of its
    heights above ``first``, none deeper than ``envelope_depth_m``); ``first`` when the refit
    fails."""
    h = height_above_plane(cloud, first.normal, first.offset_m)
    h = np.where(cloud.valid & (h > -cfg.envelope_depth_m), h, np.float32(np.nan))
    t = cfg.envelope_tile_px
    H, W = h.shape
    ph, pw = -(-H // t) * t, -(-W // t) * t
    tiles = np.pad(h, ((0, ph - H), (0, pw - W)), constant_values=np.nan).reshape(
        ph // t, t, pw // t, t)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # tiles without a point
        level = np.nanquantile(tiles, cfg.envelope_quantile, axis=(1, 3))
    limit = np.repeat(np.repeat(level, t, axis=0), t, axis=1)[:H, :W]
    with np.errstate(invalid="ignore"):
        low = np.isfinite(h) & (h <= limit)
    k = cfg.ground_stride_px
    sub = Cloud(np.ascontiguousarray(cloud.xyz[::k, ::k]), np.ascontiguousarray(low[::k, ::k]),
                "camera")
    w_sub = None if weights is None or cfg.mode == "depth" else np.ascontiguousarray(
        weights[::k, ::k])
    refit = fit_ground(sub, cfg.ground, weights=w_sub, rng=cfg.seed)
    return refit if refit.ok else first


def _quantile(values: np.ndarray, q: float) -> float:
    return float(np.quantile(values, q)) if values.size else float("nan")


def segment_vegetation(
    cloud: Cloud, colour_model: ColourLogisticModel | None = None,
    config: SegmentationConfig | None = None, unfiltered: Cloud | None = None,
) -> Segmentation:
    """Segment vegetation in a camera-frame cloud (with registered ``cloud.color``).

    ``colour_model`` defaults to :meth:`ColourLogisticModel.default` with the configured
    space. ``unfiltered``: the same grid before the neighbour count
    (:func:`~cropsight.weeding.preprocess.prefilter_depth`), for
    ``fill_from_unfiltered_depth``; None = the colour rule fills. Scene-level failure (no
    plane, no colour for a colour mode) → ``ok=False``.
    """
    cfg = config if config is not None else SegmentationConfig()
    if not isinstance(cloud, Cloud) or cloud.frame != "camera":
        raise InputError("segment_vegetation needs a camera-frame Cloud")
    shape = cloud.shape
    nan_map = np.full(shape, np.nan, np.float32)
    empty = np.zeros(shape, bool)
    mode = cfg.mode
    p_ground = None
    if mode != "depth":
        if cloud.color is None:
            return Segmentation(False, f"{mode} segmentation needs colour", empty, nan_map,
                                None, None, mode)
        model = colour_model if colour_model is not None else ColourLogisticModel.default(
            cfg.colour)
        p_ground = model.predict_proba(cloud.color)
    weights = None if p_ground is None else 1.0 + p_ground
    colour_veg = None
    if p_ground is not None:  # 003_ §4.2 colour-only rule; black (unregistered) pixels excluded
        colour_veg = (p_ground < model.config.ground_threshold) & cloud.color.any(axis=2)

    ground = None
    if cloud.n_valid > 0:
        k = cfg.ground_stride_px
        sub = Cloud(np.ascontiguousarray(cloud.xyz[::k, ::k]),
                    np.ascontiguousarray(cloud.valid[::k, ::k]), "camera")
        w_sub = None if mode == "depth" else np.ascontiguousarray(weights[::k, ::k])
        ground = fit_ground(sub, cfg.ground, weights=w_sub, rng=cfg.seed)
    if ground is not None and ground.ok and cfg.lower_envelope:
        ground = _lower_envelope_fit(cloud, ground, weights, cfg)
    if ground is None or not ground.ok:
        why = "no valid depth" if ground is None else ground.reason
        if mode in ("colour", "auto") and colour_veg is not None:
            return Segmentation(True, f"colour-only: ground fit failed ({why})", colour_veg,
                                nan_map, p_ground, ground, "colour")
        return Segmentation(False, f"ground fit failed: {why}", empty, nan_map, p_ground,
                            ground, mode)

    height = height_above_plane(cloud, ground.normal, ground.offset_m)
    height = np.where(cloud.valid, height, np.float32(np.nan)).astype(np.float32)
    if mode == "colour":
        return Segmentation(True, "", colour_veg, height, p_ground, ground, "colour")
    with np.errstate(invalid="ignore"):
        if mode == "depth":
            veg = height > cfg.height_threshold_m
        else:
            veg = (height / weights) > cfg.height_threshold_m
    if mode != "depth":
        fill_veg = colour_veg
        if cfg.fill_from_unfiltered_depth and unfiltered is not None:
            if unfiltered.shape != shape:
                raise InputError(f"unfiltered cloud is {unfiltered.shape}, cloud is {shape}")
            raw_h = height_above_plane(unfiltered, ground.normal, ground.offset_m)
            with np.errstate(invalid="ignore"):
                raw_veg = unfiltered.valid & ((raw_h / weights) > cfg.height_threshold_m) & (
                    p_ground < cfg.fill_max_p_ground)
            fill_veg = np.where(unfiltered.valid, raw_veg, colour_veg)
        veg = _fill_missing_depth(veg, cloud.valid, fill_veg, cfg.fill_missing_depth_px)
    if mode in ("fusion", "depth"):
        return Segmentation(True, "", veg, height, p_ground, ground, mode)
    # auto: compare the plants' height with the soil roughness (colour labels both)
    valid = cloud.valid
    soil_h = np.abs(height[valid & ~colour_veg])
    soil_h = soil_h[soil_h < cfg.envelope_depth_m]  # farther: another surface (a floor)
    rough = _MAD_TO_SIGMA * cfg.roughness_sigmas * float(np.median(soil_h)) if soil_h.size else (
        float("nan"))
    plant = _quantile(height[valid & colour_veg], cfg.plant_height_quantile)
    early = not np.isfinite(plant) or plant < max(
        cfg.early_growth_ratio * rough, cfg.min_plant_height_m)
    if early:
        return Segmentation(
            True, f"colour-only fallback: plants {plant * 1e3:.0f} mm vs soil roughness "
            f"{rough * 1e3:.0f} mm (early growth)", colour_veg, height, p_ground, ground,
            "colour", rough, plant)
    return Segmentation(True, "", veg, height, p_ground, ground, "fusion", rough, plant)
