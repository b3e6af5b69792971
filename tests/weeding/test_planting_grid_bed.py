"""The planting grid on a rendered late broccoli bed (23-27 days after transplanting)."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.eval.bench import weeding_detection_scores
from cropsight.synth.weeding import WeedingSceneConfig, render_weeding
from cropsight.weeding import WeedingConfig, WeedingPipeline, default_classifier


@pytest.fixture(scope="module")
def late_broccoli():
    # bench_weeding's evaluation bed 50018: the crop at the view's edge holds leaves of
    # its neighbour and of weeds, its stem about 47 mm off toward them
    seed = 50_018
    dat = float(np.random.default_rng(seed).uniform(23, 27))
    return render_weeding(WeedingSceneConfig(crop="broccoli", days_after_transplanting=dat,
                                             weather="sunny"), seed=seed)


def _errors(scene, config: WeedingConfig) -> np.ndarray:
    frame = scene.render.to_frame()
    r = WeedingPipeline(config, classifier=default_classifier("broccoli")).process(frame)
    assert r.ok, r.reason
    sc = weeding_detection_scores(r, scene.truth.plant_instances, scene.truth, frame.camera)
    return np.asarray(sc.stem_errors_mm)


def test_the_grid_pulls_a_stem_its_crown_moved_toward_a_neighbour(late_broccoli):
    base = WeedingConfig()
    assert base.planting.plant_spacing_m is None
    without = _errors(late_broccoli, base)
    # the bed's planting distance given, as a weeder's operator enters it
    spacing = late_broccoli.config.plant_spacing_m
    with_grid = _errors(late_broccoli, base.replace(
        planting=base.planting.replace(plant_spacing_m=spacing).model_dump()))
    assert without.size == with_grid.size >= 3
    assert without.max() > 40.0
    assert with_grid.max() < without.max() - 5.0
    # the crops the grid agrees with stay within a few mm of where they were
    assert np.sort(with_grid)[:-1].mean() < np.sort(without)[:-1].mean() + 2.0
