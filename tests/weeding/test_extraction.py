"""Tests of weeding.extraction: Eq. 7 by FFT against the closed form, plant splitting."""

from __future__ import annotations

import math

import numpy as np
import pytest
from beds import CAMERA, make_bed

from cropsight.errors import InputError
from cropsight.weeding.config import ExtractionConfig
from cropsight.weeding.extraction import (
    above_ground_map,
    extract_plants,
    mexican_hat_responses,
    regroup_at_crowns,
)
from cropsight.weeding.preprocess import preprocess_depth
from cropsight.weeding.segmentation import segment_vegetation


def _disc(radius_px: float, height: float, shape=(128, 128), centre=(64.0, 60.0)):
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return np.where(np.hypot(xx - centre[0], yy - centre[1]) <= radius_px, height, 0.0).astype(
        np.float32)


def test_disc_response_matches_closed_form():
    """Flat disc h, radius R: centre response / 2π = 2 U e^(−U) h, U = R² / 2s²; best s = R/√2."""
    R, h = 12.0, 0.05
    scales = np.array([4.0, 6.0, R / math.sqrt(2), 11.0, 14.0])
    resp = mexican_hat_responses(_disc(R, h), scales)[:, 60, 64]
    U = R * R / (2 * scales**2)
    np.testing.assert_allclose(resp, 2 * U * np.exp(-U) * h, rtol=0.03, atol=0.02 * h)
    assert int(np.argmax(resp)) == 2 and resp[2] == pytest.approx(2 * h / math.e, rel=0.03)


def test_no_wrap_around_at_the_border():
    m = _disc(10.0, 0.05, centre=(2.0, 64.0))
    resp = mexican_hat_responses(m, np.array([7.0]))[0]
    assert abs(resp[64, 125]) < 1e-6  # the opposite border sees nothing


def test_two_touching_plants_are_split_with_exact_stems():
    a = _disc(14.0, 0.08, shape=(100, 140), centre=(45.0, 50.0))
    b = _disc(14.0, 0.08, shape=(100, 140), centre=(71.0, 50.0))
    hmap = np.maximum(a, b)
    # Eq. 7 as normalised (no large-scale bias: with it, two equal flat canopies that
    # touch read as one, the price of finding a broccoli rosette as one plant)
    ext = extract_plants(hmap, hmap > 0, pixel_size_m=0.002,
                         config=ExtractionConfig(scale_bias_exponent=0.0))
    assert ext.count == 2 and ext.from_wavelet.all()
    assert extract_plants(hmap, hmap > 0, 0.002).count == 1
    stems = ext.stems_px[np.argsort(ext.stems_px[:, 0])]
    np.testing.assert_allclose(stems, [[45.0, 50.0], [71.0, 50.0]], atol=1.0)
    np.testing.assert_allclose(ext.radius_px * 0.002, 0.03, atol=0.01)
    assert set(np.unique(ext.labels)) == {0, 1, 2}


def test_bed_crops_and_weeds():
    bed = make_bed(0)
    seg = segment_vegetation(preprocess_depth(bed.depth, CAMERA, bed.rgb))
    pixel_m = seg.ground.camera_height_m / CAMERA.fx
    ext = extract_plants(above_ground_map(seg.height_m, seg.vegetation), seg.vegetation, pixel_m)
    wave = ext.stems_px[ext.from_wavelet]
    assert len(wave) >= len(bed.crop_stems_px)
    tall = ext.radius_px[ext.from_wavelet] * pixel_m > 0.05  # only the crops are that wide
    assert tall.sum() == len(bed.crop_stems_px)
    for gt in bed.crop_stems_px:
        err_mm = np.hypot(*(wave - gt).T).min() * pixel_m * 1e3
        assert err_mm < 3.0
    assert ext.count >= len(bed.crop_stems_px) + 4  # most weeds become plants of their own


def test_degenerate_and_bad_input():
    empty = np.zeros((50, 60), np.float32)
    ext = extract_plants(empty, empty > 0, 0.002)
    assert ext.count == 0 and not ext.labels.any()
    tiny = _disc(2.0, 0.05, shape=(50, 60), centre=(30.0, 25.0))
    assert extract_plants(tiny, tiny > 0, 0.002, ExtractionConfig(
        min_component_area_m2=1e-3)).count == 0
    with pytest.raises(InputError, match="pixel_size_m"):
        extract_plants(empty, empty > 0, 0.0)
    with pytest.raises(InputError, match="bool"):
        extract_plants(empty, empty, 0.002)
    with pytest.raises(InputError, match="positive"):
        mexican_hat_responses(empty, np.array([0.0]))
    h = np.full((4, 4), np.nan, np.float32)
    veg = np.zeros((4, 4), bool)
    veg[1, 1] = True
    assert above_ground_map(h, veg).max() == 0.0


def _star_plant(shape=(160, 160), centre=(80.0, 80.0), leaves=5, reach_px=40.0):
    """A rosette of ``leaves`` elliptic leaf blades (25 px long) joined at a small heart:
    each blade is its own blob in the height map (broccoli-like, thin petioles)."""
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    h = np.zeros(shape, np.float32)
    for k in range(leaves):
        a = 2 * math.pi * k / leaves
        cx, cy = centre[0] + 0.6 * reach_px * math.cos(a), centre[1] + 0.6 * reach_px * math.sin(a)
        along = (xx - cx) * math.cos(a) + (yy - cy) * math.sin(a)
        across = -(xx - cx) * math.sin(a) + (yy - cy) * math.cos(a)
        h[(along / 14.0) ** 2 + (across / 8.0) ** 2 <= 1] = 0.08
    h[np.hypot(xx - centre[0], yy - centre[1]) <= 10.0] = 0.1
    return h


def test_scale_bias_finds_a_rosette_as_one_plant_at_its_centre():
    h = _star_plant()
    plain = extract_plants(h, h > 0, 0.002, ExtractionConfig(scale_bias_exponent=0.0))
    biased = extract_plants(h, h > 0, 0.002, ExtractionConfig(scale_bias_exponent=1.0))
    assert plain.count > 1  # one peak per leaf blade
    assert biased.count == 1
    np.testing.assert_allclose(biased.stems_px[0], [80.0, 80.0], atol=1.5)



def _domes(centres_px, shape=(120, 240), radius_px=70.0, height_m=0.2):
    """Rosette-like domes (height ∝ 1 − (r/R)²) over the soil; 2 mm pixels."""
    yy, xx = np.mgrid[: shape[0], : shape[1]].astype(np.float64)
    h = np.zeros(shape)
    for cx, cy in centres_px:
        h = np.maximum(h, height_m * (1 - (np.hypot(xx - cx, yy - cy) / radius_px) ** 2))
    return h.astype(np.float32), h > 0


def test_touching_crowns_part_and_pieces_of_one_crown_join():
    """Two crowns 0.3 m apart in one piece become two plants parted midway; a third crown's
    canopy cut into two pieces (a gap at a petiole) becomes one plant; the weed stays."""
    hmap, veg = _domes([(70, 60), (220, 60), (420, 60)], shape=(120, 560), radius_px=90.0)
    labels = np.zeros(veg.shape, np.int32)
    labels[veg] = 1
    labels[veg & (np.arange(560) >= 330)] = 2  # the third plant ...
    labels[:, 418:423] = 0  # ... with a gap through its crown
    labels[veg & (np.arange(560) >= 420)] = 3
    labels[5:9, 540:545] = 4  # a small weed
    hmap[labels == 0] = 0
    out, source, n = regroup_at_crowns(labels, hmap, np.array([True, True, True, False]),
                                       0.002, 0.2)
    assert n == 3
    assert out[60, 70] != out[60, 220] and out[60, 400] == out[60, 440]
    assert len({out[60, 70], out[60, 220], out[60, 400]}) == 3
    np.testing.assert_array_equal(out > 0, labels > 0)  # no pixel gained or lost
    cut = np.flatnonzero(np.diff(out[60, 10:290]) != 0) + 10
    assert abs(int(cut[0]) - 145) <= 5  # within one cell of the crown grid (σ / 3 = 5 px)
    np.testing.assert_array_equal(np.unique(out[labels == 4]), [4])  # the weed, renumbered
    assert source[3] == 3 and set(source[:3]) <= {0, 1, 2}


def test_regroup_leaves_weeds_and_one_crown_alone():
    hmap, veg = _domes([(120, 60)])
    labels = veg.astype(np.int32)
    out, source, n = regroup_at_crowns(labels, hmap, np.array([True]), 0.002, 0.2)
    assert n == 1
    np.testing.assert_array_equal(out, labels)  # one crown stays one plant
    out2, source2, n2 = regroup_at_crowns(labels, hmap, np.array([False]), 0.002, 0.2)
    assert n2 == 0
    np.testing.assert_array_equal(out2, labels)  # a weed is not regrouped
    empty, s0, n0 = regroup_at_crowns(np.zeros((20, 20), np.int32),
                                      np.zeros((20, 20), np.float32), np.zeros(0, bool),
                                      0.002, 0.2)
    assert not empty.any() and s0.size == 0 and n0 == 0


def test_regroup_at_crowns_bad_input():
    hmap, veg = _domes([(120, 60)])
    labels = veg.astype(np.int32)
    with pytest.raises(InputError, match="must match"):
        regroup_at_crowns(labels[:10], hmap, np.array([True]), 0.002, 0.2)
    with pytest.raises(InputError, match="positive"):
        regroup_at_crowns(labels, hmap, np.array([True]), 0.0, 0.2)
    with pytest.raises(InputError, match="grouped"):
        regroup_at_crowns(labels * 2, hmap, np.array([True]), 0.002, 0.2)
