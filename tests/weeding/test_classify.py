"""Tests of weeding.features and weeding.classify (eight classifiers, CV table, save/load)."""

from __future__ import annotations

import numpy as np
import pytest
from beds import CAMERA, make_bed

from cropsight.camera.frame import Frame
from cropsight.errors import ConfigError, InputError
from cropsight.weeding import WeedingConfig, WeedingPipeline
from cropsight.weeding.classify import (
    CLASSIFIER_NAMES,
    ClassifierConfig,
    CropClassifier,
    compare_classifiers,
    format_comparison,
    label_plants,
)
from cropsight.weeding.features import PLANT_FEATURES
from cropsight.weeding.overlay import draw_weeding_overlay


def _separable(n=80, seed=0):
    rng = np.random.default_rng(seed)
    y = rng.random(n) < 0.4
    X = rng.normal(0, 1, (n, 6))
    X[y, :2] += 5.0  # crops are taller and wider
    return X, y


def test_eight_classifiers_compare_on_separable_data():
    X, y = _separable()
    cfg = ClassifierConfig(cv_folds=3, pca_variance=0.99, forest_trees=30, boosting_rounds=20)
    rows = compare_classifiers(X, y, cfg)
    assert [r.model for r in rows] == list(CLASSIFIER_NAMES)
    for r in rows:
        assert r.cv_error_ratio < 0.1, r
        assert r.false_positive_ratio + r.false_negative_ratio == pytest.approx(r.cv_error_ratio)
    text = format_comparison(rows)
    assert "adaboost" in text and "CV err" in text


def test_classifier_round_trip_and_bad_input(tmp_path):
    X, y = _separable()
    clf = CropClassifier(ClassifierConfig(model="lr")).fit(X, y)
    again = CropClassifier.load(clf.save(tmp_path / "m.pkl"))
    np.testing.assert_allclose(again.predict_proba(X), clf.predict_proba(X))
    assert ((clf.predict_proba(X) > 0.5) == y).mean() > 0.95
    with pytest.raises(InputError, match="one class"):
        CropClassifier().fit(X, np.ones_like(y))
    with pytest.raises(InputError, match="bool"):
        CropClassifier().fit(X, y.astype(int))
    with pytest.raises(InputError, match="unknown classifier"):
        CropClassifier(ClassifierConfig.model_construct(model="tree")).fit(X, y)
    with pytest.raises(InputError, match="expected"):
        clf.predict_proba(X[:, :3])
    (tmp_path / "bad.pkl").write_bytes(b"junk")
    with pytest.raises(InputError, match="not a saved"):
        CropClassifier.load(tmp_path / "bad.pkl")


def test_label_plants_by_majority():
    plants = np.array([[1, 1, 2, 2], [1, 1, 2, 0]])
    truth = np.array([[1, 1, 3, 3], [1, 3, 1, 0]])
    assert label_plants(plants, truth, n_crop=2).tolist() == [True, False]


def test_pipeline_features_classifier_and_all_weeds(tmp_path):
    cfg = WeedingConfig(extract_leaves=True)
    beds = [make_bed(s) for s in range(3)]
    pipe = WeedingPipeline(cfg)
    xs, ys = [], []
    for bed in beds:
        res = pipe.process(Frame(0.0, CAMERA, color=bed.rgb, depth=bed.depth))
        assert res.features.matrix.shape == (len(res.plants), len(PLANT_FEATURES))
        crop_ids = np.zeros(bed.crop_mask.shape, np.int32)
        crop_ids[bed.crop_mask] = 1
        crop_ids[bed.weed_mask] = 2
        ys.append(label_plants(res.labels, crop_ids, 1))
        xs.append(res.features.matrix)
        assert max(p.leaf_count for p in res.plants) >= 1
    clf = CropClassifier(ClassifierConfig(model="lda")).fit(np.concatenate(xs),
                                                            np.concatenate(ys))
    with pytest.raises(ConfigError, match="extract_leaves"):
        WeedingPipeline(WeedingConfig(extract_leaves=False), classifier=clf)
    classified = WeedingPipeline(cfg, classifier=clf)
    bed = make_bed(7)
    res = classified.process(Frame(0.0, CAMERA, color=bed.rgb, depth=bed.depth))
    assert res.ok and res.crop_count == 2
    overlay = draw_weeding_overlay(bed.rgb, res)
    assert overlay.shape == bed.rgb.shape and (overlay != bed.rgb).any()
    weeds_only = make_bed(8, crops=(), n_weeds=10)
    res = classified.process(Frame(0.0, CAMERA, color=weeds_only.rgb, depth=weeds_only.depth))
    assert not res.ok and "all weeds" in res.reason and len(res.plants) > 0


def test_fast_boosting_matches_scikit_learn_and_other_models_use_it_as_is():
    rng = np.random.default_rng(5)
    X = rng.normal(size=(120, 8))
    y = X[:, 0] + 0.5 * X[:, 1] ** 2 > 0.3
    clf = CropClassifier(ClassifierConfig(boosting_rounds=20)).fit(X, y)
    crop_col = int(np.flatnonzero(clf.model.classes_ == True)[0])  # noqa: E712
    Xt = rng.normal(size=(50, 8)) * 2
    np.testing.assert_allclose(clf.predict_proba(Xt), clf.model.predict_proba(Xt)[:, crop_col],
                               atol=1e-12)
    assert clf._boosting_tables() is not None
    lr = CropClassifier(ClassifierConfig(model="lr")).fit(X, y)
    assert lr._boosting_tables() is None
    np.testing.assert_allclose(lr.predict_proba(Xt), lr.model.predict_proba(Xt)[:, 1])


def _frame_features(rng, n_plants=12):
    """PlantFeatures of one made-up frame: crop plants have leaves with feature 0 ≈ 1 and
    some false 'leaves' (feature 0 ≈ −1, random rest); weeds have leaves with feature 0 ≈ 0."""
    from cropsight.weeding.features import CANOPY_FEATURES, LEAF_FEATURES, PlantFeatures

    crop = rng.random(n_plants) < 0.5
    leaves, leaf_plant, leaf_y = [], [], []
    for p in range(n_plants):
        for _ in range(4):
            is_false = crop[p] and rng.random() < 0.4
            f = rng.normal(size=len(LEAF_FEATURES))
            f[0] = (-1.0 if is_false else (1.0 if crop[p] else 0.0)) + 0.1 * f[0]
            if is_false:
                f[1:] += 3.0  # false leaves would drag the leaf statistics away
            leaves.append(f)
            leaf_plant.append(p)
            leaf_y.append(bool(crop[p] and not is_false))
    canopy = rng.normal(size=(n_plants, len(CANOPY_FEATURES)))
    empty = np.zeros((4, 4), bool)
    feats = PlantFeatures(canopy, np.array(leaves), np.array(leaf_plant), np.zeros((0, 0)),
                          np.zeros((n_plants, 2)), np.zeros(n_plants, bool),
                          np.full(n_plants, 4), np.zeros((4, 4), np.int32), empty)
    return feats, crop, np.array(leaf_y)


def test_two_layer_classifier_round_trip(tmp_path):
    rng = np.random.default_rng(2)
    sets = [_frame_features(rng) for _ in range(12)]
    clf = CropClassifier(ClassifierConfig(model="lr")).fit_two_layer(
        [s[0] for s in sets], [s[1] for s in sets], [s[2] for s in sets])
    assert clf.leaf_model is not None and clf.with_leaves
    test = [_frame_features(rng) for _ in range(4)]
    acc = np.mean(np.concatenate([(clf.predict_proba(f) > 0.5) == y for f, y, _ in test]))
    assert acc > 0.9
    keep = clf._leaf_keep(test[0][0])
    assert np.mean(keep == test[0][2]) > 0.9  # the first layer drops the false leaves
    with pytest.raises(InputError, match="needs PlantFeatures"):
        clf.predict_proba(np.zeros((2, len(PLANT_FEATURES))))
    back = CropClassifier.load(clf.save(tmp_path / "two.pkl"))
    np.testing.assert_allclose(back.predict_proba(test[1][0]), clf.predict_proba(test[1][0]))
    with pytest.raises(InputError, match="matching lists"):
        CropClassifier().fit_two_layer([], [], [])
    # every leaf on a crop (weed leaves too small to extract): the leaf layer cannot learn
    with pytest.raises(InputError, match=r"all \d+ extracted leaves lie on crops.*--layers 1"):
        CropClassifier(ClassifierConfig(model="lr")).fit_two_layer(
            [s[0] for s in sets], [s[1] for s in sets], [np.ones_like(s[2]) for s in sets])


def test_fast_boosting_after_an_early_stop(caplog):
    """Perfectly separable data: AdaBoost stops after one tree (fewer trees than weights),
    says so, and P(crop) takes two values; the Platt-scaled SVM's P(crop) is graded."""
    import logging

    X = np.array([[0.0], [0.1], [0.2], [1.0], [1.1], [1.2]] * 5)
    y = X[:, 0] > 0.5
    with caplog.at_level(logging.WARNING, logger="cropsight.weeding"):
        clf = CropClassifier(ClassifierConfig(boosting_rounds=20)).fit(X, y)
    assert "stopped after 1 of 20 rounds" in caplog.text and "at most 2 values" in caplog.text
    boost = clf.model[-1]
    assert len(boost.estimators_) < len(boost.estimator_weights_)
    np.testing.assert_allclose(clf.predict_proba(X), clf.model.predict_proba(X)[:, 1],
                               atol=1e-12)
    assert len(np.unique(clf.predict_proba(X))) == 2
    svm = CropClassifier(ClassifierConfig(model="svm", cv_folds=3)).fit(X, y)
    p = svm.predict_proba(X[:6])
    assert len(np.unique(np.round(p, 6))) == 6 and np.all((p > 0.5) == y[:6])
