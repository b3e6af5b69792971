"""Tests of weeding.stems: ray-plane stems, tool frame, Eq. 8 weights, Eq. 9 IRLS."""

from __future__ import annotations

import numpy as np
import pytest
from beds import CAMERA

from cropsight.cloud import Cloud, fit_ground
from cropsight.errors import InputError
from cropsight.weeding.config import ToolConfig
from cropsight.weeding.stems import (
    canopy_top_stems,
    crown_points,
    crown_spreads,
    footprint_stems,
    ground_to_tool,
    irls_centre,
    segment_weights,
    stems_to_ground,
    truncated_crown_stems,
    view_distance,
)


def _flat_ground(height=0.75):
    cloud = Cloud.from_depth(np.full(CAMERA.shape, height, np.float32), CAMERA)
    return fit_ground(cloud)


def test_stems_on_a_flat_ground_are_exact():
    g = _flat_ground()
    assert g.ok
    uv = np.array([[CAMERA.cx, CAMERA.cy], [CAMERA.cx + 36.5, CAMERA.cy]])
    p = stems_to_ground(uv, CAMERA, g)
    np.testing.assert_allclose(p[:, 2], 0.0, atol=1e-6)
    np.testing.assert_allclose(np.hypot(*(p[1, :2] - p[0, :2])), 0.075, atol=1e-6)


def test_tool_frame_after_latency():
    p = np.array([[0.1, 0.3, 0.0]])
    tool = ToolConfig(tool_offset_m=(0.0, -0.5, 0.0), latency_s=0.2, speed_mps=1.0)
    np.testing.assert_allclose(ground_to_tool(p, tool), [[0.1, 0.6, 0.0]])


def test_eq8_weights():
    w = segment_weights(np.array([10.0, 20.0, 5.0]), np.array([0, 2, 1]))
    np.testing.assert_allclose(w, [10 * 1 / 6, 20 * 6 / 6, 5 * 3 / 6])
    with pytest.raises(InputError, match="match"):
        segment_weights(np.ones(2), np.ones(3))


def test_irls_finds_the_common_point_and_drops_outliers():
    rng = np.random.default_rng(0)
    centre = np.array([40.0, 25.0])
    angles = rng.uniform(0, np.pi, 8)
    dirs = np.stack([np.cos(angles), np.sin(angles)], 1)
    points = centre + dirs * rng.uniform(5, 30, (8, 1))
    points[:2] += np.array([[15.0, -12.0], [-10.0, 18.0]])  # two veins that miss the stem
    res = irls_centre(points, dirs, np.ones(8))
    assert res.ok
    np.testing.assert_allclose(res.centre_px, centre, atol=1e-6)
    assert not res.active[:2].any() and res.active[2:].all()


def test_irls_degenerate_and_bad():
    res = irls_centre(np.array([[0.0, 0.0], [0.0, 5.0]]), np.array([[1.0, 0.0], [1.0, 0.0]]),
                      np.ones(2))
    assert not res.ok and "parallel" in res.reason
    assert not irls_centre(np.zeros((1, 2)), np.ones((1, 2)), np.ones(1)).ok
    with pytest.raises(InputError, match="non-zero"):
        irls_centre(np.zeros((2, 2)), np.zeros((2, 2)), np.ones(2))
    with pytest.raises(InputError, match="successful"):
        stems_to_ground(np.zeros((1, 2)), CAMERA, fit_ground(Cloud.from_depth(
            np.full(CAMERA.shape, np.nan, np.float32), CAMERA)))


def _disc_scene(centre_x_m=0.3, disc_radius_m=0.08, disc_height_m=0.1, camera_height_m=0.95):
    """Nadir camera over level soil; one flat disc canopy (a table on its stem) at
    ``disc_height_m`` whose stem is (x, 0) on the soil. Exact depth and labels (1 = disc)."""
    rays = CAMERA.ray_grid().astype(np.float64)
    z = camera_height_m - disc_height_m
    hit = np.hypot(rays[..., 0] * z - centre_x_m, rays[..., 1] * z) <= disc_radius_m
    depth = np.where(hit, z, camera_height_m).astype(np.float32)
    return depth, hit.astype(np.int32)


def test_footprint_stems_are_free_of_the_canopy_parallax():
    """The disc's image centroid meets the soil X·h / (H − h) beyond the stem (35 mm here);
    its footprint on the ground plane is centred on the stem."""
    depth, labels = _disc_scene()
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    assert ground.ok
    stem_g, stem_px = footprint_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA)
    true_g = stems_to_ground(np.array([[CAMERA.cx + CAMERA.fx * 0.3 / 0.95, CAMERA.cy]]),
                             CAMERA, ground)
    err_mm = np.linalg.norm(stem_g[0, :2] - true_g[0, :2]) * 1e3
    rr, cc = np.nonzero(labels)
    image_centroid = stems_to_ground(np.array([[cc.mean(), rr.mean()]]), CAMERA, ground)
    parallax_mm = np.linalg.norm(image_centroid[0, :2] - true_g[0, :2]) * 1e3
    assert err_mm < 1.0
    assert parallax_mm == pytest.approx(300.0 * 0.1 / 0.85, rel=0.05)
    back = stems_to_ground(stem_px, CAMERA, ground)  # the returned pixel is the stem base
    np.testing.assert_allclose(back[0, :2], stem_g[0, :2], atol=1e-6)


def test_footprint_stems_degenerate_and_bad():
    depth, labels = _disc_scene()
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    g, uv = footprint_stems(labels, cloud.xyz, np.zeros_like(cloud.valid), 1, ground, CAMERA)
    assert np.isnan(g).all() and np.isnan(uv).all()  # no valid point: NaN, no crash
    with pytest.raises(InputError, match="same"):
        footprint_stems(labels[:10], cloud.xyz, cloud.valid, 1, ground, CAMERA)
    with pytest.raises(InputError, match="successful"):
        footprint_stems(labels, cloud.xyz, cloud.valid, 1, fit_ground(Cloud.from_depth(
            np.full(CAMERA.shape, np.nan, np.float32), CAMERA)), CAMERA)


def _lopsided_rosette():
    """Flat soil 0.95 m below the camera; a crown (disc r = 30 mm, 0.1 m high) on the optical
    axis over the stem and one long low leaf (20 mm high, 40-150 mm along +x) on one side."""
    H = 0.95
    rays = CAMERA.ray_grid()
    depth = np.full(CAMERA.shape, H, np.float32)
    leaf_z = H - 0.02
    x_leaf = rays[..., 0] * leaf_z
    y_leaf = rays[..., 1] * leaf_z
    leaf = (x_leaf > 0.04) & (x_leaf < 0.15) & (np.abs(y_leaf) < 0.03)
    depth[leaf] = leaf_z
    crown_z = H - 0.1
    crown = np.hypot(rays[..., 0] * crown_z, rays[..., 1] * crown_z) < 0.03
    depth[crown] = crown_z
    return depth, (leaf | crown).astype(np.int32), crown


def test_canopy_top_stems_follow_the_crown_not_the_spread_of_low_leaves():
    depth, labels, crown = _lopsided_rosette()
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    assert ground.ok
    true_g = stems_to_ground(np.array([[CAMERA.cx, CAMERA.cy]]), CAMERA, ground)[0, :2]
    share = crown.sum() / labels.sum()  # exactly the crown's points
    top_g, top_px = canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA,
                                     float(share))
    foot_g, _ = footprint_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA)
    assert np.linalg.norm(top_g[0, :2] - true_g) * 1e3 < 1.0
    assert np.linalg.norm(foot_g[0, :2] - true_g) * 1e3 > 20.0  # pulled toward the leaf
    np.testing.assert_allclose(stems_to_ground(top_px, CAMERA, ground)[0, :2], top_g[0, :2],
                               atol=1e-6)
    all_g, _ = canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0)
    np.testing.assert_allclose(all_g, foot_g, atol=1e-9)  # share 1 = the footprint centroid


def test_canopy_top_stems_degenerate_and_bad():
    depth, labels, _ = _lopsided_rosette()
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    g, uv = canopy_top_stems(labels, cloud.xyz, np.zeros_like(cloud.valid), 2, ground,
                             CAMERA, 0.3)
    assert np.isnan(g).all() and np.isnan(uv).all()  # no valid point (and an empty plant 2)
    with pytest.raises(InputError, match="top_share"):
        canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 0.0)
    with pytest.raises(InputError, match="same"):
        canopy_top_stems(labels[:10], cloud.xyz, cloud.valid, 1, ground, CAMERA, 0.3)


def _cut_crown(crown_v_px: float, crown_radius_m=0.05, crown_height_m=0.15,
               camera_height_m=0.95):
    """Nadir camera over level soil; a flat round crown (radius, height above the soil)
    seen centred on image column cx, row ``crown_v_px``: depth, labels (1 = crown) and the
    image row of its stem on the soil (nearer the centre: parallax)."""
    rays = CAMERA.ray_grid()
    z = camera_height_m - crown_height_m
    stem_y = (crown_v_px - CAMERA.cy) / CAMERA.fy * z
    crown = np.hypot(rays[..., 0] * z, rays[..., 1] * z - stem_y) < crown_radius_m
    depth = np.where(crown, z, camera_height_m).astype(np.float32)
    return depth, crown.astype(np.int32), CAMERA.cy + stem_y / camera_height_m * CAMERA.fy


def test_truncated_crown_stems_undo_the_cut_of_the_view():
    view = np.ones(CAMERA.shape, bool)
    dist, out = view_distance(view)
    for crown_v, plain_min_mm, fit_max_mm in ((CAMERA.height - 6.0, 10.0, 3.0),
                                              (CAMERA.cy, -1.0, 1e-6)):
        depth, labels, stem_v = _cut_crown(crown_v)
        cloud = Cloud.from_depth(depth, CAMERA)
        ground = fit_ground(cloud)
        assert ground.ok
        true_g = stems_to_ground(np.array([[CAMERA.cx, stem_v]]), CAMERA, ground)[0, :2]
        plain, _ = canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0)
        fit, fit_px = truncated_crown_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA,
                                            1.0, dist, out)
        plain_mm = 1e3 * np.linalg.norm(plain[0, :2] - true_g)
        fit_mm = 1e3 * np.linalg.norm(fit[0, :2] - true_g)
        # the crown's outer half lies beyond the image border at its height: the centroid of
        # what is seen is pulled inward; the truncated fit puts the stem back near its place
        assert plain_mm > plain_min_mm and fit_mm < fit_max_mm
        np.testing.assert_allclose(stems_to_ground(fit_px, CAMERA, ground)[0, :2],
                                   fit[0, :2], atol=1e-6)
        if plain_min_mm < 0:  # whole crown in view: the fit is the plain centroid
            np.testing.assert_allclose(fit, plain, atol=1e-9)


def test_view_distance_and_truncated_fit_degenerate_and_bad():
    view = np.ones((9, 12), bool)
    dist, out = view_distance(view)
    assert dist[4, 0] == 0 and dist[4, 3] == 3  # the image border is the edge
    np.testing.assert_allclose(out[4, 2], [-1.0, 0.0], atol=1e-6)  # toward the left border
    assert (view_distance(np.zeros((5, 5), bool))[0] == 0).all()
    with pytest.raises(InputError, match="bool"):
        view_distance(np.ones((5, 5), np.uint8))
    depth, labels, _ = _cut_crown(CAMERA.cy)
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    d, o = view_distance(np.ones(CAMERA.shape, bool))
    g, uv = truncated_crown_stems(labels, cloud.xyz, np.zeros_like(cloud.valid), 2, ground,
                                  CAMERA, 0.3, d, o)
    assert np.isnan(g).all() and np.isnan(uv).all()  # no valid point (and an empty plant 2)
    with pytest.raises(InputError, match="grid"):
        truncated_crown_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 0.3,
                              d[:10], o)


def _crown_and_leaf(camera_height_m=0.95):
    """Nadir camera over level soil; a plant under the image centre: a young crown (radius
    25 mm, 0.15 m high) over the stem and one older leaf (40-110 mm out along +x, 60 mm
    wide, 0.10 m high) on one side: depth and labels (1 = plant)."""
    rays = CAMERA.ray_grid()
    depth = np.full(CAMERA.shape, camera_height_m, np.float32)
    z_leaf, z_crown = camera_height_m - 0.10, camera_height_m - 0.15
    x, y = rays[..., 0] * z_leaf, rays[..., 1] * z_leaf
    leaf = (x > 0.04) & (x < 0.11) & (np.abs(y) < 0.03)
    depth[leaf] = z_leaf
    crown = np.hypot(rays[..., 0] * z_crown, rays[..., 1] * z_crown) < 0.025
    depth[crown] = z_crown
    return depth, (leaf | crown).astype(np.int32)


def test_height_power_pulls_the_stem_to_the_highest_leaves():
    depth, labels = _crown_and_leaf()
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    assert ground.ok
    true_g = stems_to_ground(np.array([[CAMERA.cx, CAMERA.cy]]), CAMERA, ground)[0, :2]
    plain, _ = canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0)
    powered, px = canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0,
                                   height_power=3.0)
    plain_mm = 1e3 * np.linalg.norm(plain[0, :2] - true_g)
    powered_mm = 1e3 * np.linalg.norm(powered[0, :2] - true_g)
    # the leaf holds more points than the crown: the plain centroid sits out on it; weighed
    # by height³ the crown (1.5× higher, 3.4× the weight per point) pulls the stem back
    assert plain_mm > 30.0 and powered_mm < 0.65 * plain_mm
    np.testing.assert_allclose(stems_to_ground(px, CAMERA, ground)[0, :2], powered[0, :2],
                               atol=1e-6)
    # same weights in the truncated fit: a crown far from the view's edge keeps the centroid
    d, o = view_distance(np.ones(CAMERA.shape, bool))
    fit, _ = truncated_crown_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0,
                                   d, o, height_power=3.0)
    np.testing.assert_allclose(fit, powered, atol=1e-9)
    zero, _ = canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0,
                               height_power=0.0)
    np.testing.assert_allclose(zero, plain, atol=1e-12)
    for bad in (-1.0, float("nan")):
        with pytest.raises(InputError, match="height_power"):
            canopy_top_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0,
                             height_power=bad)


def test_crown_spread_floor_for_a_crown_cut_past_its_middle():
    dist, out = view_distance(np.ones(CAMERA.shape, bool))
    depth, labels, _ = _cut_crown(CAMERA.cy)
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    whole = crown_spreads(labels, cloud.xyz, cloud.valid, 1, ground, 1.0)
    np.testing.assert_allclose(whole, [0.025], rtol=0.03)  # a 50 mm disc: σ = R / 2
    # the crown's middle lies beyond the image border at its height: what is seen is a
    # narrow cap, whose spread along the edge is well under the crown's
    depth, labels, stem_v = _cut_crown(CAMERA.height + 10.0)
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    true_g = stems_to_ground(np.array([[CAMERA.cx, stem_v]]), CAMERA, ground)[0, :2]
    assert crown_spreads(labels, cloud.xyz, cloud.valid, 1, ground, 1.0)[0] < 0.7 * whole[0]
    plain, _ = truncated_crown_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0,
                                     dist, out)
    floored, _ = truncated_crown_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA,
                                       1.0, dist, out, spread_floor_m=whole)
    plain_mm = 1e3 * np.linalg.norm(plain[0, :2] - true_g)
    floored_mm = 1e3 * np.linalg.norm(floored[0, :2] - true_g)
    assert floored_mm < 1.5 and floored_mm < 0.5 * plain_mm
    unset, _ = truncated_crown_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0,
                                     dist, out, spread_floor_m=np.array([np.nan]))
    np.testing.assert_allclose(unset, plain, atol=1e-12)  # NaN: no floor
    with pytest.raises(InputError, match="one σ per plant"):
        truncated_crown_stems(labels, cloud.xyz, cloud.valid, 1, ground, CAMERA, 1.0, dist,
                              out, spread_floor_m=np.ones(2))
    assert np.isnan(crown_spreads(labels, cloud.xyz, np.zeros_like(cloud.valid), 1, ground,
                                  1.0)).all()


def test_crown_points_computed_once_give_the_same_spread_and_fit():
    view = np.ones(CAMERA.shape, bool)
    dist, out = view_distance(view)
    depth, labels, _ = _cut_crown(CAMERA.height - 6.0)
    cloud = Cloud.from_depth(depth, CAMERA)
    ground = fit_ground(cloud)
    args = (labels, cloud.xyz, cloud.valid, 1, ground)
    pts = crown_points(*args, 0.5, 3.0)
    np.testing.assert_array_equal(crown_spreads(*args, 0.5, 3.0, points=pts),
                                  crown_spreads(*args, 0.5, 3.0))
    alone = truncated_crown_stems(*args, CAMERA, 0.5, dist, out, height_power=3.0)
    shared = truncated_crown_stems(*args, CAMERA, 0.5, dist, out, height_power=3.0,
                                   points=pts)
    np.testing.assert_array_equal(alone[0], shared[0])
    assert np.isfinite(alone[0]).all()
