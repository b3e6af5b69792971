"""Local (ring) reference, watershed split, band-only outlier filter, image-space matching,
image ROI, the `cropsight growth` command, and the real lettuce series."""

from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest
from scenes import Pot, d435, render_bench
from typer.testing import CliRunner

from cropsight.cli import app
from cropsight.cloud import Cloud
from cropsight.cloud.outliers import statistical_outlier_mask
from cropsight.errors import InputError
from cropsight.greenhouse import (
    GreenhouseConfig,
    GreenhouseResult,
    PlantMeasurement,
    process,
    track_growth,
)
from cropsight.greenhouse.config import GrowthConfig, LettuceRaftsConfig, PotConfig
from cropsight.greenhouse.height import local_ground, local_references
from cropsight.greenhouse.pots import label_plants
from cropsight.greenhouse.series import find_series, parse_stamp_s

DAY_S = 86400.0


def test_local_references_read_each_raft():
    h = np.zeros((40, 80), np.float32)
    h[:, 40:] = 0.05  # the right raft floats 5 cm higher
    labels = np.zeros(h.shape, np.int32)
    labels[15:25, 10:20] = 1
    labels[15:25, 55:65] = 2
    h[labels > 0] = 0.2
    refs = local_references(h, labels, 2, labels == 0, 2.0, 6.0, 10)
    np.testing.assert_allclose(refs, [0.0, 0.05])
    assert np.isnan(local_references(h, labels, 2, labels == 0, 2.0, 6.0, 10**6)).all()


def test_local_ground_shaves_narrow_objects():
    h = np.zeros((30, 30), np.float32)
    h[10:15, 10:15] = 0.1
    h[0, 0] = np.nan
    g = local_ground(h, 9)
    assert np.nanmax(g) == 0.0 and g[0, 0] == 0.0  # the 10 cm block is gone, NaN filled
    assert np.isnan(local_ground(np.full((5, 5), np.nan, np.float32), 3)).all()
    with pytest.raises(InputError, match="window"):
        local_ground(h, 0)


def test_watershed_splits_two_touching_discs():
    v, u = np.mgrid[0:60, 0:100]
    plant = (np.hypot(u - 30, v - 30) < 18) | (np.hypot(u - 62, v - 30) < 18)
    fp = np.full(plant.shape, 1e-4)
    cfg = PotConfig(min_area_m2=0.0)
    _, n_merged = label_plants(plant, fp, cfg)
    labels, n_split = label_plants(plant, fp, cfg, split_px=(20.0, 8.0))
    assert n_merged == 1 and n_split == 2
    assert labels[30, 30] != labels[30, 62] and (labels[plant] > 0).all()


def test_band_only_outlier_filter_flags_the_flying_pixel():
    cam = d435(160, 120)
    depth = np.full(cam.shape, 0.8, np.float32)
    depth[60, 80] = 0.5  # a flying pixel
    cloud = Cloud.from_depth(depth, cam)
    band = np.zeros(cam.shape, bool)
    band[55:66, 75:86] = True
    keep = statistical_outlier_mask(cloud, where=band, statistics_stride_px=4)
    assert not keep[60, 80] and keep[band].sum() == band.sum() - 1
    assert keep[~band].all()  # outside the band nothing is judged
    with pytest.raises(InputError, match="where"):
        statistical_outlier_mask(cloud, where=band[:10])


def _p(i, u, v, h):
    return PlantMeasurement(i, 0.3 * i, 0.0, h, 0.001, h, 0.002, u, v, 0.01, 100, False,
                            np.nan, 0, u_px=u, v_px=v)


def test_image_matching_survives_a_shifted_ground_origin():
    # the fitted ground origin moves 10 cm per date (x_m), the camera does not (u, v)
    res = [GreenhouseResult(t_s=d * DAY_S, ok=True, plants=tuple(
        PlantMeasurement(k, 0.1 * d + 0.2 * k, 0.0, 0.05 + 0.003 * d, 0.001, 0.0, 0.002, 0.0,
                         0.0, 0.01, 100, False, np.nan, 0, u_px=100.0 * k + d, v_px=50.0)
        for k in range(1, 4))) for d in range(4)]
    ground = track_growth(res, GrowthConfig(register_shift=False))
    registered = track_growth(res, GrowthConfig())  # the 10 cm shift found per date
    image = track_growth(res, GrowthConfig(match_in="image"))
    assert len(image.tracks) == 3 and all(len(t.t_s) == 4 for t in image.tracks)
    assert all(t.rate_m_per_day == pytest.approx(0.003) for t in image.tracks)
    assert len(ground.tracks) > 3
    assert len(registered.tracks) == 3 and registered.shifts[-1][0] == pytest.approx(0.3)


def test_image_roi_keeps_plants_out_and_checks_its_bounds():
    r = render_bench([Pot(-0.15, 0.0, 0.12), Pot(0.15, 0.0, 0.12)], noise=False, seed=5)
    both = process(r.frame)
    left = process(r.frame, config=GreenhouseConfig(image_roi_ratio=(0.0, 0.0, 0.5, 1.0)))
    assert len(both.plants) == 2 and len(left.plants) == 1
    assert left.plants[0].top_u_px < r.frame.camera.width / 2
    with pytest.raises(InputError, match="image_roi_ratio"):
        process(r.frame, config=GreenhouseConfig(image_roi_ratio=(0.5, 0.0, 0.4, 1.0)))


def test_local_reference_on_a_bench():
    r = render_bench([Pot(0.0, 0.0, 0.15)], noise=False, seed=6, tilt_x_deg=3.0)
    cfg = GreenhouseConfig().replace(height={"reference": "local"})
    res = process(r.frame, config=cfg)
    assert res.ok and len(res.plants) == 1
    # the plant covers its pot, so the 1–5 cm ring around it is bare bench (level 0):
    # the height is then the plant's top above the bench, GT + the 9 cm pot
    assert res.plants[0].reference_m == pytest.approx(0.0, abs=0.001)
    assert res.plants[0].height_m == pytest.approx(r.truth_m[0] + 0.09, abs=0.002)


def test_stamp_parsing():
    assert parse_stamp_s("depthimg_2024-03-13_14_17_28.png") == pytest.approx(1710339448.0)
    assert parse_stamp_s("2024-03-14") - parse_stamp_s("2024-03-13") == DAY_S
    assert parse_stamp_s("frame_0001.png") is None


def _write_dates(root, heights_by_date):
    cam = d435(320, 240)
    truth = []
    for day, hs in enumerate(heights_by_date):
        r = render_bench([Pot(-0.12, 0.0, hs[0]), Pot(0.12, 0.0, hs[1])], seed=10 + day,
                         intrinsics=cam)
        folder = root / f"2024-05-{10 + day:02d}"
        folder.mkdir(parents=True)
        mm = np.nan_to_num(r.frame.depth * 1000.0, nan=0.0).round().astype(np.uint16)
        cv2.imwrite(str(folder / "depth.png"), mm)
        cv2.imwrite(str(folder / "image.png"), cv2.cvtColor(r.frame.color, cv2.COLOR_RGB2BGR))
        truth.append(r.truth_m)
    return cam, np.array(truth)


def test_growth_command_writes_csv_and_plot(tmp_path):
    cam, truth = _write_dates(tmp_path / "in", [(0.08, 0.10), (0.10, 0.11), (0.12, 0.12)])
    dirs = sorted(str(p) for p in (tmp_path / "in").iterdir())
    assert len(find_series(dirs)) == 3 and all(f.color_path for f in find_series(dirs))
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["growth", *dirs, "--out", str(out), "--fx", str(cam.fx)])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((out / "growth.csv").open()))
    pots = {r["pot_id"] for r in rows}
    assert len(pots) == 2 and len(rows) == 6
    rates = sorted({float(r["rate_m_per_day"]) for r in rows})
    gt = sorted(np.polyfit(np.arange(3.0), truth, 1)[0])  # GT rate per day of each pot
    np.testing.assert_allclose(rates, gt, atol=0.002)
    assert (out / "growth.png").is_file() and len(list((out / "overlays").iterdir())) == 3


def test_growth_command_errors(tmp_path):
    runner = CliRunner()
    r = runner.invoke(app, ["growth", str(tmp_path / "nope"), "--out", str(tmp_path)])
    assert r.exit_code == 2 and "not a folder" in " ".join(r.output.split())
    (tmp_path / "empty").mkdir()
    r = runner.invoke(app, ["growth", str(tmp_path / "empty"), "--out", str(tmp_path)])
    assert r.exit_code == 2 and "no depth PNG" in " ".join(r.output.split())


LETTUCE = LettuceRaftsConfig()  # the shipped preset for the PEESE-like lettuce rafts


def test_real_lettuce_grows(dataset):
    root = dataset("peese-lettuce-rgbd")
    from cropsight.camera import Intrinsics
    from cropsight.greenhouse.series import read_frame

    cam = Intrinsics(385.0, 385.0, 319.5, 239.5, 640, 480)  # assumed: not published
    items = find_series([root])
    assert len(items) == 5 and all(i.color_path is not None for i in items)
    results = [process(read_frame(i, cam), config=LETTUCE) for i in items]
    assert all(r.ok for r in results)
    med = [float(np.median(r.heights_m)) for r in results]
    assert med[-1] > med[0] + 0.015  # two weeks of growth
    # fragments merged, lobes kept whole: about the 40 lettuces per date (75 clusters before)
    assert all(len(r.plants) <= 52 for r in results)
    # stereo depth is correlated over a few pixels at 2 m: σ near one pixel's 16 mm
    assert all(2.0 < r.depth_correlation_px < 8.0 for r in results)
    sig = np.median([p.height_sigma_m for r in results for p in r.plants])
    assert 0.010 < sig < 0.025
    table = track_growth(results, LETTUCE.growth)
    long = [t for t in table.tracks if len(t.t_s) >= 4]
    assert len(long) >= 30
    rated = [t for t in long if np.isfinite(t.rate_m_per_day)]
    assert np.mean([t.rate_m_per_day > 0 for t in rated]) > 0.8
    stressed = [t for t in table.tracks if t.stressed]
    assert len(stressed) <= 3 and all(np.isfinite(t.rate_m_per_day) for t in stressed)


def _discs(shape, discs):
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    m = np.zeros(shape, bool)
    for cu, cv, r in discs:
        m |= np.hypot(u - cu, v - cv) < r
    return m


def test_fragments_join_their_plant_and_far_ones_stay():
    plant = _discs((100, 160), [(40, 50, 20), (64, 50, 3), (130, 50, 3), (100, 20, 15)])
    fp = np.full(plant.shape, 1e-4)
    cfg = PotConfig(min_area_m2=0.0, max_single_area_m2=1.0)
    _, n_plain = label_plants(plant, fp, cfg)
    merged, n = label_plants(plant, fp, cfg.replace(fragment_area_ratio=0.3), None, 0.0, 3.0)
    assert n_plain == 4 and n == 3
    assert merged[50, 64] == merged[50, 40]  # the 2-px-away fragment is the big plant's
    assert merged[50, 130] not in (0, merged[50, 40])  # 27 px away: stays itself


def test_split_by_plant_size_keeps_lobes_and_splits_neighbours():
    # a lobed plant (3 overlapping discs), two touching plants, isolated plants of the same size
    lobed = [(40, 40, 14), (64, 40, 14), (52, 61, 14)]
    pair = [(120, 45, 22), (162, 45, 22)]
    alone = [(40, 120, 22), (110, 120, 22), (180, 120, 22)]
    plant = _discs((160, 220), lobed + pair + alone)
    fp = np.full(plant.shape, 1e-4)
    cfg = PotConfig(min_area_m2=0.0, max_single_area_m2=0.2)
    lab_fixed, _ = label_plants(plant, fp, cfg, split_px=(8.0, 6.0))
    lab_rel, n_rel = label_plants(plant, fp, cfg.replace(split_plant_ratio=0.6),
                                  split_px=(8.0, 6.0))
    assert len({lab_fixed[40, 40], lab_fixed[40, 58], lab_fixed[55, 49]}) > 1  # over-split
    assert len({lab_rel[40, 40], lab_rel[40, 58], lab_rel[55, 49]}) == 1
    assert lab_rel[45, 120] != lab_rel[45, 162]
    assert n_rel == 6


def test_plants_cut_by_the_frame_edge_are_flagged():
    cam = d435(320, 240)
    top_depth_m = 0.8 - 0.09 - 0.12  # camera height − pot − plant
    half_u = top_depth_m * (cam.width / 2) / cam.fx  # half the field of view there, m
    r = render_bench([Pot(-0.1, 0.0, 0.12), Pot(0.1, 0.0, 0.12), Pot(half_u + 0.01, 0.0, 0.12)],
                     noise=False, seed=7, intrinsics=cam)
    res = process(r.frame)
    assert res.ok and len(res.plants) == 3
    flags = sorted((p.top_u_px, p.touches_border) for p in res.plants)
    assert [f for _, f in flags] == [False, False, True]  # only the right one is cut
    top = process(r.frame, config=GreenhouseConfig(image_roi_ratio=(0.0, 0.0, 0.4, 1.0)))
    assert [p.touches_border for p in top.plants] == [True]  # cut by the ROI's right edge
