"""`cropsight bench` at a tiny size: every app's paper metrics, cached sets, markdown."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from cropsight.cli import app
from cropsight.errors import InputError
from cropsight.eval.bench import (
    BENCHES,
    bench_cache_dir,
    bench_set,
    cwfid_vegetation_iou,
    data_root,
    linear_fit_r2,
    markdown_table,
    peese_lettuce,
    run_bench,
)


@pytest.fixture(autouse=True, scope="module")
def cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CROPSIGHT_CACHE", str(tmp_path_factory.mktemp("cache")))
        yield


def test_bench_cli_rows_writes_markdown(tmp_path):
    out = tmp_path / "bench.md"
    res = CliRunner().invoke(app, ["bench", "rows", "--frames", "1", "--scale", "0.5",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text()
    assert "| rows | default | θ error mean (deg) |" in text and "| rows | hard |" in text
    assert "0.7 (002_)" in text
    assert any(bench_cache_dir().glob("rows-default-1f-*.pkl"))


def test_bench_sets_are_deterministic_and_cached():
    a = bench_set("greenhouse", "default", 1, 0.5)
    path = next(bench_cache_dir().glob("greenhouse-default-1f-*.pkl"))
    stamp = path.stat().st_mtime_ns
    b = bench_set("greenhouse", "default", 1, 0.5)
    assert path.stat().st_mtime_ns == stamp  # read back, not rendered again
    assert a is not b
    assert (a[0].frame.color == b[0].frame.color).all()
    hard = bench_set("greenhouse", "hard", 1, 0.5)
    assert len(hard[0].truth["pots"]) > len(a[0].truth["pots"])


def test_greenhouse_bench_metrics_are_finite():
    rows = run_bench(("greenhouse",), frames=1, settings=("default",), scale=0.5)
    assert {"pot height MAE (mm)", "pot height RMSE (mm)", "pot height R² (linear fit)",
            "pot height R² (1:1 line)"} <= {r.metric for r in rows}
    mae = next(r for r in rows if r.metric == "pot height MAE (mm)")
    assert math.isfinite(mae.ours) and 0 <= mae.ours < 100 and mae.n >= 3
    assert markdown_table(rows).count("\n") == 2 + len(rows)


def test_bad_bench_requests_raise():
    assert set(BENCHES) == {"harvest", "rows", "weeding", "greenhouse"}
    with pytest.raises(InputError, match="no bench for"):
        run_bench(("combine",))
    with pytest.raises(InputError, match="frames must be"):
        bench_set("rows", "default", 0)
    with pytest.raises(InputError, match="no bench set"):
        bench_set("rows", "rainy", 1)


def test_harvest_bench_scores_in_the_ground_frame():
    rows = {r.metric: r for r in run_bench(("harvest",), frames=1, settings=("default",),
                                           scale=0.5)}
    assert set(rows) == {"superpixel F1", "route angle error (deg)", "route offset error (cm)",
                         "crop height error (m)", "height MAE (mm)",
                         "height relative error (%)", "area share error (points)"}
    assert 0.5 < rows["superpixel F1"].ours <= 1.0
    # the rows are the scorer's ground-frame, per-cell errors at the frame's true pose
    from cropsight.eval.scoring import harvest_errors
    from cropsight.harvest import HarvestConfig, HarvestState, process

    item = bench_set("harvest", "default", 1, 0.5)[0]
    res = process(item.frame, HarvestState(HarvestConfig()), HarvestConfig())
    e = harvest_errors(res.to_dict(), item.truth, item.T_ground_camera, grid=res.grid,
                       states=res.states)
    assert rows["route angle error (deg)"].ours == pytest.approx(e["route_angle_error_deg"])
    assert rows["route offset error (cm)"].ours == pytest.approx(100 * e["route_offset_error_m"])
    assert rows["crop height error (m)"].ours == pytest.approx(e["cell_height_error_m"])
    assert rows["height MAE (mm)"].ours == pytest.approx(1000 * e["cell_height_error_m"])
    assert rows["route angle error (deg)"].ours < 10.0


def test_linear_fit_r2_is_the_squared_correlation():
    t = np.array([0.1, 0.2, 0.3, 0.4])
    assert linear_fit_r2(2 * t + 0.05, t) == pytest.approx(1.0)  # biased but linear
    e = np.array([0.12, 0.18, 0.33, 0.39])
    assert linear_fit_r2(e, t) == pytest.approx(np.corrcoef(e, t)[0, 1] ** 2)
    assert math.isnan(linear_fit_r2(t[:1], t[:1]))
    assert math.isnan(linear_fit_r2(np.ones(4), t))  # no spread
    with pytest.raises(InputError, match="differ in shape"):
        linear_fit_r2(t, t[:3])


def test_real_sets_are_skipped_when_absent(tmp_path, monkeypatch):
    monkeypatch.setenv("CROPSIGHT_DATA", str(tmp_path))
    assert data_root() == tmp_path
    rows = run_bench(("rows",), frames=1, settings=("default",), scale=0.5)
    assert "CRDA on CRBD" not in {r.metric for r in rows}


def test_cwfid_vegetation_iou(dataset):
    scores = cwfid_vegetation_iou(dataset("cwfid-train"), folds=3)
    ours, n = scores["pixel classifier (CV)"]
    otsu, n_otsu = scores["ExG + Otsu"]
    assert n >= 30 and n == n_otsu
    assert 0.6 < otsu <= 1.0 and ours > otsu + 0.08  # measured (5 folds): 0.965 vs 0.826


def test_peese_lettuce_runs_end_to_end(dataset):
    rows = {m: (v, n) for m, v, n in peese_lettuce(dataset("peese-lettuce-rgbd"))}
    count, frames = rows["PEESE plants per frame (fx 385 px assumed)"]
    assert frames == 5 and count >= 25
    first = rows["PEESE median plant height, first day (mm)"][0]
    last = rows["PEESE median plant height, last day (mm)"][0]
    assert 5 < first < last < 400  # two weeks of growth


def test_weeding_segmentation_success_is_eq10_on_the_crop():
    from cropsight.eval.bench import weeding_segmentation_success
    from cropsight.synth.weeding import WeedingClass

    labels = np.full((10, 10), WeedingClass.SOIL, np.uint8)
    labels[2:6, 2:6] = WeedingClass.CROP  # 16 crop pixels
    labels[7:9, 7:9] = WeedingClass.WEED
    veg = labels != WeedingClass.SOIL  # crop and weed found: weeds are not counted
    assert weeding_segmentation_success(veg, labels) == 1.0
    veg[2:6, 2] = False  # 12 of 16: IoU 0.75 is not above 0.75
    assert weeding_segmentation_success(veg, labels) == 0.0
    veg[2, 2] = True  # 13 / 16 = 0.81
    assert weeding_segmentation_success(veg, labels) == 1.0
    veg[0, :] = True  # 10 soil pixels more: 13 / 26
    assert weeding_segmentation_success(veg, labels) == 0.0
    assert weeding_segmentation_success(None, labels) == 0.0


def test_weeding_bench_rows(monkeypatch, tmp_path):
    monkeypatch.setenv("CROPSIGHT_DATA", str(tmp_path))  # no CWFID here
    rows = {r.metric: r for r in run_bench(("weeding",), frames=1, settings=("hard",),
                                           scale=0.5)}
    assert {"segmentation success (%)", "segmentation success, fusion (%)",
            "segmentation success, colour (%)", "segmentation success, depth (%)",
            "crop recall (%)", "FDR (%)", "stem MAE (mm)"} <= set(rows)
    assert rows["crop recall (%)"].n >= 1 and 0 <= rows["FDR (%)"].ours <= 100


def test_weeding_detection_scores_match_by_pixels():
    """Crop 1 found (stem 1 px = 10 mm off on a plane 1 m below a nadir camera, fx 100 px),
    crop 2 found but its stem is out of view (neither true nor false), a weed called crop
    and a second piece of crop 1 (both false), a crop called weed (ignored)."""
    from types import SimpleNamespace

    from cropsight.camera.intrinsics import Intrinsics
    from cropsight.eval.bench import weeding_detection_scores

    instances = np.array([[1, 1, 2, 2, 3, 3, 1, 1]])
    labels = np.array([[1, 1, 2, 2, 3, 3, 4, 5]])
    stems = {1: (51.0, 50.0), 2: (90.0, 90.0), 3: (10.0, 90.0), 4: (90.0, 10.0), 5: (50, 50)}
    plants = [SimpleNamespace(plant_id=k, is_crop=k != 5, stem_u_px=u, stem_v_px=v)
              for k, (u, v) in stems.items()]
    result = SimpleNamespace(plants=plants, labels=labels, ground_normal_camera=(0, 0, -1.0),
                             camera_height_m=1.0)
    truth = {"plant_heights_m": [0.1, 0.1], "stem_pixels": [[50.0, 50.0], [None, None]]}
    camera = Intrinsics(100.0, 100.0, 50.0, 50.0, 100, 100)
    s = weeding_detection_scores(result, instances, truth, camera)
    assert (s.crops_in_view, s.true_positives, s.false_positives, s.far) == (1, 1, 2, 0)
    assert s.stem_errors_mm == pytest.approx((10.0,)) and s.detections == (1, 2, 3, 4)
    assert s.nearest == (0,)
    nothing = weeding_detection_scores(SimpleNamespace(plants=[], labels=None), instances,
                                       truth, camera)
    assert (nothing.crops_in_view, nothing.true_positives, nothing.far) == (1, 0, 1)
