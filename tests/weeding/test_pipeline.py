"""Tests of the weeding pipeline end to end on synthetic beds, and its failure modes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from beds import CAMERA, make_bed

from cropsight.camera.frame import Frame
from cropsight.camera.intrinsics import Intrinsics
from cropsight.errors import InputError
from cropsight.weeding import WeedingConfig, WeedingPipeline, observation_records

# make_bed's domes are built per pixel (symmetric in the image, not in 3D), so their stem is
# the image centroid; physical canopies use the default footprint stems (test_stems.py)
CANOPY_ONLY = WeedingConfig(extract_leaves=False).replace(extraction={"stem_from": "centroid"})


@pytest.fixture(scope="module")
def pipeline():
    return WeedingPipeline(CANOPY_ONLY)


def _crop_plants(result, bed):
    """The plant nearest to each true stem (pixel distance)."""
    stems = np.array([[p.stem_u_px, p.stem_v_px] for p in result.plants])
    return [result.plants[int(np.argmin(np.hypot(*(stems - gt).T)))] for gt in bed.crop_stems_px]


def test_crops_have_stems_heights_and_radii(pipeline):
    bed = make_bed(0)
    res = pipeline.process(Frame(0.0, CAMERA, color=bed.rgb, depth=bed.depth))
    assert res.ok, res.reason
    assert res.segmentation_mode == "fusion"
    assert res.camera_height_m == pytest.approx(0.75, abs=0.003)
    pixel_mm = 0.75 / CAMERA.fx * 1e3
    for plant, gt in zip(_crop_plants(res, bed), bed.crop_stems_px, strict=True):
        err_mm = np.hypot(plant.stem_u_px - gt[0], plant.stem_v_px - gt[1]) * pixel_mm
        assert err_mm < 3.0
        assert plant.canopy_height_m == pytest.approx(0.1, abs=0.005)
        assert 0.065 < plant.canopy_radius_m < 0.085  # lobed radius 70 mm ± 15 %
        assert plant.from_wavelet and plant.is_crop is None
    # the two crops are 0.26 m apart along x in the ground frame
    a, b = _crop_plants(res, bed)
    assert abs(b.stem_x_mm - a.stem_x_mm) == pytest.approx(260.0, abs=6.0)
    d = res.to_dict()
    json.dumps(d)
    assert "vegetation" not in d and len(d["plants"]) == len(res.plants)
    rows = observation_records(res)
    assert {r["variable"] for r in rows} >= {"canopy_height", "stem_x", "leaf_count"}
    assert res.labels.shape == CAMERA.shape and res.labels.max() == len(res.plants)


def test_two_camera_frame_is_registered(pipeline):
    bed = make_bed(1)
    big = np.repeat(np.repeat(bed.rgb, 2, axis=0), 2, axis=1)
    colour_cam = Intrinsics(730.0, 730.0, 511.5, 423.5, 1024, 848)
    frame = Frame(0.0, colour_cam, color=big, depth=bed.depth, depth_camera=CAMERA,
                  T_color_depth=np.eye(4))
    res = pipeline.process(frame)
    assert res.ok and len(_crop_plants(res, bed)) == 2


def test_failure_modes(pipeline):
    bed = make_bed(2, crops=(), n_weeds=0)
    bare = pipeline.process(Frame(0.0, CAMERA, color=bed.rgb, depth=bed.depth))
    assert not bare.ok and "no plants" in bare.reason
    sat = pipeline.process(Frame(0.0, CAMERA, color=np.full_like(bed.rgb, 255), depth=bed.depth))
    assert not sat.ok and "saturated" in sat.reason
    nodepth = pipeline.process(Frame(0.0, CAMERA, color=bed.rgb))
    assert not nodepth.ok and "depth" in nodepth.reason
    nan = np.full(CAMERA.shape, np.nan, np.float32)
    empty = pipeline.process(Frame(0.0, CAMERA, color=bed.rgb, depth=nan))
    assert not empty.ok and "valid depth" in empty.reason
    with pytest.raises(InputError, match="Frame"):
        pipeline.process(bed.rgb)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="millimetres|float32"):
        pipeline.process(Frame(0.0, CAMERA, color=bed.rgb, depth=bed.depth * 1000))


def test_runner_overlay_and_default_crop_classifier():
    """The runner's weeding overlay is registered and draws; default_crop classifies."""
    from cropsight.pipeline.apps import get_app

    loaded = get_app("weeding")
    assert loaded.overlay is not None
    bed = make_bed(0)
    frame = Frame(0.0, CAMERA, color=bed.rgb, depth=bed.depth)
    cfg = WeedingConfig(default_crop="lettuce")
    res = WeedingPipeline(cfg).process(frame)
    assert all(p.is_crop is not None for p in res.plants)
    img = loaded.overlay(frame, res)
    assert img.shape == bed.rgb.shape and img.dtype == np.uint8
    assert not np.array_equal(img, bed.rgb)
    with pytest.raises(ValueError, match="default_crop"):
        WeedingConfig(default_crop="maize")


def test_crop_pieces_closer_than_the_spacing_are_one_plant():
    from cropsight.weeding.pipeline import merge_crop_pieces

    stems = np.array([[0.0, 0.0, 0], [0.08, 0.0, 0], [0.31, 0.0, 0], [0.05, 0.05, 0],
                      [np.nan, np.nan, np.nan], [0.25, 0.02, 0]])
    area = np.array([900, 400, 800, 50, 30, 200])
    crop = np.array([True, True, True, False, True, True])
    owner = merge_crop_pieces(stems, area, crop, 0.2)
    # 1 joins 0 (8 cm); 5 joins 2 (6 cm) not 0 (25 cm); the weed 3 and the stemless 4 stay
    np.testing.assert_array_equal(owner, [0, 0, 2, 3, 4, 2])
    # nothing closer than a tiny spacing, no crops, no pieces
    np.testing.assert_array_equal(merge_crop_pieces(stems, area, crop, 0.01), np.arange(6))
    np.testing.assert_array_equal(merge_crop_pieces(stems, area, np.zeros(6, bool), 0.2),
                                  np.arange(6))
    assert merge_crop_pieces(np.zeros((0, 3)), np.zeros(0), np.zeros(0, bool), 0.2).size == 0


def test_plants_cut_by_the_view_are_flagged(pipeline):
    # one crop in the middle, one whose canopy runs past the right image border
    half_width_m = 0.75 * (CAMERA.width / 2) / CAMERA.fx
    bed = make_bed(3, crops=((-0.05, 0.0), (half_width_m - 0.03, 0.0)), n_weeds=0)
    res = pipeline.process(Frame(0.0, CAMERA, color=bed.rgb, depth=bed.depth))
    assert res.ok, res.reason
    whole, cut = _crop_plants(res, bed)
    assert not whole.cut_by_view and cut.cut_by_view
    assert [p["cut_by_view"] for p in res.to_dict()["plants"]] == [
        p.cut_by_view for p in res.plants]
    # the flag is the plant's pixels on the view's edge band
    edge = pipeline._view_edge(res.labels.shape)
    assert {p.plant_id for p in res.plants if p.cut_by_view} == (
        set(np.unique(res.labels[edge]).tolist()) - {0})


def test_crops_touch_when_one_component_holds_two_plants_a_spacing_apart():
    from cropsight.weeding.pipeline import crops_touch

    # plants 1, 2 share component 1 (stems 0.3 m apart), plant 3 is alone in component 2
    labels = np.zeros((4, 9), np.int32)
    labels[:, 0:3], labels[:, 3:6], labels[:, 7:9] = 1, 2, 3
    comp = np.where(labels > 0, np.where(labels == 3, 2, 1), 0).astype(np.int32)
    stems = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.6, 0.0, 0.0]])
    crop = np.array([True, True, True])
    assert crops_touch(labels, comp, crop, stems, 0.2)
    # pieces of one crop (closer than the spacing), or a weed beside a crop: not touching
    assert not crops_touch(labels, comp, crop, stems, 0.35)
    assert not crops_touch(labels, comp, np.array([True, False, True]), stems, 0.2)
    stems_nan = stems.copy()
    stems_nan[1] = np.nan
    assert not crops_touch(labels, comp, crop, stems_nan, 0.2)
    # apart in two components, however far: not touching
    assert not crops_touch(labels, np.where(labels == 1, 3, comp), crop, stems, 0.2)
    assert not crops_touch(np.zeros((4, 9), np.int32), np.zeros((4, 9), np.int32),
                           np.zeros(0, bool), np.zeros((0, 3)), 0.2)
    with pytest.raises(InputError, match="match"):
        crops_touch(labels[:2], comp, crop, stems, 0.2)
    with pytest.raises(InputError, match="plant 3"):
        crops_touch(labels, comp, crop[:2], stems[:2], 0.2)
    with pytest.raises(InputError, match="stems"):
        crops_touch(labels, comp, crop, stems[:2], 0.2)
