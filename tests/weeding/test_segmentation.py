"""Tests of weeding.preprocess and weeding.segmentation on synthetic beds."""

from __future__ import annotations

import numpy as np
import pytest
from beds import CAMERA, make_bed

from cropsight.camera.intrinsics import Intrinsics
from cropsight.cloud import Cloud
from cropsight.errors import InputError
from cropsight.eval.metrics import iou
from cropsight.weeding.config import PreprocessConfig, SegmentationConfig
from cropsight.weeding.preprocess import preprocess_depth, register_colour_to_depth
from cropsight.weeding.segmentation import segment_vegetation


def _crop_iou(seg, bed) -> float:
    """003_ Eq. 10 on the crop: weed pixels are neither counted for nor against."""
    return iou(seg.vegetation & ~bed.weed_mask, bed.crop_mask)


def test_preprocess_applies_eq1_to_eq3():
    bed = make_bed(0)
    depth = bed.depth.copy()
    depth[100, 256] = 0.3  # nearer than 500 mm (Eq. 2)
    depth[200, 100] = 1.2  # beyond sensor height + 200 mm
    depth[300, 300] = depth[300, 300] + 0.1  # flying pixel (Eq. 3)
    cloud = preprocess_depth(depth, CAMERA, bed.rgb)
    assert not cloud.valid[100, 256] and not cloud.valid[200, 100] and not cloud.valid[300, 300]
    assert not cloud.valid[0, 0] and cloud.valid[212, 256]  # usable-area circle (Eq. 1)
    everything = preprocess_depth(depth, CAMERA, None, PreprocessConfig(
        use_usable_area=False, use_neighbour_count=False))
    assert everything.valid[0, 0] and everything.valid[300, 300]
    with pytest.raises(InputError, match="register"):
        preprocess_depth(depth, CAMERA, bed.rgb[:100])


def test_registration_identity_and_shift():
    bed = make_bed(1)
    same = register_colour_to_depth(bed.rgb, CAMERA, bed.depth, CAMERA, np.eye(4))
    np.testing.assert_allclose(same[20:-20, 20:-20].astype(int), bed.rgb[20:-20, 20:-20], atol=1)
    # colour camera 2x the resolution: sampled back at the depth pixels
    big = np.repeat(np.repeat(bed.rgb, 2, axis=0), 2, axis=1)
    cam2 = Intrinsics(730.0, 730.0, 511.5, 423.5, 1024, 848)
    reg = register_colour_to_depth(big, cam2, bed.depth, CAMERA, np.eye(4))
    diff = np.abs(reg[20:-20, 20:-20].astype(int) - bed.rgb[20:-20, 20:-20])
    assert np.median(diff) <= 1
    nan_depth = np.full_like(bed.depth, np.nan)
    assert not register_colour_to_depth(bed.rgb, CAMERA, nan_depth, CAMERA, np.eye(4)).any()


@pytest.mark.parametrize("mode", ["fusion", "colour", "depth", "auto"])
def test_modes_segment_the_crop(mode):
    bed = make_bed(2)
    seg = segment_vegetation(preprocess_depth(bed.depth, CAMERA, bed.rgb),
                             config=SegmentationConfig(mode=mode))
    assert seg.ok, seg.reason
    assert _crop_iou(seg, bed) > 0.85
    assert seg.mode == ("fusion" if mode == "auto" else mode)
    np.testing.assert_allclose(np.abs(seg.ground.normal @ bed.normal), 1.0, atol=1e-3)
    assert seg.ground.camera_height_m == pytest.approx(bed.offset_m, abs=0.003)


def test_fusion_beats_depth_when_weeds_cover_the_soil():
    """Tall dense weeds (40 mm, most of the bed): plain RANSAC may fit them; colour weights hold."""
    bed = make_bed(3, n_weeds=40, weed_height_m=0.04, ridge_amplitude_m=0.002)
    cloud = preprocess_depth(bed.depth, CAMERA, bed.rgb)
    fusion = segment_vegetation(cloud, config=SegmentationConfig(mode="fusion"))
    assert fusion.ok and _crop_iou(fusion, bed) > 0.85
    assert fusion.ground.camera_height_m == pytest.approx(bed.offset_m, abs=0.003)


def test_auto_falls_back_to_colour_at_early_growth():
    bed = make_bed(4, crop_height_m=0.008, weed_height_m=0.004, ridge_amplitude_m=0.006)
    seg = segment_vegetation(preprocess_depth(bed.depth, CAMERA, bed.rgb))
    assert seg.ok and seg.mode == "colour" and "early growth" in seg.reason
    assert seg.plant_height_m < 2 * seg.roughness_m
    assert _crop_iou(seg, bed) > 0.85


def test_auto_keeps_fusion_when_low_weeds_outnumber_the_crop():
    """150 weeds 20 mm high, two 100 mm crops of 11 % of the vegetation: the plants are
    well above the 10 mm ridges, so auto stays on fusion (q0.9 of the colour-vegetation
    heights read the weeds' 34 mm < 2 × roughness; the tallest 2 % read the crop's 88 mm)."""
    bed = make_bed(6, n_weeds=150, weed_height_m=0.02, ridge_amplitude_m=0.01,
                   crop_radius_m=0.05)
    cloud = preprocess_depth(bed.depth, CAMERA, bed.rgb)
    seg = segment_vegetation(cloud)
    assert seg.ok and seg.mode == "fusion", seg.reason
    assert seg.plant_height_m > 0.07 and seg.plant_height_m > 2 * seg.roughness_m
    assert _crop_iou(seg, bed) > 0.85
    weeds_height = segment_vegetation(cloud, config=SegmentationConfig(plant_height_quantile=0.9))
    assert weeds_height.mode == "colour" and weeds_height.plant_height_m < 0.04


def test_degenerate_inputs():
    bed = make_bed(5)
    nan_cloud = Cloud.from_depth(np.full(CAMERA.shape, np.nan, np.float32), CAMERA, bed.rgb)
    seg = segment_vegetation(nan_cloud, config=SegmentationConfig(mode="fusion"))
    assert not seg.ok and "ground" in seg.reason and not seg.vegetation.any()
    auto = segment_vegetation(nan_cloud)  # auto: colour still answers
    assert auto.ok and auto.mode == "colour" and auto.vegetation.any()
    no_colour = Cloud.from_depth(bed.depth, CAMERA)
    assert not segment_vegetation(no_colour).ok
    assert segment_vegetation(no_colour, config=SegmentationConfig(mode="depth")).ok
    with pytest.raises(InputError, match="camera-frame"):
        segment_vegetation("cloud")  # type: ignore[arg-type]


def test_missing_depth_at_leaf_edges_takes_the_colour_rule_near_vegetation():
    """A 2 px ring of drop-outs round each crop (Kinect edge drop-outs) and a lone green
    hole in the soil: with the fill the ring is vegetation again, the far hole is not."""
    import cv2

    bed = make_bed(0)
    crop = bed.crop_mask.astype(np.uint8)
    ring = crop.astype(bool) & ~cv2.erode(crop, np.ones((5, 5), np.uint8)).astype(bool)
    depth = bed.depth.copy()
    depth[ring] = np.nan
    rgb = bed.rgb.copy()
    hole = (slice(380, 384), slice(40, 44))  # soil far from any plant, green, no depth
    depth[hole] = np.nan
    rgb[hole] = (70, 135, 50)
    cloud = preprocess_depth(depth, CAMERA, rgb)
    filled = segment_vegetation(cloud, config=SegmentationConfig(mode="fusion"))
    plain = segment_vegetation(cloud, config=SegmentationConfig(mode="fusion",
                                                                fill_missing_depth_px=0))
    assert filled.vegetation[ring].mean() > 0.9 > 0.05 > plain.vegetation[ring].mean()
    assert not filled.vegetation[hole].any()
    assert _crop_iou(filled, bed) > _crop_iou(plain, bed) + 0.05


def test_lower_envelope_finds_the_soil_under_a_dense_canopy():
    """Soil-coloured 'plants' 50 mm high cover 62 % of the view in 44-px squares with 12-px
    gaps: plain RANSAC fits their tops, the lower envelope the soil in the gaps."""
    rays = CAMERA.ray_grid()
    n = np.array([0.0, 0.05, -1.0])
    n /= np.linalg.norm(n)
    vv, uu = np.mgrid[0:CAMERA.height, 0:CAMERA.width]
    tops = ((uu % 56) < 44) & ((vv % 56) < 44)
    height = np.where(tops, 0.05, 0.0)
    depth = ((height - 0.75) / (rays @ n)).astype(np.float32)
    rgb = np.empty(CAMERA.shape + (3,), np.uint8)
    rgb[:] = (132, 102, 78)  # all soil-coloured: colour says nothing
    cloud = preprocess_depth(depth, CAMERA, rgb, PreprocessConfig(use_usable_area=False))
    plain = segment_vegetation(cloud, config=SegmentationConfig(mode="depth"))
    assert np.nanmedian(plain.height_m[tops]) == pytest.approx(0.0, abs=0.005)
    assert plain.vegetation[tops].mean() < 0.1  # the tops were taken for the ground
    env = segment_vegetation(cloud, config=SegmentationConfig(mode="depth",
                                                              lower_envelope=True))
    assert env.ground.ok
    assert np.nanmedian(env.height_m[tops]) == pytest.approx(0.05, abs=0.003)
    # (the step edges are dropped by the neighbour count of Eq. 3, hence < 100 %)
    assert env.vegetation[tops].mean() > 0.85 and env.vegetation[~tops].mean() < 0.05
    # the soil alone (no plants): the envelope keeps the plane
    flat = preprocess_depth(((0.0 - 0.75) / (rays @ n)).astype(np.float32), CAMERA, rgb,
                            PreprocessConfig(use_usable_area=False))
    same = segment_vegetation(flat, config=SegmentationConfig(mode="depth", lower_envelope=True))
    assert same.ground.ok and np.nanmax(np.abs(same.height_m)) < 1e-3

def test_pixels_the_neighbour_count_removed_take_the_fusion_rule_on_unfiltered_depth():
    """A crop whose rim the neighbour count would drop, painted soil-brown on its rim so the
    colour rule alone calls it ground: where its unfiltered depth passes Eq. 5 it is
    vegetation again, unless its P(ground) is at or above fill_max_p_ground; a shape
    mismatch raises."""
    import cv2

    from cropsight.weeding.preprocess import prefilter_depth

    bed = make_bed(0)
    crop = bed.crop_mask.astype(np.uint8)
    ring = crop.astype(bool) & ~cv2.erode(crop, np.ones((5, 5), np.uint8)).astype(bool)
    rgb = bed.rgb.copy()
    rgb[ring] = (110, 120, 70)  # leaf edge blended with soil: P(ground) 0.65 by colour
    unfiltered = prefilter_depth(bed.depth, CAMERA, rgb)
    cloud = unfiltered.masked(~ring)  # as if the neighbour count had removed the rim
    fusion = SegmentationConfig(mode="fusion")
    raw = segment_vegetation(cloud, config=fusion, unfiltered=unfiltered)
    colour = segment_vegetation(cloud, config=fusion)  # P(ground) > 0.5: not vegetation
    strict = segment_vegetation(cloud, config=fusion.replace(fill_max_p_ground=0.6),
                                unfiltered=unfiltered)
    from cropsight.cloud import height_above_plane

    h = height_above_plane(unfiltered, raw.ground.normal, raw.ground.offset_m)
    high = ring & (h / (1 + raw.p_ground) > fusion.height_threshold_m)  # Eq. 5 on raw depth
    assert high.sum() > 100
    assert raw.vegetation[high].mean() > 0.95 and raw.vegetation[ring & ~high].mean() < 0.05
    assert colour.vegetation[ring].mean() < 0.05 and strict.vegetation[ring].mean() < 0.05
    assert _crop_iou(raw, bed) > _crop_iou(colour, bed)
    with pytest.raises(InputError, match="unfiltered cloud"):
        segment_vegetation(cloud, config=fusion, unfiltered=Cloud.from_depth(
            bed.depth[:-1], Intrinsics.from_fov(bed.depth.shape[1], bed.depth.shape[0] - 1,
                                                hfov_deg=70.0)))
