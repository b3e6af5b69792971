"""The shipped default crop/weed classifiers and the shared load-or-retrain mechanism."""

from __future__ import annotations

import json
import logging
import shutil

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.vision import model_store
from cropsight.weeding import default_model as dm
from cropsight.weeding.classify import CropClassifier
from cropsight.weeding.config import ClassifierConfig
from cropsight.weeding.features import PLANT_FEATURES

MAX_SHIPPED_BYTES = 1_000_000


@pytest.mark.parametrize("crop", dm.DEFAULT_CROPS)
def test_shipped_classifier_records_versions_and_loads_without_retraining(crop, monkeypatch):
    path = dm.shipped_classifier_path(crop)
    assert path.is_file() and path.stat().st_size < MAX_SHIPPED_BYTES
    meta = json.loads(path.with_name(path.name + ".json").read_text())
    assert set(meta["versions"]) >= {"scikit-learn", "numpy", "cropsight"}
    assert meta["synthetic"] and not meta["with_leaves"]

    def no_training(*_a, **_k):
        raise AssertionError("the shipped model should load")

    monkeypatch.setattr(dm, "train_default_classifier", no_training)
    clf = dm.default_classifier(crop)
    assert clf.n_features == len(PLANT_FEATURES) and not clf.with_leaves
    p = clf.predict_proba(np.zeros((3, len(PLANT_FEATURES))))
    assert p.shape == (3,) and np.all((p >= 0) & (p <= 1))
    # a graded P(crop) (AdaBoost on the separable synthetic set stopped after one tree: 2
    # values): ten plants drawn round the training set's mean, by its spread, get ten values
    scaler = clf.model[0]
    rows = scaler.mean_ + scaler.scale_ * np.random.default_rng(0).normal(
        size=(10, len(PLANT_FEATURES)))
    assert clf.config.model == dm.DEFAULT_MODEL
    assert len(np.unique(np.round(clf.predict_proba(rows), 6))) == 10


def _tiny_classifier(*_a, **_k) -> CropClassifier:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, len(PLANT_FEATURES)))
    y = X[:, 0] > 0
    return CropClassifier(ClassifierConfig(model="lr")).fit(X, y, with_leaves=False,
                                                            trained_on="tiny test set")


def test_version_mismatch_retrains_once_and_caches(tmp_path, monkeypatch, caplog):
    shipped = tmp_path / "data" / "weeding-lettuce-default.pkl"
    shipped.parent.mkdir()
    src = dm.shipped_classifier_path("lettuce")
    shutil.copy(src, shipped)
    meta = json.loads(src.with_name(src.name + ".json").read_text())
    meta["versions"]["scikit-learn"] = "0.0.1"  # made with another scikit-learn
    shipped.with_name(shipped.name + ".json").write_text(json.dumps(meta))
    monkeypatch.setattr(dm, "shipped_classifier_path", lambda crop="lettuce": shipped)
    monkeypatch.setenv("CROPSIGHT_CACHE", str(tmp_path / "cache"))
    calls = []
    monkeypatch.setattr(dm, "train_default_classifier",
                        lambda *a, **k: calls.append(1) or _tiny_classifier())
    with caplog.at_level(logging.WARNING, logger="cropsight.weeding"):
        first = dm.default_classifier("lettuce")
    assert calls == [1] and first.trained_on == "tiny test set"
    assert "scikit-learn 0.0.1" in caplog.text and "retraining" in caplog.text
    cached = dm.cached_classifier_path("lettuce")
    assert cached.is_file() and str(tmp_path / "cache") in str(cached)
    second = dm.default_classifier("lettuce")  # from the cache now, no retraining
    assert calls == [1] and second.trained_on == "tiny test set"


def test_unwritable_cache_still_returns_a_model(tmp_path, monkeypatch, caplog):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with caplog.at_level(logging.WARNING):
        model = model_store.load_or_retrain(
            "test model", [tmp_path / "absent.pkl"], load=lambda p: "loaded",
            retrain=lambda: "retrained", save=lambda m, p: p.write_text(m),
            cache_path=blocker / "sub" / "m.pkl")
    assert model == "retrained" and "could not cache" in caplog.text


def test_versions_match_reports_what_differs():
    now = model_store.library_versions()
    assert model_store.versions_match(now) == (True, "")
    same, why = model_store.versions_match({**now, "scikit-learn": "0.1"})
    assert not same and "scikit-learn 0.1" in why


def test_unknown_crop_is_an_input_error():
    with pytest.raises(InputError, match="no default weeding classifier"):
        dm.default_classifier("maize")
