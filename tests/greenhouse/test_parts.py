"""Segmentation and height building blocks on inputs with exact answers."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.greenhouse import (
    HeightConfig,
    SegmentationConfig,
    hue_band_mask,
    learn_hue_band,
    quadratic_peak,
    robust_field,
)


def _image():
    img = np.zeros((20, 30, 3), np.uint8)
    img[:, :10] = (40, 160, 30)  # green, hue ≈ 0.31
    img[:, 10:20] = (150, 60, 40)  # brown, hue ≈ 0.03
    img[:, 20:] = (128, 128, 128)  # grey, no saturation
    return img


def test_hue_band_keeps_only_green():
    m = hue_band_mask(_image())
    assert m[:, :10].all() and not m[:, 10:].any()


def test_learnt_band_brackets_the_plant_hue():
    lo, hi = learn_hue_band(_image())
    assert lo < 0.31 < hi and hi - lo < 0.1


def test_learning_from_a_grey_image_raises():
    with pytest.raises(InputError, match="saturated"):
        learn_hue_band(np.full((10, 10, 3), 128, np.uint8))


def test_bad_band_raises():
    with pytest.raises(InputError, match="hue band"):
        hue_band_mask(_image(), SegmentationConfig(), band=(0.3, 0.3))
    with pytest.raises(InputError, match="hue band"):
        hue_band_mask(_image(), SegmentationConfig(), band=(-0.1, 0.3))


def test_wrapping_band_keeps_red_and_green():
    m = hue_band_mask(_image(), SegmentationConfig(), band=(0.9, 0.45))
    assert m[:, :20].all() and not m[:, 20:].any()  # grey has no saturation


def test_quadratic_peak_of_an_exact_paraboloid():
    v, u = np.mgrid[0:21, 0:21].astype(float)
    h = 0.2 - 1e-4 * ((u - 10.4) ** 2 + 2 * (v - 9.7) ** 2)
    labels = np.ones(h.shape, np.int32)
    peak, sigma, n = quadratic_peak(h.astype(np.float32), labels, 1, 10, 10, 2, 0.001)
    assert n == 25 and peak == pytest.approx(0.2, abs=1e-6) and 0 < sigma < 0.001


def test_robust_field_of_a_flat_top_and_empty_mask():
    h = np.full((9, 9), 0.1, np.float32)
    f = robust_field(h, np.ones((9, 9), bool), HeightConfig())
    assert np.nanmax(f.mean_m) == pytest.approx(0.1) and f.count[4, 4] == 25
    empty = robust_field(h, np.zeros((9, 9), bool), HeightConfig())
    assert np.isnan(empty.mean_m).all()


def test_correlation_length_and_effective_samples():
    from scipy.ndimage import gaussian_filter

    from cropsight.greenhouse.height import (
        correlation_area_px2,
        effective_sample_count,
        measure_correlation_px,
    )

    rng = np.random.default_rng(0)
    sigma = 0.01
    iid = (rng.normal(0.0, sigma, (240, 320))).astype(np.float32)
    bench = np.ones(iid.shape, bool)
    assert measure_correlation_px(iid, bench, sigma, 20.0) == 0.0
    ell = 3.0  # Gaussian-filtered white noise: ρ(r) = exp(−r²/4s²), so ℓ = √2·s
    raw = gaussian_filter(rng.normal(0.0, 1.0, (480, 640)), ell / np.sqrt(2.0))
    corr = (raw / raw.std() * sigma).astype(np.float32)
    assert measure_correlation_px(corr, np.ones(corr.shape, bool), sigma, 20.0) == (
        pytest.approx(ell, rel=0.1))
    assert np.isnan(measure_correlation_px(iid, np.zeros(iid.shape, bool), sigma, 20.0))
    assert correlation_area_px2(0.0) == 1.0
    assert effective_sample_count(25, 0.0) == 25.0
    assert effective_sample_count(1000, ell) == pytest.approx(1000 / (2 * np.pi * 9.0))
    assert effective_sample_count(25, 10.0) == 1.0  # window smaller than one correlation area
