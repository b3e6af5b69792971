"""002_ §3.2 crop-row edge contours (Fig. 6): ExG binarisation, 5×5 median, LoG edges,
5×5 dilation, hole filling, erosion with the same element, outer contours."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from cropsight.rows.config import EdgeConfig
from cropsight.vision.indices import check_rgb, excess_green, otsu_threshold

__all__ = ["EdgeContours", "vegetation_mask", "edge_contours"]

#: the mask is padded with soil by this many pixels so rows cut by the image border get a
#: closed contour (else hole filling cannot fill them)
BORDER_PAD_PX = 4
#: LoG truncation: kernel half-size in σ
LOG_TRUNCATE_SIGMA = 3.0
#: |LoG| below this share of the 0–255 step counts as zero (flat areas are not edges)
LOG_ZERO_TOLERANCE = 1e-3
#: two |LoG| values closer than this share of the 0–255 step are as near the zero crossing
LOG_TIE_TOLERANCE = 1e-5


@dataclasses.dataclass(frozen=True, eq=False)
class EdgeContours:
    """Steps of Fig. 6, all (H, W): ``vegetation`` bool after the median (6c), ``edges``
    bool LoG zero crossings (6d), ``region`` uint8 0/255 filled and eroded rows (6g, the
    binarised edge image I_1 of Eq. 4), ``contour_image`` uint8 0/255 outer contours (6h);
    ``contours``: list of (K, 2) int32 (u, v) outer contours; ``vegetation_ratio`` and
    ``exg_contrast`` (vegetation minus soil mean ExG) and ``vegetation_exg`` (its mean
    ExG) for the degeneracy checks."""

    vegetation: np.ndarray
    edges: np.ndarray
    region: np.ndarray
    contour_image: np.ndarray
    contours: list[np.ndarray]
    vegetation_ratio: float
    exg_contrast: float
    vegetation_exg: float


def vegetation_mask(rgb: np.ndarray) -> tuple[np.ndarray, float, float]:
    """ExG above its Otsu threshold → ((H, W) bool, ExG contrast between the two classes,
    mean ExG of the vegetation class)."""
    exg = excess_green(rgb)
    lo, hi = float(exg.min()), float(exg.max())
    if hi - lo < 1e-6:
        return np.zeros(exg.shape, dtype=bool), 0.0, hi
    t = otsu_threshold(exg)
    veg = exg > t
    n = int(veg.sum())
    if n == 0 or n == veg.size:
        return veg, 0.0, float(exg.mean())
    total = float(exg.sum(dtype=np.float64))
    sum_veg = float(exg.sum(where=veg, dtype=np.float64))
    mean_veg = sum_veg / n
    return veg, mean_veg - (total - sum_veg) / (veg.size - n), mean_veg


def _log_zero_crossings(mask_u8: np.ndarray, sigma: float) -> np.ndarray:
    """Zero crossings of the Laplacian of Gaussian of a 0/255 image → (H, W) bool edges."""
    k = 2 * int(np.ceil(LOG_TRUNCATE_SIGMA * sigma)) + 1
    blurred = cv2.GaussianBlur(mask_u8.astype(np.float32), (k, k), sigma)
    lap = cv2.Laplacian(blurred, cv2.CV_32F, ksize=3)
    eps = np.float32(LOG_ZERO_TOLERANCE * 255.0)
    pos, neg = lap > eps, lap < -eps
    mag = np.abs(lap)
    tie = np.float32(LOG_TIE_TOLERANCE * 255.0)
    edges = np.zeros_like(pos)
    # a sign change between two neighbours marks the one nearer the zero (smaller |LoG|);
    # where both are as near (a step edge: the zero lies half-way), the one inside the
    # vegetation (negative LoG). Marking always the first of the pair put every left (and
    # upper) boundary a pixel outside the blob and every right one on it, so a mirrored
    # image gave rows a pixel wider or narrower on the other side
    for a, b in ((np.s_[:, :-1], np.s_[:, 1:]), (np.s_[:-1, :], np.s_[1:, :])):
        cross = (pos[a] & neg[b]) | (neg[a] & pos[b])
        diff = mag[a] - mag[b]
        even = np.abs(diff) <= tie
        edges[a] |= cross & ((~even & (diff < 0)) | (even & neg[a]))
        edges[b] |= cross & ((~even & (diff > 0)) | (even & neg[b]))
    return edges


def edge_contours(rgb: np.ndarray, config: EdgeConfig | None = None) -> EdgeContours:
    """Run 002_ §3.2 on an (H, W, 3) uint8 RGB image (see :class:`EdgeContours`)."""
    config = config or EdgeConfig()
    rgb = check_rgb(rgb)
    veg, contrast, veg_exg = vegetation_mask(rgb)
    veg_u8 = cv2.medianBlur(veg.astype(np.uint8) * np.uint8(255), config.median_px)
    p = BORDER_PAD_PX
    padded = cv2.copyMakeBorder(veg_u8, p, p, p, p, cv2.BORDER_CONSTANT, value=0)
    edges = _log_zero_crossings(padded, config.log_sigma_px)
    element = np.ones((config.morph_px, config.morph_px), np.uint8)
    dilated = cv2.dilate(edges.astype(np.uint8) * np.uint8(255), element)
    flood = dilated.copy()
    ffmask = np.zeros((flood.shape[0] + 2, flood.shape[1] + 2), np.uint8)
    cv2.floodFill(flood, ffmask, (0, 0), 255)
    filled = dilated | cv2.bitwise_not(flood)
    eroded = cv2.erode(filled, element)
    region = np.ascontiguousarray(eroded[p:-p, p:-p])
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour_image = np.zeros_like(region)
    cv2.drawContours(contour_image, contours, -1, 255, 1)
    return EdgeContours(
        vegetation=veg_u8 > 0,
        edges=np.ascontiguousarray(edges[p:-p, p:-p]),
        region=region,
        contour_image=contour_image,
        contours=[c.reshape(-1, 2) for c in contours],
        vegetation_ratio=float(np.count_nonzero(veg_u8)) / veg_u8.size,
        exg_contrast=contrast,
        vegetation_exg=veg_exg,
    )
