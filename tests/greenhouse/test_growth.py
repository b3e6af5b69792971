"""Growth tracking: identity by position, rates per day, stress flag, CSV and plot."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.greenhouse import (
    GreenhouseResult,
    PlantMeasurement,
    growth_plot,
    track_growth,
    write_growth_csv,
)
from cropsight.greenhouse.config import GrowthConfig
from cropsight.greenhouse.growth import register_shift

DAY_S = 86400.0


def _plant(i, x, y, h):
    return PlantMeasurement(i, x, y, h, 0.001, h, 0.002, 0.0, 0.0, 0.01, 100, False, np.nan, 0)


def _series(rng):
    xy = [(x, y) for x in (0.0, 0.2, 0.4) for y in (0.0, 0.2, 0.4)]
    rates = np.full(9, 0.004)
    rates[4] = 0.001  # the middle pot is thirsty
    out = []
    for day in range(5):
        order = rng.permutation(9)  # clusters come in any order; pots shift by ≤ 2 cm
        plants = [_plant(k + 1, xy[j][0] + rng.uniform(-0.02, 0.02),
                         xy[j][1] + rng.uniform(-0.02, 0.02), 0.05 + rates[j] * day)
                  for k, j in enumerate(order)]
        out.append(GreenhouseResult(t_s=day * DAY_S, ok=True, plants=tuple(plants)))
    return out, rates


def test_rates_identity_and_stress(tmp_path):
    results, rates = _series(np.random.default_rng(0))
    table = track_growth(results[::-1])  # any order in
    assert len(table.tracks) == 9
    for tr in table.tracks:
        assert len(tr.t_s) == 5
        grid = [(x, y) for x in (0, 0.2, 0.4) for y in (0, 0.2, 0.4)]
        j = int(np.argmin([np.hypot(tr.x_m - x, tr.y_m - y) for x, y in grid]))
        assert tr.rate_m_per_day == pytest.approx(rates[j], abs=1e-9)
        assert tr.stressed == (j == 4)
    path = write_growth_csv(table, tmp_path / "growth.csv")
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 45 and sum(int(r["stressed"]) for r in rows) == 5
    img = growth_plot(table, tmp_path / "growth.png")
    assert img.shape == (520, 900, 3) and (tmp_path / "growth.png").is_file()
    assert (img[..., 0] > 200).any() and (img[..., 1] < 60).any()  # a red (flagged) line


def test_failed_frames_are_skipped_and_far_pots_get_new_ids():
    a = GreenhouseResult(t_s=0.0, ok=True, plants=(_plant(1, 0.0, 0.0, 0.05),))
    bad = GreenhouseResult(t_s=DAY_S, ok=False, reason="no bench plane")
    b = GreenhouseResult(t_s=2 * DAY_S, ok=True, plants=(_plant(1, 0.5, 0.0, 0.06),))
    table = track_growth([a, bad, b])
    assert len(table.tracks) == 2 and all(np.isnan(t.rate_m_per_day) for t in table.tracks)


def test_no_results_raises():
    with pytest.raises(InputError, match="at least one"):
        track_growth([])


def _grid_day(day, shift=(0.0, 0.0), rate=0.004, **kw):
    xy = [(x, y) for x in (0.0, 0.2, 0.4) for y in (0.0, 0.2, 0.4)]
    return GreenhouseResult(t_s=day * DAY_S, ok=True, plants=tuple(
        dataclasses.replace(_plant(k + 1, x + shift[0], y + shift[1], 0.05 + rate * day), **kw)
        for k, (x, y) in enumerate(xy)))


def test_registration_follows_a_moved_bench():
    # the bench moved 8 cm between day 1 and day 2: more than the 6 cm gate
    days = [_grid_day(d, (0.08, 0.0) if d >= 2 else (0.0, 0.0)) for d in range(5)]
    plain = track_growth(days, GrowthConfig(register_shift=False))
    reg = track_growth(days)
    assert len(plain.tracks) > 9
    assert len(reg.tracks) == 9 and all(len(t.t_s) == 5 for t in reg.tracks)
    assert all(t.rate_m_per_day == pytest.approx(0.004) for t in reg.tracks)
    assert reg.shifts[-1] == pytest.approx((0.08, 0.0))
    assert register_shift(np.zeros((0, 2)), np.zeros((3, 2)), 0.06, 0.15) == (0.0, 0.0)


def test_a_fragment_is_not_matched_instead_of_its_plant():
    a = GreenhouseResult(t_s=0.0, ok=True, plants=(_plant(1, 0.0, 0.0, 0.05),))
    fragment = dataclasses.replace(_plant(1, 0.0, 0.0, 0.02), area_m2=0.002)
    plant = dataclasses.replace(_plant(2, 0.03, 0.0, 0.06), area_m2=0.012)
    b = GreenhouseResult(t_s=DAY_S, ok=True, plants=(fragment, plant))
    table = track_growth([a, b], GrowthConfig(register_shift=False))
    assert table.tracks[0].height_m == [0.05, 0.06]
    ungated = track_growth([a, b], GrowthConfig(register_shift=False, min_area_ratio=0.0))
    assert ungated.tracks[0].height_m == [0.05, 0.02]  # the nearer fragment wins without it


def test_cut_plants_are_reported_but_not_rated_or_flagged(tmp_path):
    days = []
    for d in range(5):
        res = _grid_day(d)
        plants = list(res.plants)
        # pot 5 (the middle) grows slowly and is cut by the border from day 1 on
        plants[4] = dataclasses.replace(plants[4], height_m=0.05 + 0.001 * d,
                                        touches_border=d >= 1)
        days.append(dataclasses.replace(res, plants=tuple(plants)))
    table = track_growth(days)
    cut = [t for t in table.tracks if t.truncated]
    assert len(table.tracks) == 9 and len(cut) == 1
    assert np.isnan(cut[0].rate_m_per_day) and not cut[0].stressed
    assert not any(t.stressed for t in table.tracks)
    rows = list(csv.DictReader(write_growth_csv(table, tmp_path / "g.csv").open()))
    assert sum(int(r["touches_border"]) for r in rows) == 4


def test_stress_needs_a_deficit_beyond_the_rate_sigma():
    results, _ = _series(np.random.default_rng(1))
    noisy = [dataclasses.replace(r, plants=tuple(
        dataclasses.replace(p, height_sigma_m=0.03) for p in r.plants)) for r in results]
    assert sum(t.stressed for t in track_growth(results).tracks) == 1
    assert sum(t.stressed for t in track_growth(noisy).tracks) == 0  # 3 cm σ: not significant
    assert sum(t.stressed for t in track_growth(noisy, GrowthConfig(stress_sigmas=0.0)).tracks
               ) == 1


def test_stress_needs_three_uncut_dates():
    results, _ = _series(np.random.default_rng(2))
    two = results[:2]
    assert sum(t.stressed for t in track_growth(two).tracks) == 0
    assert sum(t.stressed for t in track_growth(
        two, GrowthConfig(stress_min_dates_count=2)).tracks) == 1
