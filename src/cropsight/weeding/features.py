"""003_ §3.4.1 features: 11 per leaf, 6 per canopy, and per-plant leaf statistics.

Leaf (1-11): venation (bool), height of the leaf centroid above the ground (m), area (m²),
length and width (m; principal extents of the leaf's footprint on the ground plane, not
along the curved surface), aspect ratio, roundness (contour length / bounding-ellipse
circumference), rectangularity (area / min-area rectangle), mean hue (deg), saturation,
illuminant-invariant value. Canopy (12-17): height (max, m), radius (bounding circle of
the footprint, m), leaf number, mean hue, saturation and invariant value. A plant's
classifier vector is its 6 canopy features and the max / min / mean / median / std of
each leaf feature over its leaves (zeros when it has none), 6 + 55 = 61 values.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
from scipy import ndimage

from cropsight.vision.hsv import rgb_to_hsv
from cropsight.vision.illuminant import illuminant_invariant
from cropsight.weeding.config import WeedingConfig
from cropsight.weeding.leaves import segment_leaves
from cropsight.weeding.stems import footprint_stems, irls_centre, segment_weights
from cropsight.weeding.veins import leaf_axes, primary_veins, vein_branches

__all__ = ["LEAF_FEATURES", "CANOPY_FEATURES", "PLANT_FEATURES", "PlantFeatures",
           "plant_features", "plant_matrix"]

LEAF_FEATURES = (
    "venation", "leaf_height_m", "leaf_area_m2", "leaf_length_m", "leaf_width_m",
    "leaf_aspect_ratio", "leaf_roundness_ratio", "leaf_rectangularity_ratio", "leaf_hue_deg",
    "leaf_saturation_ratio", "leaf_ill_inv",
)
CANOPY_FEATURES = (
    "canopy_height_m", "canopy_radius_m", "leaf_count", "canopy_hue_deg",
    "canopy_saturation_ratio", "canopy_ill_inv",
)
_STATS = ("max", "min", "mean", "median", "std")
PLANT_FEATURES = CANOPY_FEATURES + tuple(f"{f}_{s}" for f in LEAF_FEATURES for s in _STATS)


@dataclasses.dataclass(frozen=True, eq=False)
class PlantFeatures:
    """Features of the plants of one frame.

    ``canopy`` (K, 6), ``leaves`` (L, 11), ``leaf_plant`` (L,) plant index 0..K-1,
    ``matrix`` (K, 61) the classifier input (:data:`PLANT_FEATURES`), ``stems_px`` (K, 2)
    after the vein refinement, ``refined`` (K,) bool, ``leaf_counts`` (K,), ``leaf_labels``
    (H, W) int32, ``vein_skeleton`` (H, W) bool.
    """

    canopy: np.ndarray
    leaves: np.ndarray
    leaf_plant: np.ndarray
    matrix: np.ndarray
    stems_px: np.ndarray
    refined: np.ndarray
    leaf_counts: np.ndarray
    leaf_labels: np.ndarray
    vein_skeleton: np.ndarray


def _means(values: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    """Mean of ``values`` per label 1..n (NaN-free; 0 where a label has no pixel)."""
    on = labels > 0
    lab = labels[on]
    cnt = np.bincount(lab, minlength=n + 1)[1:].astype(np.float64)
    s = np.bincount(lab, weights=values[on].astype(np.float64), minlength=n + 1)[1:]
    return np.divide(s, cnt, out=np.zeros(n), where=cnt > 0)


def _circular_hue_means(hue_deg: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    on = labels > 0
    h = np.radians(hue_deg[on])
    lab = labels[on]
    c, s = _means(np.cos(h), lab, n), _means(np.sin(h), lab, n)
    return np.degrees(np.arctan2(s, c)) % 360.0


def _shape_features(leaves: np.ndarray, n: int, pixel_m: float) -> np.ndarray:
    """(n, 5) length m, width m, aspect, roundness, rectangularity per leaf."""
    out = np.zeros((n, 5))
    for i, sl in enumerate(ndimage.find_objects(leaves, max_label=n)):
        if sl is None:
            continue
        m = (leaves[sl] == i + 1).astype(np.uint8)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        c = max(contours, key=cv2.contourArea)
        area = float(m.sum())
        (_, _), (rw, rh), _ = cv2.minAreaRect(c)
        length, width = max(rw, rh, 1.0), max(min(rw, rh), 1.0)
        perim = cv2.arcLength(c, True)
        if len(c) >= 5:
            (_, _), (ea, eb), _ = cv2.fitEllipse(c)
            a, b = ea / 2, eb / 2
            ellipse = math.pi * (3 * (a + b) - math.sqrt(max((3 * a + b) * (a + 3 * b), 0)))
        else:
            ellipse = perim
        out[i] = (length * pixel_m, width * pixel_m, length / width,
                  perim / ellipse if ellipse > 0 else 1.0, area / max(rw * rh, 1.0))
    return out


def _ground_pixel_map(cloud, ground, pixel_m: float) -> np.ndarray:
    """(H, W, 2) ground-frame (x, y) of each valid point in units of ``pixel_m`` (NaN else):
    the orthographic top view in which a rising midrib is a straight line to its stem."""
    T = np.asarray(ground.T_ground_camera, np.float32)
    g = cloud.xyz @ T[:2, :3].T + T[:2, 3]
    g /= np.float32(pixel_m)
    g[~cloud.valid] = np.nan
    return g


def plant_features(rgb, seg, ext, pixel_m: float, config: WeedingConfig, *, cloud=None,
                   camera=None) -> PlantFeatures:
    """Leaves, veins, refined stems and the feature matrix of the extracted plants.

    With the frame's ``cloud`` (camera-frame :class:`~cropsight.cloud.Cloud`) and
    ``camera`` the vein refinement of 003_ §3.5 runs on the ground plane (each vein pixel
    dropped along the fitted normal), starting from the plants' footprint centroids, and
    the refined stems are the image pixels of those ground points; without them it runs
    on image coordinates from the extraction's stems."""
    k = ext.count
    hsv = rgb_to_hsv(rgb)
    inv = illuminant_invariant(rgb, config.segmentation.colour.invariant_angle_rad)
    hmap = np.nan_to_num(seg.height_m, nan=0.0)
    plants = ext.labels
    # canopy colour (15-17) and height / radius (12-13; radius from the footprint area here,
    # the pipeline replaces it by the 3D bounding circle)
    c_hue = _circular_hue_means(hsv[..., 0], plants, k)
    c_sat = _means(hsv[..., 1], plants, k)
    c_inv = _means(inv, plants, k)
    on = plants > 0
    top = np.zeros(k + 1, np.float64)
    np.maximum.at(top, plants[on], np.maximum(hmap[on], 0.0))  # heights above ground ≥ 0
    c_height = top[1:]
    area_px = np.bincount(plants.ravel(), minlength=k + 1)[1:]
    c_radius = np.sqrt(area_px / math.pi) * pixel_m
    stems = ext.stems_px.copy()
    refined = np.zeros(k, bool)
    if config.extract_leaves:
        leaves, leaf_plant = segment_leaves(hmap, hsv[..., 0], plants, config.leaves)
        n_leaves = leaf_plant.size
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        on_ground = (cloud is not None and camera is not None and seg.ground is not None
                     and seg.ground.ok and config.refine_stems)
        coords = _ground_pixel_map(cloud, seg.ground, pixel_m) if on_ground else None
        veins = vein_branches(gray, leaves, config.veins, config.refine.joint_distance_px,
                              coords=coords)
    else:
        leaves, leaf_plant, n_leaves, veins = np.zeros_like(plants), np.zeros(0, np.int32), 0, None
    leaf_counts = np.bincount(leaf_plant, minlength=k + 1)[1:] if n_leaves else np.zeros(k, int)
    leaf_feats = np.zeros((n_leaves, len(LEAF_FEATURES)))
    if n_leaves:
        has_vein = np.zeros(n_leaves, bool)
        if veins is not None and veins.leaf.size:
            has_vein[np.unique(veins.leaf) - 1] = True
        l_area = np.bincount(leaves.ravel(), minlength=n_leaves + 1)[1:] * pixel_m**2
        leaf_feats[:, 0] = has_vein
        leaf_feats[:, 1] = _means(hmap, leaves, n_leaves)
        leaf_feats[:, 2] = l_area
        leaf_feats[:, 3:8] = _shape_features(leaves, n_leaves, pixel_m)
        leaf_feats[:, 8] = _circular_hue_means(hsv[..., 0], leaves, n_leaves)
        leaf_feats[:, 9] = _means(hsv[..., 1], leaves, n_leaves)
        leaf_feats[:, 10] = _means(inv, leaves, n_leaves)
        if config.refine_stems and veins is not None and veins.leaf.size:
            if coords is not None:
                foot_g, _ = footprint_stems(plants, cloud.xyz, cloud.valid, k, seg.ground,
                                            camera)
                start = foot_g[:, :2] / pixel_m
                if config.refine.primary_lines:
                    centres, refined = _refine_primary(start, ext.radius_px, veins, leaves,
                                                       leaf_plant, coords, config)
                else:
                    centres, refined = _refine(start, ext.radius_px, veins, leaf_plant, config)
                stems = np.where(refined[:, None], _ground_px_to_image(
                    centres, pixel_m, seg.ground, camera), stems)
            else:
                stems, refined = _refine(stems, ext.radius_px, veins, leaf_plant, config)
    canopy = np.stack([c_height, c_radius, leaf_counts, c_hue, c_sat, c_inv], 1) if k else (
        np.zeros((0, len(CANOPY_FEATURES))))
    matrix = plant_matrix(canopy, leaf_feats, leaf_plant - 1)
    return PlantFeatures(canopy, leaf_feats, leaf_plant - 1, matrix, stems, refined,
                         leaf_counts.astype(int), leaves,
                         veins.skeleton if veins is not None else np.zeros(plants.shape, bool))


def plant_matrix(canopy: np.ndarray, leaves: np.ndarray, leaf_plant: np.ndarray,
                 keep: np.ndarray | None = None) -> np.ndarray:
    """(K, 61) classifier input: the (K, 6) canopy features and, per plant, the max / min /
    mean / median / std of each leaf feature over its leaves ((L, 11), ``leaf_plant`` (L,)
    plant index 0..K-1) — only the leaves where ``keep`` (L,) bool is True (003_'s second
    layer uses the leaves the first layer calls crop leaves); zeros without leaves."""
    k = canopy.shape[0]
    stats = np.zeros((k, len(LEAF_FEATURES) * len(_STATS)))
    use = np.ones(len(leaves), bool) if keep is None else np.asarray(keep, bool)
    for p in np.unique(leaf_plant[use]) if len(leaves) else ():
        lf = leaves[use & (leaf_plant == p)]
        block = np.stack([lf.max(0), lf.min(0), lf.mean(0), np.median(lf, 0), lf.std(0)], 1)
        stats[p] = block.ravel()
    return np.concatenate([canopy, stats], axis=1)


def _ground_px_to_image(centres: np.ndarray, pixel_m: float, ground, camera) -> np.ndarray:
    """(K, 2) ground-plane points in units of ``pixel_m`` → (K, 2) image pixels (u, v)."""
    g = np.concatenate([centres * pixel_m, np.zeros((len(centres), 1))], axis=1)
    T_cg = np.linalg.inv(np.asarray(ground.T_ground_camera, np.float64))
    pc = g @ T_cg[:3, :3].T + T_cg[:3, 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.stack([camera.fx * pc[:, 0] / pc[:, 2] + camera.cx,
                         camera.fy * pc[:, 1] / pc[:, 2] + camera.cy], axis=1)


def _refine_primary(stems, radius_px, veins, leaves, leaf_plant, coords, config):
    """§3.5 on one primary-vein line per leaf (:func:`primary_veins`), weighted by its
    length; radial prior and IRLS as in :func:`_refine`."""
    rc = config.refine
    weights = np.zeros(veins.leaf.size)
    for leaf in np.unique(veins.leaf):
        sel = veins.leaf == leaf
        weights[sel] = segment_weights(veins.lengths_px[sel], veins.joint_counts[sel])
    stems = stems.copy()
    refined = np.zeros(len(stems), bool)
    axes = leaf_axes(leaves, leaf_plant.size, coords)
    for _ in range(rc.primary_rounds):  # select radial lines about the centre, re-centre
        stems, refined = _primary_round(stems, radius_px, veins, weights, leaves, leaf_plant,
                                        coords, rc, refined, axes)
    return stems, refined


def _primary_round(stems, radius_px, veins, weights, leaves, leaf_plant, coords, rc, refined,
                   axes=None):
    leaf_centre = np.full((leaf_plant.size + 1, 2), np.nan)
    leaf_centre[1:] = stems[leaf_plant - 1]
    prim = primary_veins(veins, weights, leaves, coords, rc.primary_distance_px,
                         centres=leaf_centre, max_angle_rad=math.radians(rc.radial_angle_deg),
                         axes=axes, max_axis_angle_rad=math.radians(rc.midrib_axis_angle_deg))
    line_plant = leaf_plant[prim.leaf - 1] if prim.leaf.size else np.zeros(0, np.int32)
    stems, refined = stems.copy(), refined.copy()
    sin_tol = math.sin(math.radians(rc.radial_angle_deg))
    for p in np.unique(line_plant):
        i = p - 1
        if p == 0 or not np.all(np.isfinite(stems[i])):
            continue
        sel = np.flatnonzero(line_plant == p)
        rel = prim.points[sel] - stems[i]
        dist = np.hypot(rel[:, 0], rel[:, 1])
        d = prim.directions[sel]
        with np.errstate(invalid="ignore", divide="ignore"):
            sin = np.abs(d[:, 0] * rel[:, 1] - d[:, 1] * rel[:, 0]) / dist
        radial = (dist > rc.min_radial_distance_px) & (sin <= sin_tol)
        w = prim.lengths[sel] * radial
        if np.count_nonzero(w > 0) < rc.min_segments:
            continue
        res = irls_centre(prim.points[sel], d, w, rc)
        if res.ok and np.hypot(*(res.centre_px - stems[i])) < radius_px[i]:
            stems[i] = res.centre_px
            refined[i] = True
    return stems, refined


def _refine(stems, radius_px, veins, leaf_plant, config):
    """003_ §3.5 per plant: Eq. 8 weights per leaf, Eq. 9 IRLS; keep centres near the stem.

    ``stems`` (K, 2) start centres in the veins' coordinates. Primary veins radiate from
    the stem, so a segment counts only when it points at the start centre within
    ``radial_angle_deg`` (segments nearer than ``min_radial_distance_px`` have no
    direction to judge and are skipped)."""
    rc = config.refine
    stems = stems.copy()
    refined = np.zeros(len(stems), bool)
    branch_plant = leaf_plant[veins.leaf - 1]
    weights = np.zeros(veins.leaf.size)
    for leaf in np.unique(veins.leaf):
        sel = veins.leaf == leaf
        weights[sel] = segment_weights(veins.lengths_px[sel], veins.joint_counts[sel])
    sin_tol = math.sin(math.radians(rc.radial_angle_deg))
    for p in np.unique(branch_plant):
        if p == 0:
            continue
        i = p - 1
        sel = np.flatnonzero(branch_plant == p)
        if not np.all(np.isfinite(stems[i])):
            continue
        rel = veins.points_px[sel] - stems[i]
        dist = np.hypot(rel[:, 0], rel[:, 1])
        d = veins.directions[sel]
        with np.errstate(invalid="ignore", divide="ignore"):
            sin = np.abs(d[:, 0] * rel[:, 1] - d[:, 1] * rel[:, 0]) / dist
        radial = (dist > rc.min_radial_distance_px) & (sin <= sin_tol)
        w = weights[sel] * radial
        if np.count_nonzero(w > 0) < rc.min_segments:
            continue
        res = irls_centre(veins.points_px[sel], d, w, rc)
        if res.ok and np.hypot(*(res.centre_px - stems[i])) < radius_px[i]:
            stems[i] = res.centre_px
            refined[i] = True
    return stems, refined
