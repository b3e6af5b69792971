"""Elevation (Eq. 2–3), edge contours (§3.2), confidence (Eq. 4), ground fit."""

import numpy as np
import pytest

from cropsight.camera import Intrinsics, camera_pose
from cropsight.errors import CalibrationError, InputError
from cropsight.rows import (
    ElevationConfig,
    GroundConfig,
    confidence_image,
    edge_contours,
    elevation_image,
    ground_frame_from_plane,
    ground_transform,
    heights_above_ground,
    rasterise_heights,
)


def test_elevation_grey_band_and_dilation():
    h = np.full((20, 20), np.nan, np.float32)
    h[2, 2], h[10, 10], h[15, 15], h[5, 15] = 0.02, 0.10, 0.40, 0.28
    el = elevation_image(h)
    assert el.raw[10, 10] == int(0.10 / 0.25 * 255)  # Eq. 2 on the fixed 0–25 cm scale
    assert el.kept[10, 10] and el.kept[5, 15]  # 10 and 28 cm canopies survive the band
    assert not el.kept[2, 2] and not el.kept[15, 15]  # 2 cm clutter and 40 cm dropped
    assert (el.grey > 0).sum() == 2 * 16  # each kept point dilated into a 4×4 block
    literal = elevation_image(h, ElevationConfig(crop_height_m=0.0157, band_high_factor=1.5))
    # the literal h_c keeps only 0.8–2.4 cm: the 2 cm clutter, none of the plants
    assert literal.kept.sum() == 1 and literal.kept[2, 2]


def test_elevation_frame_minmax_and_degenerate():
    h = np.array([[0.1, 0.2], [0.3, np.nan]], np.float32)
    el = elevation_image(h, ElevationConfig(scaling="frame_minmax"))
    assert el.raw[0, 0] == 0 and el.raw[1, 0] == 255
    empty = elevation_image(np.full((8, 8), np.nan, np.float32))
    assert not empty.grey.any() and not empty.kept.any()
    with pytest.raises(InputError, match="inf"):
        elevation_image(np.full((4, 4), np.inf, np.float32))
    with pytest.raises(InputError, match=r"\(H, W\)"):
        elevation_image(np.zeros(4, np.float32))


def test_rasterise_heights_keeps_highest():
    out = rasterise_heights(np.array([[1, 1], [1.2, 0.9], [5, 5]]), np.array([0.1, 0.2, 0.3]),
                            (4, 4))
    assert out[1, 1] == pytest.approx(0.2) and np.isnan(out[0, 0])
    with pytest.raises(InputError, match="heights"):
        rasterise_heights(np.zeros((2, 2)), np.zeros(3), (4, 4))


def test_heights_above_ground_of_flat_ground():
    intr = Intrinsics.from_fov(40, 30, hfov_deg=60.0)
    T = camera_pose(1.0, 90.0)  # looking straight down from 1 m
    pts = intr.ray_grid() * np.float32(1.0)
    assert np.allclose(heights_above_ground(pts, T), 0.0, atol=1e-5)


def _two_rows(h=60, w=80):
    rgb = np.empty((h, w, 3), np.uint8)
    rgb[:] = (120, 90, 60)
    truth = np.zeros((h, w), bool)
    truth[:, 10:25] = True
    truth[:, 45:65] = True
    rgb[truth] = (40, 170, 40)
    return rgb, truth


def test_edge_contours_recover_rows_cut_by_the_border():
    rgb, truth = _two_rows()
    ec = edge_contours(rgb)
    region = ec.region > 0
    iou = (region & truth).sum() / (region | truth).sum()
    assert iou > 0.9
    assert len(ec.contours) == 2
    assert ec.vegetation_ratio == pytest.approx(truth.mean(), abs=0.01)


def test_edge_contours_degenerate_and_bad_input():
    flat = np.full((30, 40, 3), 100, np.uint8)
    ec = edge_contours(flat)
    assert not ec.region.any() and ec.contours == [] and ec.exg_contrast == 0.0
    with pytest.raises(InputError, match="uint8"):
        edge_contours(np.zeros((30, 40, 3), np.float32))


def test_confidence_image_eq4():
    edge = np.array([[0, 255, 255]], np.uint8)
    elev = np.array([[100, 0, 200]], np.uint8)
    assert confidence_image(edge, elev).tolist() == [[100, 255, 255]]  # saturated at 255
    assert confidence_image(edge, elev, w=0.0).tolist() == [[0, 255, 255]]
    with pytest.raises(InputError, match="differ"):
        confidence_image(edge, np.zeros((2, 3), np.uint8))
    with pytest.raises(InputError, match="uint8"):
        confidence_image(edge.astype(float), elev)


def test_ground_transform_from_soil_and_mount(rows_scene):
    color, depth, intr, T_true, crop = rows_scene(pitch_deg=38.0)
    pts = intr.ray_grid() * depth[..., None]
    soil = ~crop & np.isfinite(depth)
    T, source = ground_transform(pts, soil, None, GroundConfig(camera_pitch_deg=38.0))
    assert source == "soil_fit"
    assert np.allclose(T, T_true, atol=1e-4)
    # the origin lies on the vehicle's vertical from the mount pitch: a mount 3° off puts
    # it h·tan 3° along y only (here 1 m × 0.052); the normal's foot is T_true
    T35, _ = ground_transform(pts, soil, None, GroundConfig())
    assert np.allclose(T35[:3, :3], T_true[:3, :3], atol=1e-4)
    assert abs(T35[0, 3] - T_true[0, 3]) < 1e-4 and abs(T35[2, 3] - T_true[2, 3]) < 1e-4
    dy = np.tan(np.radians(3.0))
    assert T35[1, 3] - T_true[1, 3] == pytest.approx(dy, abs=2e-3)
    Tn, _ = ground_transform(pts, soil, None, GroundConfig(origin_along="normal"))
    assert np.allclose(Tn, T_true, atol=1e-4)
    T2, source2 = ground_transform(None, None, None, GroundConfig(camera_pitch_deg=38.0))
    assert source2 == "mount" and np.allclose(T2, T_true, atol=1e-9)


def test_ground_origin_below_the_camera_on_a_tilted_plane():
    # level camera frame pitched 38°: soil rolled by 2° about the forward axis, 1 m below
    p, roll, h = np.radians(38.0), np.radians(2.0), 1.0
    down = np.array([0.0, np.cos(p), np.sin(p)])  # the vehicle's down axis (camera frame)
    forward = np.array([0.0, -np.sin(p), np.cos(p)])
    right = np.array([1.0, 0.0, 0.0])
    up = -down
    n = np.cos(roll) * up + np.sin(roll) * right  # soil normal tilted toward the right
    d = -h * float(n @ down)  # n·x + d = 0 passes h below the camera on its vertical
    T = ground_frame_from_plane(n, d, forward, down)
    foot = h * down  # the point of the plane on the camera's vertical
    assert abs(float(n @ foot) + d) < 1e-12
    assert np.allclose((T @ np.r_[foot, 1.0])[:3], 0.0, atol=1e-12)  # it is the origin
    Tn = ground_frame_from_plane(n, d, forward)  # the normal's foot instead: the normal
    # leans right, so the vertical's foot lies h·sin(roll) right of it (3.5 cm for 2°)
    assert (Tn @ np.r_[foot, 1.0])[0] == pytest.approx(h * np.sin(roll), abs=1e-9)
    assert np.allclose(T[:3, :3], Tn[:3, :3]) and T[2, 3] == pytest.approx(Tn[2, 3])
    with pytest.raises(CalibrationError, match="down axis"):
        ground_frame_from_plane(n, d, forward, -down)
