"""Tests of weeding.leaves (watershed) and weeding.veins (Hessian ridges, joints, branches)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.weeding.config import LeafConfig
from cropsight.weeding.leaves import leaf_gradient, segment_leaves
from cropsight.weeding.stems import segment_weights
from cropsight.weeding.veins import leaf_axes, primary_veins, ridge_strength, vein_branches


def test_two_leaves_split_by_a_height_step():
    """One plant: left leaf 40 mm high, right leaf 60 mm, same hue → two leaves."""
    height = np.zeros((60, 80), np.float32)
    height[10:50, 10:40] = 0.04
    height[10:50, 40:70] = 0.06
    plants = (height > 0).astype(np.int32)
    hue = np.full(height.shape, 100.0, np.float32)
    leaves, leaf_plant = segment_leaves(height, hue, plants)
    assert leaf_plant.tolist() == [1, 1]
    assert leaves[30, 20] != leaves[30, 60] and leaves[30, 20] > 0 and leaves[30, 60] > 0
    assert (leaves > 0).sum() == plants.sum()  # the watershed fills the plant


def test_hue_edge_splits_and_wraps():
    height = np.full((40, 60), 0.05, np.float32)
    hue = np.full(height.shape, 60.0, np.float32)
    hue[:, 30:] = 120.0
    plants = np.ones(height.shape, np.int32)
    leaves, _ = segment_leaves(height, hue, plants)
    assert leaves[20, 10] != leaves[20, 50]
    wrap = np.full(height.shape, 359.0, np.float32)
    wrap[:, 30:] = 1.0  # 2° apart across 0/360: no edge
    assert leaf_gradient(height, wrap).max() < LeafConfig().edge_threshold


def test_degenerate_leaves_and_bad_input():
    z = np.zeros((20, 20), np.float32)
    leaves, lp = segment_leaves(z, z, np.zeros((20, 20), np.int32))
    assert not leaves.any() and lp.size == 0
    with pytest.raises(InputError, match="same shape"):
        segment_leaves(z, z[:5], np.zeros((20, 20), np.int32))


def _vein_leaf():
    """A leaf with a bright horizontal midrib and two side veins meeting it (a T and a Y)."""
    gray = np.full((60, 100), 80, np.uint8)
    cv2.line(gray, (10, 30), (90, 30), 160, 2)
    cv2.line(gray, (40, 30), (40, 8), 160, 2)
    cv2.line(gray, (65, 30), (80, 52), 160, 2)
    leaves = np.ones(gray.shape, np.int32)
    return gray, leaves


def test_ridges_skeleton_joints_and_branches():
    gray, leaves = _vein_leaf()
    r = ridge_strength(gray, 1.5)
    assert r[30, 50] > 5 * max(r[15, 20], 1e-3)  # on the vein vs the blade
    veins = vein_branches(gray, leaves)
    assert len(veins.joints) >= 2
    assert np.any(np.hypot(*(veins.joints - [40, 30]).T) < 4)
    assert np.any(np.hypot(*(veins.joints - [65, 30]).T) < 4)
    # the longest branch lies along the midrib (horizontal)
    longest = int(np.argmax(veins.lengths_px))
    assert abs(veins.directions[longest, 1]) < 0.1 and veins.lengths_px[longest] > 15
    assert veins.joint_counts[longest] >= 1
    assert len(veins.lengths_px) >= 4


def test_veins_degenerate_and_bad():
    flat = np.full((30, 30), 90, np.uint8)
    v = vein_branches(flat, np.ones((30, 30), np.int32))
    assert not v.skeleton.any() and v.lengths_px.size == 0
    with pytest.raises(InputError, match="grey"):
        ridge_strength(np.zeros((3, 3, 3)), 1.0)
    with pytest.raises(InputError, match="same shape"):
        vein_branches(flat, np.ones((10, 10), np.int32))


def _herringbone(stem=(10.0, 40.0), angle_deg=0.0, size=(80, 120)):
    """A bright midrib from ``stem`` along ``angle_deg`` with side veins at 50° every 12 px
    on a dark leaf (one leaf label); grey image uint8."""
    h, w = size
    gray = np.full(size, 60, np.uint8)
    a = np.radians(angle_deg)
    d = np.array([np.cos(a), np.sin(a)])
    tip = np.asarray(stem) + 100 * d
    cv2.line(gray, tuple(np.rint(stem).astype(int)), tuple(np.rint(tip).astype(int)), 200, 1)
    for s in range(20, 95, 12):
        base = np.asarray(stem) + s * d
        for side in (-1, 1):
            b = np.radians(angle_deg + side * 50)
            end = base + 22 * np.array([np.cos(b), np.sin(b)])
            cv2.line(gray, tuple(np.rint(base).astype(int)), tuple(np.rint(end).astype(int)),
                     200, 1)
    return gray, np.ones(size, np.int32)


def test_primary_vein_is_the_midrib_through_its_side_vein_joints():
    gray, leaves = _herringbone()
    veins = vein_branches(gray, leaves)
    weights = segment_weights(veins.lengths_px, veins.joint_counts)
    prim = primary_veins(veins, weights, leaves)
    assert prim.leaf.tolist() == [1]
    # the midrib line y = 40 through the stem (10, 40): direction along x, long
    assert abs(prim.directions[0, 1]) < 0.03
    assert abs(prim.points[0, 1] - 40.0) < 1.0
    assert prim.lengths[0] > 60
    # a radial prior at the stem keeps the midrib; one 90° off the midrib rejects every line
    at_stem = primary_veins(veins, weights, leaves, centres=np.array([[np.nan] * 2, [10, 40]]),
                            max_angle_rad=np.radians(20))
    assert at_stem.leaf.tolist() == [1] and abs(at_stem.directions[0, 1]) < 0.03
    off = primary_veins(veins, weights, leaves, centres=np.array([[np.nan] * 2, [50, -400]]),
                        max_angle_rad=np.radians(5))
    assert off.leaf.size == 0


def test_primary_veins_degenerate_and_bad():
    flat = np.full((30, 30), 80, np.uint8)
    leaves = np.ones((30, 30), np.int32)
    v = vein_branches(flat, leaves)
    assert primary_veins(v, np.zeros(0), leaves).leaf.size == 0
    with pytest.raises(InputError, match="weights"):
        primary_veins(v, np.ones(3), leaves)


def test_leaf_axes_are_the_long_axis_and_select_the_midrib():
    # an ellipse leaf 60 x 20 px at 30°: its principal axis is at 30°
    leaves = np.zeros((100, 100), np.int32)
    cv2.ellipse(leaves, (50, 50), (30, 10), 30, 0, 360, 1, -1)
    ax = leaf_axes(leaves, 1)
    assert np.isnan(ax[0]).all()
    ang = np.degrees(np.arctan2(ax[1, 1], ax[1, 0])) % 180
    assert abs(ang - 30) < 1.0
    # in given coordinates (here the image mirrored in u) the axis follows them
    vv, uu = np.mgrid[0:100, 0:100].astype(float)
    mirrored = leaf_axes(leaves, 1, np.stack([-uu, vv], axis=2))
    assert abs(np.degrees(np.arctan2(mirrored[1, 1], -mirrored[1, 0])) % 180 - 30) < 1.0
    # the herringbone's midrib runs along x: an axis along x keeps it, one along y drops it
    gray, herring = _herringbone()
    veins = vein_branches(gray, herring)
    w = segment_weights(veins.lengths_px, veins.joint_counts)
    along = primary_veins(veins, w, herring, axes=np.array([[np.nan] * 2, [1.0, 0.0]]),
                          max_axis_angle_rad=np.radians(20))
    assert along.leaf.tolist() == [1] and abs(along.directions[0, 1]) < 0.03
    across = primary_veins(veins, w, herring, axes=np.array([[np.nan] * 2, [0.0, 1.0]]),
                           max_axis_angle_rad=np.radians(20))
    assert all(abs(d[1]) > np.cos(np.radians(20)) for d in across.directions)
    # degenerate: no leaves, a leaf of two pixels
    assert leaf_axes(np.zeros((5, 5), np.int32), 0).shape == (1, 2)
    tiny = np.zeros((5, 5), np.int32)
    tiny[2, 2:4] = 1
    assert np.isnan(leaf_axes(tiny, 1)[1]).all()
