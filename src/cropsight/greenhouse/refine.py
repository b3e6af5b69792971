"""Plant tops re-read at the input resolution: a decimated frame finds the plants, and each
plant's raw and robust maxima are then taken from the full-resolution depth inside its
bounding box (the decimation keeps every k-th pixel, so a leaf tip between them is missed
otherwise)."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from scipy import ndimage

from cropsight.camera.intrinsics import Intrinsics
from cropsight.greenhouse.config import HeightConfig
from cropsight.greenhouse.height import depth_sigma_m, effective_sample_count, quadratic_peak
from cropsight.greenhouse.result import PlantMeasurement

__all__ = ["refine_tops"]


def refine_tops(
    plants: list[PlantMeasurement],
    labels: np.ndarray,
    factor: int,
    depth_m: np.ndarray,
    camera: Intrinsics,
    T_ground_camera: np.ndarray,
    band_m: tuple[float, float],
    plane_sigma_m: float,
    config: HeightConfig,
    correlation_px: float = 0.0,
) -> list[PlantMeasurement]:
    """Each plant's heights and top pixel from the input-resolution ``depth_m`` (H, W) m.

    ``labels`` (h, w) int32 clusters at the working resolution (input pixel j·``factor`` ↔
    working pixel j); a full-resolution pixel belongs to plant i when its working pixel
    does and its height above the plant's reference lies in ``band_m`` (low, high) m. The
    robust window is ``robust_window_px``·factor pixels (the same size in metres);
    ``correlation_px`` the depth-noise correlation length at the working resolution
    (``factor`` times that at the input's).
    """
    if factor <= 1 or not plants:
        return plants
    rays = camera.ray_grid()
    T = np.asarray(T_ground_camera, np.float64)
    row, t_z = T[2, :3].astype(np.float32), np.float32(T[2, 3])
    win = max(1, config.robust_window_px * factor) // 2 * 2 + 1
    boxes = ndimage.find_objects(labels)
    c = config.depth_noise_per_m
    out = []
    for p in plants:
        sl = boxes[p.id - 1] if p.id - 1 < len(boxes) else None
        if sl is None:
            out.append(p)
            continue
        v0, v1 = sl[0].start * factor, min(sl[0].stop * factor, depth_m.shape[0])
        u0, u1 = sl[1].start * factor, min(sl[1].stop * factor, depth_m.shape[1])
        mine = (labels[sl] == p.id).view(np.uint8)
        mine = np.repeat(np.repeat(mine, factor, axis=0), factor, axis=1)[: v1 - v0, : u1 - u0]
        z = depth_m[v0:v1, u0:u1]
        if config.levelling:
            h = (rays[v0:v1, u0:u1] * z[..., None]) @ row + t_z
        else:
            h = t_z - z
        rel = h - np.float32(p.reference_m)
        with np.errstate(invalid="ignore"):
            ok = mine.astype(bool) & (rel > band_m[0]) & (rel <= band_m[1])
        if not ok.any():
            out.append(p)
            continue
        hr = np.where(ok, h, -np.inf)
        rv, ru = np.unravel_index(int(np.argmax(hr)), hr.shape)
        raw = float(hr[rv, ru])
        raw_sigma = float(np.hypot(depth_sigma_m(float(z[rv, ru]), c), plane_sigma_m))
        m = ok.astype(np.float32)
        hv = np.where(ok, h, np.float32(0.0)).astype(np.float32)
        count = cv2.boxFilter(m, -1, (win, win), normalize=False, borderType=cv2.BORDER_CONSTANT)
        total = cv2.boxFilter(hv, -1, (win, win), normalize=False,
                              borderType=cv2.BORDER_CONSTANT)
        enough = ok & (count >= config.robust_min_fill_ratio * win * win - 0.5)
        if enough.any():
            mean = np.where(enough, total / np.maximum(count, 1.0), -np.inf)
            pv, pu = np.unravel_index(int(np.argmax(mean)), mean.shape)
            sig_z = float(depth_sigma_m(float(z[pv, pu]), c))
            hq = np.where(ok, h, np.float32(np.nan))
            peak, peak_sigma, _ = quadratic_peak(hq, ok.view(np.uint8), 1, pv, pu, win // 2,
                                                 sig_z, correlation_px * factor)
            if np.isfinite(peak):
                rob, rob_sigma = peak, float(np.hypot(peak_sigma, plane_sigma_m))
            else:
                rob = float(mean[pv, pu])
                n_eff = effective_sample_count(float(count[pv, pu]), correlation_px * factor)
                rob_sigma = float(np.hypot(sig_z / np.sqrt(n_eff), plane_sigma_m))
        else:  # thinner than the window: the raw maximum
            pv, pu, rob, rob_sigma = rv, ru, raw, raw_sigma
        out.append(dataclasses.replace(
            p,
            height_m=rob - p.reference_m,
            height_sigma_m=rob_sigma,
            raw_height_m=raw - p.reference_m,
            raw_height_sigma_m=raw_sigma,
            top_u_px=float(u0 + pu),
            top_v_px=float(v0 + pv),
        ))
    return out
