"""Default model: the shipped file loads; a version mismatch retrains (cached) with a message."""

from __future__ import annotations

import importlib
import json
import logging
import shutil

import numpy as np

from cropsight.harvest.config import MASK_IGNORE
from cropsight.synth.harvest import HarvestClass

# the package re-exports the function default_model, which shadows the module attribute
dm = importlib.import_module("cropsight.harvest.default_model")


def test_shipped_model_matches_and_loads(monkeypatch, tmp_path):
    monkeypatch.setenv("CROPSIGHT_CACHE", str(tmp_path))
    meta = json.loads(dm.shipped_model_path().with_suffix(".joblib.json").read_text())
    assert meta["synthetic"] and meta["train_first_seed"] >= 910_000
    assert meta["versions"]["scikit-learn"]
    model = dm.default_model()
    assert model.classes == (0, 1) and model.report is not None
    assert model.segmentation.frame_relative_features  # the shipped model is 23-D
    assert dm.shipped_model_path().stat().st_size <= 200_000  # the package stays small


def test_version_mismatch_retrains_and_caches(monkeypatch, tmp_path, caplog):
    monkeypatch.setenv("CROPSIGHT_CACHE", str(tmp_path / "cache"))
    fake = tmp_path / "ship" / "harvest-default.joblib"
    fake.parent.mkdir()
    shutil.copy(dm.shipped_model_path(), fake)
    meta = json.loads(dm.shipped_model_path().with_suffix(".joblib.json").read_text())
    meta["versions"]["scikit-learn"] = "0.0.1"
    fake.with_suffix(".joblib.json").write_text(json.dumps(meta))
    monkeypatch.setattr(dm, "shipped_model_path", lambda: fake)
    with caplog.at_level(logging.WARNING, logger="cropsight.harvest"):
        model = dm.default_model(retrain_scenes=2)
    assert "retraining" in caplog.text and "0.0.1" in caplog.text
    assert model.metadata["train_scenes_count"] == 2
    assert all(c.max_depth_count <= dm.DEFAULT_MAX_DEPTH for c in model.report.candidates)
    assert dm.cached_model_path().is_file()
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="cropsight.harvest"):
        again = dm.default_model(retrain_scenes=2)
    assert "retraining" not in caplog.text and again.metadata["train_scenes_count"] == 2


def test_scene_mask_and_random_configs():
    labels = np.array([[0, 1, 2, 3, 4, 5]], np.uint8)
    np.testing.assert_array_equal(dm.scene_mask(labels)[0], [MASK_IGNORE, 0, 1, 1, 1, MASK_IGNORE])
    assert dm.scene_mask(labels, lodged_class=True)[0, HarvestClass.LODGED] == 2
    a = dm.random_scene_config(np.random.default_rng(3))
    b = dm.random_scene_config(np.random.default_rng(3))
    assert a == b and a.width_px == dm.TRAIN_WIDTH_PX
