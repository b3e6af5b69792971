"""Dense stereo: synthetic pairs with known disparity, Middlebury Cones targets, bad input."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from stereo_pairs import ramp_pair, shifted_pair

from cropsight.camera.frame import Frame
from cropsight.camera.intrinsics import Intrinsics
from cropsight.camera.stereo import StereoRig
from cropsight.depth import StereoConfig, left_padding_px, match_frame, match_stereo
from cropsight.errors import CalibrationError, ConfigError, InputError
from cropsight.eval.metrics import bad_pixel_rate, disparity_density

SHIFT_PX = 10
#: evaluation starts right of the band whose partners lie outside the right image
INTERIOR_FROM_PX = 20


@pytest.mark.parametrize("preset", ["fast", "quality"])
@pytest.mark.parametrize("channels", [1, 3])
def test_constant_shift_recovered(rng, preset, channels):
    left, right = shifted_pair(rng, shift_px=SHIFT_PX, channels=channels)
    res = match_stereo(left, right, preset)
    err = np.abs(res.disparity[:, INTERIOR_FROM_PX:] - SHIFT_PX)
    assert res.disparity.dtype == np.float32 and res.disparity.shape == left.shape[:2]
    assert np.isfinite(err).mean() >= 0.99
    assert np.nanpercentile(err, 99) <= 0.25


@pytest.mark.parametrize("preset", ["fast", "quality"])
@pytest.mark.parametrize("channels", [1, 3])
def test_plane_ramp_recovered(rng, preset, channels):
    left, right, truth = ramp_pair(rng, channels=channels)
    res = match_stereo(left, right, preset)
    diff = (res.disparity - truth)[:, INTERIOR_FROM_PX:]
    err = np.abs(diff)
    assert np.isfinite(err).mean() >= 0.99
    assert np.nanpercentile(err, 90) <= 0.25
    assert abs(np.nanmean(diff)) <= 0.05


def test_padding_matches_left_band(rng):
    whole = StereoConfig().replace(pad_left_fraction=1.0)
    left, right = shifted_pair(rng, shift_px=4)
    band = slice(8, whole.num_disparities)  # partners exist there (x ≥ shift)
    padded = match_stereo(left, right, whole)
    plain = match_stereo(left, right, whole.replace(pad_left_border=False))
    assert np.isnan(plain.disparity[:, band]).mean() > 0.9
    assert np.isfinite(padded.disparity[:, band]).mean() > 0.99
    assert np.nanmax(np.abs(padded.disparity[:, band] - 4)) <= 0.25


def test_partial_padding_leaves_only_the_far_band_unmatched(rng):
    """``fast`` pads 3/4 of the search range: the leftmost quarter stays NaN, the rest of
    the band is matched as with whole-band padding."""
    fast = StereoConfig.preset("fast")
    unpadded_px = fast.num_disparities - left_padding_px(fast)
    assert unpadded_px == fast.num_disparities // 4
    left, right = shifted_pair(rng, shift_px=4)
    res = match_stereo(left, right, fast)
    assert np.isnan(res.disparity[:, :unpadded_px]).all()
    band = slice(unpadded_px, fast.num_disparities)
    assert np.isfinite(res.disparity[:, band]).mean() > 0.99
    assert np.nanmax(np.abs(res.disparity[:, band] - 4)) <= 0.25


def test_left_padding_width():
    cfg = StereoConfig()
    assert left_padding_px(cfg.replace(pad_left_fraction=1.0)) == cfg.num_disparities
    assert left_padding_px(StereoConfig.preset("quality")) == cfg.num_disparities
    assert left_padding_px(cfg.replace(pad_left_border=False)) == 0
    assert left_padding_px(cfg.replace(pad_left_fraction=0.0)) == 0
    # the band a plain run leaves unmatched is min_disparity + num_disparities wide
    assert left_padding_px(cfg.replace(min_disparity_px=16, pad_left_fraction=0.5)) == 40
    with pytest.raises(ConfigError, match="pad_left_fraction"):
        StereoConfig.from_dict({"pad_left_fraction": 1.5})


def test_quality_masks_and_confidence(rng):
    left, right = shifted_pair(rng, shift_px=SHIFT_PX, channels=3)
    res = match_stereo(left, right, "quality")
    assert res.density == 1.0
    assert res.confidence is not None and res.confidence.shape == left.shape[:2]
    assert 0.0 <= res.confidence.min() and res.confidence.max() <= 1.0
    assert not np.any(res.matched & res.filled)
    assert np.array_equal(res.matched | res.filled, res.valid)
    # the left band (no partner in the right image) is interpolated, not matched
    assert res.filled[:, :SHIFT_PX].mean() > 0.5


@pytest.mark.parametrize("preset", ["fast", "quality"])
def test_uniform_image_mostly_invalid(preset):
    flat = np.full((60, 120), 128, np.uint8)
    res = match_stereo(flat, flat, preset)
    assert res.density <= 0.05


def test_fill_holes_gives_full_density(rng):
    left, right = shifted_pair(rng, shift_px=SHIFT_PX)
    left[30:50, 60:90] = 128  # a featureless patch, seen by both cameras
    right[30:50, 60 - SHIFT_PX:90 - SHIFT_PX] = 128
    plain = match_stereo(left, right, StereoConfig())
    res = match_stereo(left, right, StereoConfig().replace(fill_holes=True))
    assert np.isnan(plain.disparity[33:47, 64:86]).all()
    assert res.density == 1.0
    assert res.filled[33:47, 64:86].all()
    assert np.nanmax(np.abs(res.disparity[33:47, 64:86] - SHIFT_PX)) <= 0.25


def test_mismatched_sizes_rejected(rng):
    left, right = shifted_pair(rng)
    with pytest.raises(InputError, match="differ in size"):
        match_stereo(left, right[:, :-2])


def test_grey_colour_mix_rejected(rng):
    left, right = shifted_pair(rng, channels=3)
    with pytest.raises(InputError, match="both grey or both RGB"):
        match_stereo(left, cv2.cvtColor(right, cv2.COLOR_RGB2GRAY))


def test_float_images_rejected(rng):
    left, right = shifted_pair(rng)
    with pytest.raises(InputError, match="uint8"):
        match_stereo(left.astype(np.float32), right.astype(np.float32))


def test_non_rectified_rig_rejected(rng):
    left, right = shifted_pair(rng)
    cam = Intrinsics(150.0, 150.0, 99.5, 59.5, 200, 120)
    rig = StereoRig(cam, cam, np.eye(3), np.array([-0.1, 0.0, 0.0]))
    with pytest.raises(CalibrationError, match="rectify"):
        match_stereo(left, right, rig=rig)
    frame = Frame(0.0, rig, left=left, right=right)
    with pytest.raises(CalibrationError, match="rectify"):
        match_frame(frame)


def test_rectified_frame_matches(rng, ideal_rig):
    left, right = shifted_pair(rng, shift_px=SHIFT_PX)
    res = match_frame(Frame(0.0, ideal_rig, left=left, right=right), "fast")
    assert np.nanmedian(res.disparity[:, INTERIOR_FROM_PX:]) == pytest.approx(SHIFT_PX, abs=0.1)


def test_rig_size_must_fit(rng, ideal_rig):
    left, right = shifted_pair(rng, width=180)
    with pytest.raises(InputError, match="rectified for"):
        match_stereo(left, right, rig=ideal_rig)


def test_config_checks_and_presets():
    with pytest.raises(ConfigError, match="p2_per_pixel"):
        StereoConfig.from_dict({"p1_per_pixel": 40, "p2_per_pixel": 32})
    with pytest.raises(ConfigError, match="multiple of 16"):
        StereoConfig.from_dict({"num_disparities": 40})
    with pytest.raises(ConfigError, match="odd"):
        StereoConfig.from_dict({"block_size_px": 4})
    with pytest.raises(ConfigError, match="unknown stereo preset"):
        StereoConfig.preset("best")
    quality = StereoConfig.preset("quality")
    assert quality.wls_filter and quality.fill_holes and quality.use_color
    assert StereoConfig.from_yaml(quality.to_yaml()) == quality
    assert StereoConfig().sgbm_penalties(1) == (8 * 25, 32 * 25)


# --------------------------------------------------------------------------- Middlebury


def _load_cones(root):
    def rgb(name):
        bgr = cv2.imread(str(root / name), cv2.IMREAD_UNCHANGED)
        return cv2.cvtColor(np.clip(bgr, 0, 255).astype(np.uint8), cv2.COLOR_BGR2RGB)

    gt = cv2.imread(str(root / "Cones_LEFT_GT.tif"), cv2.IMREAD_UNCHANGED)
    occlusion = cv2.imread(str(root / "Occlusion_LEFT.png"), cv2.IMREAD_GRAYSCALE)
    params = json.loads((root / "Cones_stereo_param.json").read_text())
    return rgb("left_rgb.tif"), rgb("right_rgb.tif"), gt, occlusion == 255, params


@pytest.mark.shared_data
def test_cones_ground_truth_is_in_pixels(dataset):
    _, _, gt, _, params = _load_cones(dataset("middlebury-cones"))
    known = gt[gt > 0]
    # not a scaled 8-bit GT: the largest disparity fits the published search range
    assert gt.dtype == np.float32
    assert 40 < known.max() <= params["disp_param"]["dmax"]


@pytest.mark.shared_data
@pytest.mark.parametrize(("preset", "max_bad2", "min_density"), [
    ("quality", 0.030, 1.0),
    ("fast", 0.065, 0.95),
])
def test_cones_bad2_nonoccluded(dataset, preset, max_bad2, min_density):
    left, right, gt, nonocc, _ = _load_cones(dataset("middlebury-cones"))
    res = match_stereo(left, right, preset)
    bad2 = bad_pixel_rate(res.disparity, gt, 2.0, mask=nonocc, invalid_is_bad=True)
    density = disparity_density(res.disparity, mask=nonocc & (gt > 0))
    assert density >= min_density
    assert bad2 <= max_bad2
    # the documented unmatched far band (fast) or none (quality)
    unpadded_px = res.config.num_disparities - left_padding_px(res.config)
    assert np.isnan(res.disparity[:, :unpadded_px]).all()
