"""003_ §3.4.3 veins: Hessian ridges, thinning to skeletons, joints (Y/T), branch segments.

Veins are brighter than the leaf blade: a bright ridge has a strongly negative lower
Hessian eigenvalue, so the ridge strength is max(0, −λ_min) of the Gaussian-smoothed grey
image (scale ``sigma_px``, γ-normalised by σ²). Ridge pixels inside leaves are thinned
(scikit-image ``skeletonize``); skeleton pixels with three or more skeleton neighbours
are joints; removing them splits the skeleton into branches, each fitted with a
least-squares line (principal axis).
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from cropsight.errors import InputError
from cropsight.weeding.config import VeinConfig

__all__ = ["ridge_strength", "VeinBranches", "vein_branches", "PrimaryVeins", "primary_veins",
           "leaf_axes"]

_NEIGHBOURS = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], np.float32)


def ridge_strength(gray: np.ndarray, sigma_px: float) -> np.ndarray:
    """(H, W) float32 σ²·max(0, −λ_min(Hessian)) of a grey image (counts): bright ridges."""
    if gray.ndim != 2:
        raise InputError(f"ridge_strength needs an (H, W) grey image, got {gray.shape}")
    g = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), sigma_px)
    dxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3)
    dyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    dxy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3, scale=0.25)
    half_trace = 0.5 * (dxx + dyy)
    root = np.sqrt(0.25 * (dxx - dyy) ** 2 + dxy * dxy)
    lam_min = half_trace - root
    return (sigma_px * sigma_px) * np.maximum(0.0, -lam_min)


@dataclasses.dataclass(frozen=True, eq=False)
class VeinBranches:
    """Branch segments of the vein skeletons.

    ``skeleton`` (H, W) bool; ``joints`` (J, 2) (u, v); per branch b: ``points_px`` (B, 2)
    centroid, ``directions`` (B, 2) unit, ``lengths_px`` (B,), ``leaf`` (B,) leaf id,
    ``joint_counts`` (B,) joints of the same leaf within ``joint_distance_px`` of the line.
    """

    skeleton: np.ndarray
    joints: np.ndarray
    points_px: np.ndarray
    directions: np.ndarray
    lengths_px: np.ndarray
    leaf: np.ndarray
    joint_counts: np.ndarray


def _branch_lines(ids: np.ndarray, x: np.ndarray, y: np.ndarray, n: int):
    """Least-squares line (centroid, unit principal direction, extent + 1) of each of n
    branches from its points (x, y) with branch index ``ids``; a branch without points
    gets NaN."""
    cnt = np.bincount(ids, minlength=n).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        mu = np.stack([np.bincount(ids, x, n), np.bincount(ids, y, n)], 1) / cnt[:, None]
        du, dv = x - mu[ids, 0], y - mu[ids, 1]
        cov = np.stack([np.bincount(ids, du * du, n), np.bincount(ids, du * dv, n),
                        np.bincount(ids, dv * dv, n)], 1) / cnt[:, None]
    theta = 0.5 * np.arctan2(2 * cov[:, 1], cov[:, 0] - cov[:, 2])
    dirs = np.stack([np.cos(theta), np.sin(theta)], 1)
    proj = du * dirs[ids, 0] + dv * dirs[ids, 1]
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, ids, proj)
    np.maximum.at(hi, ids, proj)
    length = np.where(cnt > 0, hi - lo + 1.0, np.nan)
    return mu, dirs, length, cnt


def vein_branches(gray: np.ndarray, leaves: np.ndarray, config: VeinConfig | None = None,
                  joint_distance_px: float = 5.0, coords: np.ndarray | None = None,
                  ) -> VeinBranches:
    """Skeletonised veins of the labelled ``leaves`` (H, W) int32 and their branch lines.

    ``coords`` (H, W, 2) float, optional: the branch lines (``points_px``, ``directions``,
    ``lengths_px``) are fitted to these coordinates of the skeleton pixels instead of to
    (u, v), NaN = no coordinate (e.g. the ground-plane position of each pixel in pixel
    units, where a rising midrib is a straight line through the stem); joints and their
    counts stay in the image. A branch with fewer than ``min_branch_px`` coordinates is
    dropped."""
    from skimage.morphology import skeletonize

    cfg = config if config is not None else VeinConfig()
    if gray.shape != leaves.shape:
        raise InputError("grey image and leaf labels must have the same shape")
    ridge = ridge_strength(gray, cfg.sigma_px) > cfg.ridge_threshold
    skel = skeletonize(ridge & (leaves > 0))
    for _ in range(cfg.prune_px):  # strip spurs (side veins) so the midribs stay whole
        nb = cv2.filter2D(skel.astype(np.float32), -1, _NEIGHBOURS,
                          borderType=cv2.BORDER_CONSTANT)
        skel &= nb >= 2
    nb = cv2.filter2D(skel.astype(np.float32), -1, _NEIGHBOURS, borderType=cv2.BORDER_CONSTANT)
    joint_mask = skel & (nb >= 3)
    jr, jc = np.nonzero(joint_mask)
    joints = np.stack([jc, jr], 1).astype(np.float64)
    n, lab = cv2.connectedComponents((skel & ~joint_mask).astype(np.uint8), connectivity=8,
                                     ltype=cv2.CV_32S)
    empty = VeinBranches(skel, joints, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0),
                         np.zeros(0, np.int32), np.zeros(0, np.int32))
    if n <= 1:
        return empty
    br, bc = np.nonzero(lab)
    ids = lab[br, bc] - 1
    # principal line of each branch in the image (leaf membership and joint counts)
    mu, dirs, length, cnt = _branch_lines(ids, bc.astype(np.float64), br.astype(np.float64),
                                          n - 1)
    leaf_of = leaves[np.rint(mu[:, 1]).astype(int), np.rint(mu[:, 0]).astype(int)]
    keep = (cnt >= cfg.min_branch_px) & (leaf_of > 0)
    if coords is not None:
        if coords.shape != gray.shape + (2,):
            raise InputError(f"coords must be (H, W, 2) like the image, got {coords.shape}")
        q = coords[br, bc].astype(np.float64)
        fin = np.isfinite(q).all(axis=1)
        line_mu, line_dirs, line_len, line_cnt = _branch_lines(ids[fin], q[fin, 0], q[fin, 1],
                                                               n - 1)
        keep &= line_cnt >= cfg.min_branch_px
    mu, dirs, length, leaf_of = mu[keep], dirs[keep], length[keep], leaf_of[keep]
    counts = np.zeros(len(mu), np.int32)
    if len(joints) and len(mu):
        joint_leaf = leaves[jr, jc]
        for leaf in np.unique(leaf_of):  # joints of the same leaf only: small blocks
            bi = np.flatnonzero(leaf_of == leaf)
            jp = joints[joint_leaf == leaf]
            if jp.size == 0:
                continue
            rel = jp[None, :, :] - mu[bi, None, :]
            d = dirs[bi]
            along = rel[..., 0] * d[:, None, 0] + rel[..., 1] * d[:, None, 1]
            perp = np.abs(rel[..., 0] * d[:, None, 1] - rel[..., 1] * d[:, None, 0])
            reach = length[bi, None] / 2 + joint_distance_px
            counts[bi] = ((perp < joint_distance_px) & (np.abs(along) <= reach)).sum(axis=1)
    if coords is not None:
        mu, dirs, length = line_mu[keep], line_dirs[keep], line_len[keep]
    return VeinBranches(skel, joints, mu, dirs, length, leaf_of.astype(np.int32), counts)


def leaf_axes(leaves: np.ndarray, n_leaves: int, coords: np.ndarray | None = None
              ) -> np.ndarray:
    """(N + 1, 2) unit principal axis of each leaf's pixels (row = leaf id; NaN for a leaf
    with fewer than three pixels and for row 0), in ``coords`` ((H, W, 2), NaN = none) or
    image (u, v). A leaf is symmetric about its midrib, so this axis is the midrib's
    direction: the line that points at the stem."""
    rr, cc = np.nonzero(leaves)
    if coords is None:
        x, y = cc.astype(np.float64), rr.astype(np.float64)
        ids = leaves[rr, cc]
    else:
        q = coords[rr, cc].astype(np.float64)
        fin = np.isfinite(q).all(axis=1)
        x, y, ids = q[fin, 0], q[fin, 1], leaves[rr[fin], cc[fin]]
    out = np.full((n_leaves + 1, 2), np.nan)
    if ids.size:
        _, dirs, _, cnt = _branch_lines(ids, x, y, n_leaves + 1)
        ok = cnt >= 3
        out[ok] = dirs[ok]
    out[0] = np.nan
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class PrimaryVeins:
    """One primary-vein line per leaf that has veins: ``leaf`` (L,) id, ``points`` (L, 2) a
    point on the line, ``directions`` (L, 2) unit, ``lengths`` (L,) extent of its pixels,
    ``support`` (L,) skeleton pixels on it, all in the coordinates the skeleton was given."""

    leaf: np.ndarray
    points: np.ndarray
    directions: np.ndarray
    lengths: np.ndarray
    support: np.ndarray


def primary_veins(veins: VeinBranches, weights: np.ndarray, leaves: np.ndarray,
                  coords: np.ndarray | None = None, distance: float = 2.0,
                  passes: int = 2, centres: np.ndarray | None = None,
                  max_angle_rad: float = math.pi / 2, axes: np.ndarray | None = None,
                  max_axis_angle_rad: float = math.pi / 2) -> PrimaryVeins:
    """003_ §3.5 step 2 carried through: per leaf, each branch seeds a line that is
    refitted (principal axis) to every skeleton pixel of that leaf within ``distance`` of
    it, ``passes`` times; the primary vein is the line of largest Eq. 8 weight × pixels on
    it — so the midrib, cut into short pieces at each side-vein joint, becomes one long
    line through its joints and outscores the side veins. With ``centres`` ((N + 1, 2),
    row = leaf id: a prior stem position per leaf, NaN = none) a line counts only if it
    points at that centre within ``max_angle_rad`` (primary veins radiate from the stem;
    side veins leave the midrib at 50-60°). With ``axes`` ((N + 1, 2), row = leaf id: the
    leaf's principal axis from :func:`leaf_axes`, NaN = none) a line counts only within
    ``max_axis_angle_rad`` of it: the midrib is the leaf's axis of symmetry, the side veins
    are not.

    ``coords`` (H, W, 2): the skeleton pixels' coordinates (as given to
    :func:`vein_branches`; NaN = none); None = image (u, v).
    """
    w = np.asarray(weights, np.float64)
    if w.shape != veins.leaf.shape:
        raise InputError(f"weights {w.shape} must match the {veins.leaf.size} branches")
    rr, cc = np.nonzero(veins.skeleton)
    q = (np.stack([cc, rr], 1).astype(np.float64) if coords is None
         else coords[rr, cc].astype(np.float64))
    fin = np.isfinite(q).all(axis=1)
    q, pix_leaf = q[fin], leaves[rr[fin], cc[fin]]
    order = np.argsort(pix_leaf, kind="stable")
    q, pix_leaf = q[order], pix_leaf[order]
    out = []
    for leaf in np.unique(veins.leaf):
        lo, hi = np.searchsorted(pix_leaf, [leaf, leaf + 1])
        pts = q[lo:hi]
        best = None
        for b in np.flatnonzero((veins.leaf == leaf) & (w > 0)):  # each branch seeds a line
            p0, d = veins.points_px[b].astype(np.float64), veins.directions[b].astype(float)
            on = np.zeros(len(pts), bool)
            for _ in range(passes):
                rel = pts - p0
                on = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) <= distance
                if on.sum() < 2:
                    break
                p0 = pts[on].mean(axis=0)
                _, _, vt = np.linalg.svd(pts[on] - p0, full_matrices=False)
                d = vt[0]
            if axes is not None and np.all(np.isfinite(axes[leaf])) and (
                    abs(float(d @ axes[leaf])) < math.cos(max_axis_angle_rad)):
                continue
            if centres is not None and np.all(np.isfinite(centres[leaf])):
                rel = p0 - centres[leaf]
                r = math.hypot(rel[0], rel[1])
                if r == 0 or abs(d[0] * rel[1] - d[1] * rel[0]) > math.sin(max_angle_rad) * r:
                    continue
            score = float(w[b]) * int(on.sum())  # Eq. 8 weight × collinear support
            if on.sum() >= 2 and (best is None or score > best[0]):
                along = (pts[on] - p0) @ d
                best = (score, p0, d, float(np.ptp(along)) + 1.0, int(on.sum()))
        if best is not None:
            out.append((leaf, *best[1:]))
    if not out:
        return PrimaryVeins(np.zeros(0, np.int32), np.zeros((0, 2)), np.zeros((0, 2)),
                            np.zeros(0), np.zeros(0, np.int32))
    leaf, p, d, length, sup = zip(*out, strict=True)
    return PrimaryVeins(np.asarray(leaf, np.int32), np.asarray(p), np.asarray(d),
                        np.asarray(length), np.asarray(sup, np.int32))
