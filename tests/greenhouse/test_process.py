"""The greenhouse pipeline on rendered benches: accuracy, levelling, modes, bad input."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scenes import Pot, d435, render_bench

from cropsight.camera import Frame, Intrinsics
from cropsight.errors import InputError
from cropsight.eval.metrics import mae, r2, rmse
from cropsight.greenhouse import (
    GreenhouseConfig,
    GreenhouseState,
    observation_records,
    process,
)


def match(result, render):
    """Estimated heights ordered like the GT pots (nearest cluster to each pot's top pixel)."""
    T_cg = np.linalg.inv(render.T_ground_camera)
    cam = render.frame.camera
    est = []
    for pot in render.pots:
        p = T_cg @ np.array([pot.x_m, pot.y_m, 0.09, 1.0])
        uv = cam.project(p[None, :3])[0]
        best = min(result.plants, key=lambda q: np.hypot(q.top_u_px - uv[0], q.top_v_px - uv[1]))
        est.append(best)
    return est


def test_tilted_bench_meets_accuracy_targets(tilted_bench):
    res = process(tilted_bench.frame)
    assert res.ok, res.reason
    assert len(res.plants) == 6
    assert res.bench_tilt_deg == pytest.approx(5.0, abs=0.3)
    assert res.camera_height_m == pytest.approx(0.8, abs=0.003)
    est = np.array([p.height_m for p in match(res, tilted_bench)])
    truth = tilted_bench.truth_m
    assert mae(est, truth) <= 0.002
    assert rmse(est, truth) <= 0.003
    assert r2(est, truth) >= 0.99
    for p in res.plants:  # σ from D435 noise c·z² at ~0.5–0.7 m: about a millimetre
        assert 0.0 < p.height_sigma_m < 0.003 and p.raw_height_sigma_m >= p.height_sigma_m


def test_levelling_matters(tilted_bench):
    on = process(tilted_bench.frame)
    off = process(
        tilted_bench.frame, config=GreenhouseConfig().replace(height={"levelling": False})
    )
    assert off.ok and not off.levelled
    truth = tilted_bench.truth_m
    err_on = mae([p.height_m for p in match(on, tilted_bench)], truth)
    err_off = mae([p.height_m for p in match(off, tilted_bench)], truth)
    assert err_off > 5 * err_on and err_off > 0.005  # 5° tilt over ±0.2 m: ±17 mm


def test_depth_only_mode_agrees(tilted_bench):
    f = tilted_bench.frame
    depth_only = Frame(t_s=0.0, camera=f.camera, depth=f.depth)
    res = process(depth_only)
    assert res.ok and res.segmentation == "depth_only"
    est = np.array([p.height_m for p in match(res, tilted_bench)])
    assert mae(est, tilted_bench.truth_m) <= 0.003


def test_saved_calibration_is_reused(tilted_bench):
    first = process(tilted_bench.frame)
    state = GreenhouseState(T_ground_camera=first.T_ground_camera)
    again = process(tilted_bench.frame, state)
    assert again.up == "calibration"
    np.testing.assert_allclose(again.heights_m, first.heights_m, atol=1e-6)


def test_group_height_of_a_grown_together_canopy(canopy_bench):
    res = process(canopy_bench.frame)
    assert res.ok
    big = res.plants[0]
    assert big.is_group and big.group_cells_count >= 4
    # 004_ §1.2: mean of the highest points of sampled regions ≈ mean of the pots' tops
    assert res.group_height_m == pytest.approx(canopy_bench.truth_m.mean(), abs=0.01)
    assert big.height_m == pytest.approx(canopy_bench.truth_m.max(), abs=0.003)


def test_rim_and_bench_references(tilted_bench):
    rim = process(
        tilted_bench.frame, config=GreenhouseConfig().replace(height={"reference": "rim"})
    )
    assert rim.ok and rim.reference_height_m == pytest.approx(0.09, abs=0.003)
    # from the bench the band must reach 9 cm higher to hold the 25 cm plant over its pot
    cfg = GreenhouseConfig().replace(
        height={"reference": "bench"}, segmentation={"min_height_m": 0.095, "max_height_m": 0.39}
    )
    bench = process(tilted_bench.frame, config=cfg)
    pot = process(tilted_bench.frame)
    np.testing.assert_allclose(np.sort(bench.heights_m) - 0.09, np.sort(pot.heights_m), atol=1e-6)


def test_result_is_json_safe_and_has_observations(tilted_bench):
    res = process(tilted_bench.frame)
    d = res.to_dict()
    json.dumps(d, allow_nan=False)
    assert "plant_mask" not in d and len(d["plants"]) == 6
    recs = observation_records(res)
    keys = {"sample", "variable", "trait", "method", "scale", "datatype", "value", "label"}
    assert all(set(r) == keys for r in recs)
    heights = [r for r in recs if r["variable"] == "plant_height"]
    assert len(heights) == 6 and all(r["scale"] == "m" for r in heights)


# --- degenerate and bad input ------------------------------------------------------------
def test_all_nan_depth_is_not_ok(camera):
    f = Frame(t_s=0.0, camera=camera, depth=np.full(camera.shape, np.nan, np.float32))
    res = process(f)
    assert not res.ok and "valid depth" in res.reason


def test_no_bench_is_not_ok(camera):
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.3, 1.0, camera.shape).astype(np.float32)  # a point soup
    res = process(
        Frame(t_s=0.0, camera=camera, depth=depth),
        config=GreenhouseConfig().replace(remove_outliers=False),
    )
    assert not res.ok and "bench" in res.reason


def test_no_green_is_not_ok(tilted_bench):
    f = tilted_bench.frame
    grey = np.repeat(f.color.mean(axis=2, keepdims=True), 3, axis=2).astype(np.uint8)
    res = process(dataclasses.replace(f, color=grey))
    assert not res.ok and "hue band" in res.reason


def test_empty_bench_is_not_ok():
    r = render_bench([], seed=3)
    res = process(r.frame)
    assert not res.ok and "no plant" in res.reason


def test_millimetre_depth_raises(tilted_bench):
    f = tilted_bench.frame
    with pytest.raises(InputError, match="millimetres"):
        process(Frame(t_s=0.0, camera=f.camera, depth=f.depth * 1000.0))


def test_wrong_intrinsics_size_raises(tilted_bench):
    f = tilted_bench.frame
    wrong = Intrinsics(385.0, 385.0, 319.5, 239.5, 640, 480)
    with pytest.raises(InputError, match="640x480"):
        process(Frame(t_s=0.0, camera=wrong, depth=f.depth))


def test_colour_mode_without_colour_raises(tilted_bench):
    f = tilted_bench.frame
    cfg = GreenhouseConfig().replace(segmentation={"mode": "colour"})
    with pytest.raises(InputError, match="colour"):
        process(Frame(t_s=0.0, camera=f.camera, depth=f.depth), config=cfg)


def test_single_pot_position_is_on_the_bench():
    r = render_bench([Pot(0.1, -0.05, 0.15)], noise=False, seed=4, intrinsics=d435(640, 480))
    res = process(r.frame)
    assert res.ok and len(res.plants) == 1
    assert res.plants[0].height_m == pytest.approx(r.truth_m[0], abs=0.001)
    assert res.plants[0].raw_height_m == pytest.approx(r.truth_m[0], abs=0.001)


def test_sigma_counts_correlated_depth_noise(tilted_bench):
    from scenes import grid_pots, render_bench

    assert process(tilted_bench.frame).depth_correlation_px == 0.0  # independent pixels
    r = render_bench(grid_pots(2, 1, 0.2, np.array([0.1, 0.15])), seed=3,
                     noise_correlation_px=3.0)
    measured = process(r.frame)
    assert measured.depth_correlation_px == pytest.approx(3.0, rel=0.2)
    independent = process(r.frame, config=GreenhouseConfig().replace(
        height={"depth_correlation_px": 0.0}))
    fixed = process(r.frame, config=GreenhouseConfig().replace(
        height={"depth_correlation_px": 3.0}))
    s_meas = sorted(p.height_sigma_m for p in measured.plants)
    s_ind = sorted(p.height_sigma_m for p in independent.plants)
    s_fix = sorted(p.height_sigma_m for p in fixed.plants)
    assert all(a > 1.5 * b for a, b in zip(s_meas, s_ind, strict=True))
    np.testing.assert_allclose(s_meas, s_fix, rtol=0.15)
    # a window inside one correlation area is worth one pixel: σ at most the raw σ
    assert all(p.height_sigma_m <= p.raw_height_sigma_m * 1.05 for p in measured.plants)
