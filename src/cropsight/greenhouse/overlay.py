"""Debug overlay: plant mask tinted, each plant's robust top marked (hollow when the plant is
cut by the image border), height labels (mm)."""

from __future__ import annotations

import cv2
import numpy as np

from cropsight.greenhouse.result import GreenhouseResult
from cropsight.units import m_to_mm

__all__ = ["overlay", "colourise_depth"]

_TINT = np.array([255, 0, 255], np.float32)
_TINT_ALPHA = 0.35
#: colourise_depth's percentiles are taken over every n-th row and column
_PERCENTILE_STRIDE_PX = 4


def colourise_depth(depth_m: np.ndarray) -> np.ndarray:
    """(H, W) metres → (H, W, 3) uint8 RGB (turbo, 2nd–98th percentile, NaN black); the
    percentiles come from every ``_PERCENTILE_STRIDE_PX``-th row and column."""
    sub = depth_m[::_PERCENTILE_STRIDE_PX, ::_PERCENTILE_STRIDE_PX]
    v = sub[np.isfinite(sub)]
    if v.size == 0:
        v = depth_m[np.isfinite(depth_m)]
    lo, hi = (np.percentile(v, [2, 98]) if v.size else (0.0, 1.0))
    scale = np.float32(255.0 / max(float(hi) - float(lo), 1e-6))
    g = (np.asarray(depth_m, np.float32) - np.float32(lo)) * scale
    finite = np.isfinite(g)
    g = np.clip(np.where(finite, g, np.float32(0.0)), 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(g, cv2.COLORMAP_TURBO), cv2.COLOR_BGR2RGB)
    rgb[~finite] = 0
    return rgb


def overlay(result: GreenhouseResult, color: np.ndarray | None, depth_m: np.ndarray
            ) -> np.ndarray:
    """(H, W, 3) uint8 RGB at the input size: colour (or colourised depth), mask, tops, labels."""
    base = color.copy() if color is not None else colourise_depth(depth_m)
    h, w = base.shape[:2]
    if result.plant_mask is not None:
        m = cv2.resize(result.plant_mask.view(np.uint8), (w, h),
                       interpolation=cv2.INTER_NEAREST).astype(bool)
        base[m] = (base[m] * (1 - _TINT_ALPHA) + _TINT * _TINT_ALPHA).astype(np.uint8)
    scale = max(w / 640.0, 1.0)
    for p in result.plants:
        c = (int(round(p.top_u_px)), int(round(p.top_v_px)))
        # a plant cut by the image border: hollow marker and 'cut' (not in growth rates)
        cv2.circle(base, c, int(4 * scale), (255, 0, 0), max(1, int(scale)) if p.touches_border
                   else -1)
        text = f"{p.id}: {m_to_mm(p.height_m):.0f}+-{m_to_mm(p.height_sigma_m):.1f} mm"
        if p.touches_border:
            text += " cut"
        if p.is_group:
            text += f" (group {m_to_mm(p.group_height_m):.0f})"
        org = (c[0] + int(6 * scale), c[1] - int(6 * scale))
        cv2.putText(base, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.4 * scale, (0, 0, 0),
                    int(3 * scale), cv2.LINE_AA)
        cv2.putText(base, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.4 * scale, (255, 255, 0),
                    max(1, int(scale)), cv2.LINE_AA)
    if not result.ok:
        cv2.putText(base, result.reason[:90], (10, int(20 * scale)), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5 * scale, (255, 0, 0), max(1, int(scale)), cv2.LINE_AA)
    return base
