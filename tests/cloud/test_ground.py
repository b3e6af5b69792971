"""Ground fitting and levelling: exact tilted planes, vegetated scenes, leaf layers, failure."""

from __future__ import annotations

import numpy as np
import pytest
from cloud_scenes import make_scene, rotation_xy

from cropsight.camera import rotation_between
from cropsight.cloud import (
    Cloud,
    GroundConfig,
    fit_ground,
    height_above_plane,
    levelling_transform,
    up_from_attitude,
)
from cropsight.errors import InputError


def angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(abs(np.dot(a, b)), -1, 1)))


def noisy_up(normal, deg, seed):
    """The true up tilted by ``deg`` (an IMU-like prior)."""
    return rotation_xy(deg, -deg / 2) @ normal


@pytest.mark.parametrize("method", ["msac", "ransac"])
@pytest.mark.parametrize(("veg", "seed"), [(0.4, 0), (0.5, 1), (0.6, 2)])
def test_ground_on_vegetated_scenes(method, veg, seed):
    s = make_scene(160, 120, seed, vegetation_fraction=veg)
    c = Cloud.from_depth(s.depth, s.camera)
    fit = fit_ground(c, GroundConfig(method=method), up=noisy_up(s.normal, 2.0, seed), rng=seed)
    assert fit.ok, fit.reason
    assert angle_deg(fit.normal, s.normal) <= 0.5
    assert abs(fit.offset_m - s.offset_m) <= 0.01
    assert fit.normal @ s.normal > 0  # faces the camera
    veg_in = (fit.inliers & s.vegetation).sum() / s.vegetation.sum()
    assert veg_in < 0.05 and (fit.inliers & ~s.vegetation).sum() > 0.95 * (~s.vegetation).sum()
    assert fit.rms_residual_m < 0.006


def test_ground_is_deterministic_per_seed():
    s = make_scene(96, 72, 5)
    c = Cloud.from_depth(s.depth, s.camera)
    a = fit_ground(c, up=s.normal, rng=11)
    b = fit_ground(c, up=s.normal, rng=11)
    assert np.array_equal(a.normal, b.normal) and a.trials == b.trials


def test_levelling_transform_puts_ground_at_z0():
    s = make_scene(96, 72, 2, vegetation_fraction=0.3, noise_m=0.0)
    c = Cloud.from_depth(s.depth, s.camera)
    fit = fit_ground(c, up=s.normal, rng=0)
    g = c.transformed(fit.T_ground_camera, "ground")
    soil = ~s.vegetation
    assert np.abs(g.xyz[..., 2][soil]).max() < 1e-3
    assert np.allclose(fit.T_ground_camera[:3, 3], [0, 0, s.offset_m], atol=1e-3)
    # y forward: the optical axis projects onto +y, x to the right
    R = fit.T_ground_camera[:3, :3]
    fwd = R @ [0, 0, 1]
    assert fwd[1] > 0 and abs(fwd[0]) < 1e-9
    assert abs((R @ [1, 0, 0])[0]) > 0.85 and np.isclose(np.linalg.det(R), 1.0)
    # a forward camera pitched 30° down: x right stays right, the camera sits 1.5 m up
    up = np.array([0.0, -np.cos(np.radians(30)), -np.sin(np.radians(30))])
    T = levelling_transform(up, 1.5)
    assert np.allclose(T[:3, :3] @ [1, 0, 0], [1, 0, 0], atol=1e-9)
    assert np.allclose(T @ [0, 0, 0, 1], [0, 0, 1.5, 1])
    assert (T[:3, :3] @ [0, 0, 1])[1] > 0.8  # looks forward along +y
    h = height_above_plane(c, fit.normal, fit.offset_m)
    assert np.allclose(h[s.vegetation], g.xyz[..., 2][s.vegetation], atol=1e-4)


def test_image_up_forward_axis_keeps_the_heading_of_a_downward_camera_on_a_slope():
    # a camera looking down at soil tilted 12° / -6° (the scene's default): the optical
    # axis projects on the plane in the slope's direction, image up does not turn with it
    s = make_scene(96, 72, 3, vegetation_fraction=0.3, noise_m=0.0)
    c = Cloud.from_depth(s.depth, s.camera)
    by_axis = fit_ground(c, up=s.normal, rng=0)
    by_image = fit_ground(c, GroundConfig(forward_axis="image_up"), up=s.normal, rng=0)
    assert np.allclose(by_axis.normal, by_image.normal)
    R = by_image.T_ground_camera[:3, :3]
    image_up = R @ [0, -1, 0]
    assert image_up[1] > 0.95 and abs(image_up[0]) < 1e-9  # image up → +y, no x part
    assert np.allclose(by_image.T_ground_camera[:3, 3], by_axis.T_ground_camera[:3, 3])
    assert abs((by_axis.T_ground_camera[:3, :3] @ [0, -1, 0])[0]) > 0.05  # turned by slope
    with pytest.raises(ValueError):
        GroundConfig(forward_axis="sideways")


def test_rodrigues_and_levelling_edge_cases():
    for a in ([0, 0, 1], [0, 0, -1], [1, 0, 0], [0.3, -0.2, 0.9]):
        R = rotation_between(a, [0, 0, 1])
        assert np.allclose(R @ (np.array(a) / np.linalg.norm(a)), [0, 0, 1])
        assert np.isclose(np.linalg.det(R), 1.0) and np.allclose(R @ R.T, np.eye(3))
    # a nadir camera: forward falls back to the image's up direction
    T = levelling_transform(np.array([0.0, 0.0, -1.0]), 1.2)
    assert np.allclose(T[:3, :3] @ [0, -1, 0], [0, 1, 0]) and np.allclose(T[:3, 3], [0, 0, 1.2])
    up = up_from_attitude(rotation_between([0, -1, 0], [0, 0, 1]))
    assert np.allclose(up, [0, -1, 0])


def test_colour_weighted_fit_finds_soil_under_leaf_layer():
    plain_soil = weighted_soil = 0
    seeds = range(20)
    for seed in seeds:
        s = make_scene(128, 96, seed, vegetation_fraction=0.58, leaf_layer_m=0.12,
                       blob_radius_frac=(0.03, 0.08))
        c = Cloud.from_depth(s.depth, s.camera)
        plain = fit_ground(c, up=s.normal, rng=seed)
        weighted = fit_ground(c, up=s.normal, rng=seed, weights=1.0 + s.p_ground)
        plain_soil += abs(plain.offset_m - s.offset_m) < 0.01
        weighted_soil += abs(weighted.offset_m - s.offset_m) < 0.01
    assert plain_soil <= 0.2 * len(seeds)  # plain MSAC takes the leaf plane
    assert weighted_soil >= 0.95 * len(seeds)


def test_ground_failures_are_not_exceptions():
    s = make_scene(64, 48, 0)
    nan = Cloud.from_depth(np.full((48, 64), np.nan, np.float32), s.camera)
    fit = fit_ground(nan)
    assert not fit.ok and "too few" in fit.reason and fit.T_ground_camera is None
    c = Cloud.from_depth(s.depth, s.camera)
    side = fit_ground(c, up=[1.0, 0.0, 0.0], rng=0)  # no ground plane within 5° of sideways
    assert not side.ok and side.T_ground_camera is None
    strict = fit_ground(c, GroundConfig(max_normal_angle_deg=0.001), up=[1.0, 0.0, 0.0], rng=0)
    assert not strict.ok and "expected up" in strict.reason
    rng = np.random.default_rng(0)
    blob = Cloud.from_points(rng.normal(0, 1.0, (5000, 3)).astype(np.float32) + [0, 0, 5])
    weak = fit_ground(blob, GroundConfig(max_normal_angle_deg=None), rng=0)
    assert not weak.ok and "support" in weak.reason


def test_ground_bad_input():
    s = make_scene(64, 48, 0)
    c = Cloud.from_depth(s.depth, s.camera)
    with pytest.raises(InputError, match="weights"):
        fit_ground(c, weights=np.ones((10, 10)))
    with pytest.raises(InputError, match="≥ 0"):
        fit_ground(c, weights=-np.ones(c.shape))
    with pytest.raises(InputError, match="up"):
        fit_ground(c, up=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="Cloud"):
        fit_ground(s.depth)
