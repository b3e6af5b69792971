"""Boosted-tree CV report, model files, version checks, superpixel training labels."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from harvest_images import edge_image

from cropsight.errors import ConfigError, InputError
from cropsight.harvest.config import SegmentationConfig
from cropsight.harvest.model import load_model, save_model
from cropsight.harvest.segmentation import segment, superpixel_majority_labels, training_samples
from cropsight.vision.boosting import cross_validate_boosted_trees, train_boosted_trees


def _blobs(seed=0, n=200):
    rng = np.random.default_rng(seed)
    y = (rng.random(n) > 0.4).astype(np.int64)
    x = rng.normal(0, 1, (n, 4)) + y[:, None] * 1.5
    return x, y


def test_cv_report_is_consistent():
    x, y = _blobs()
    model, rep = train_boosted_trees(x, y, candidates=[(15, 15), (20, 2)], folds=10, seed=1,
                                     class_names={0: "harvested", 1: "unharvested"})
    assert rep.folds_count == 10 and rep.samples_count == 200 and len(rep.candidates) == 2
    assert rep.selected.f1_macro_ratio == max(c.f1_macro_ratio for c in rep.candidates)
    (tn, fp), (fn, tp) = rep.confusion
    pos = rep.positive
    assert pos.name == "unharvested" and pos.support_count == tp + fn == int(y.sum())
    assert pos.precision_ratio == pytest.approx(tp / (tp + fp))
    assert pos.recall_ratio == pytest.approx(tp / (tp + fn))
    assert pos.f1_ratio > 0.8  # separable blobs
    assert "TP" in rep.format() and "<- selected" in rep.format()
    again = cross_validate_boosted_trees(x, y, candidates=[(15, 15), (20, 2)], folds=10, seed=1)
    assert again.confusion == rep.confusion  # seeded
    assert model.predict(x).shape == (200,)


def test_cv_bad_inputs():
    x, y = _blobs()
    with pytest.raises(InputError, match="two classes"):
        train_boosted_trees(x, np.zeros(200, np.int64))
    with pytest.raises(InputError, match="samples per class"):
        train_boosted_trees(x[:12], np.r_[np.zeros(10, np.int64), np.ones(2, np.int64)])
    with pytest.raises(InputError, match="integers"):
        train_boosted_trees(x, y.astype(float))


def test_segmentation_f1_on_held_out_images(small_model):
    cfg = SegmentationConfig(work_width_px=320, n_segments_count=120)
    pairs = [edge_image(angle_deg=a, offset_px=o, seed=500 + i, gain=g)
             for i, (a, o, g) in enumerate([(5, 10, 0.85), (-15, -20, 1.15), (20, 40, 1.0)])]
    x, y = training_samples(pairs, cfg)
    pred = small_model.classifier.predict(x)
    tp = int(((pred == 1) & (y == 1)).sum())
    fp = int(((pred == 1) & (y == 0)).sum())
    fn = int(((pred == 0) & (y == 1)).sum())
    f1 = 2 * tp / (2 * tp + fp + fn)
    assert f1 >= 0.95


def test_majority_labels():
    labels = np.array([[0, 0, 1, 1], [0, 0, 1, 1], [2, 2, 3, 3]])
    mask = np.array([[0, 0, 1, 2], [0, 1, 1, 255], [255, 255, 0, 1]], np.uint8)
    cfg = SegmentationConfig()
    # sp0: 3 harvested of 4 → 0; sp1: 3 crop (lodged merged) of 3 labelled → 1;
    # sp2: all ignored → -1; sp3: a 1:1 tie, no majority → -1
    np.testing.assert_array_equal(superpixel_majority_labels(labels, mask, cfg), [0, 1, -1, -1])
    three = superpixel_majority_labels(labels, mask, cfg.replace(lodged_class=True))
    assert three[1] == 1
    with pytest.raises(InputError, match="outside"):
        superpixel_majority_labels(labels, np.full_like(mask, 7), cfg)


def test_training_mask_checks():
    img, mask = edge_image()
    with pytest.raises(InputError, match="uint8"):
        training_samples([(img, mask.astype(np.int32))], SegmentationConfig())
    with pytest.raises(InputError, match="no training images"):
        training_samples([], SegmentationConfig())


def test_save_load_roundtrip_and_version_checks(small_model, tmp_path, caplog):
    path = save_model(small_model, tmp_path / "m.joblib")
    loaded = load_model(path)
    img, _ = edge_image(seed=9)
    cfg = loaded.segmentation
    assert cfg == small_model.segmentation
    a = segment(img, small_model.classifier, cfg)
    b = segment(img, loaded.classifier, cfg)
    np.testing.assert_array_equal(a.classes, b.classes)
    assert loaded.report.confusion == small_model.report.confusion
    meta_path = tmp_path / "m.joblib.json"
    meta = json.loads(meta_path.read_text())
    assert {"scikit-learn", "numpy", "cropsight"} <= set(meta["versions"])
    meta["versions"]["scikit-learn"] = "0.1.0"
    meta_path.write_text(json.dumps(meta))
    with caplog.at_level(logging.WARNING, logger="cropsight.harvest"):
        load_model(path)
    assert "other library versions" in caplog.text
    with pytest.raises(ConfigError, match="retrain"):
        load_model(path, allow_version_mismatch=False)
    path.write_bytes(b"not a pickle")
    with pytest.raises(ConfigError, match="does not load"):
        load_model(path)
    with pytest.raises(InputError, match="not found"):
        load_model(tmp_path / "missing.joblib")


def test_paper_setting_collapses_to_one_tree_and_ensembles_are_real():
    # distinct points: a depth-15 tree fits every training sample and AdaBoost stops after
    # it; stumps cannot, so their ensemble is real
    x, y = _blobs()
    rep = cross_validate_boosted_trees(x, y, candidates=[(15, 15), (10, 1, 0.5)], folds=4)
    paper, shallow = rep.candidates
    assert paper.fitted_estimators_mean_count == 1.0 and paper.learning_rate_ratio == 1.0
    assert shallow.learning_rate_ratio == 0.5 and shallow.fitted_estimators_mean_count > 1
    assert "trees" in rep.format()
    with pytest.raises(InputError, match="candidate"):
        cross_validate_boosted_trees(x, y, candidates=[(10,)], folds=4)
    with pytest.raises(InputError, match="learning_rate"):
        cross_validate_boosted_trees(x, y, candidates=[(10, 2, 0.0)], folds=4)


def test_frame_relative_features_known_answer_and_checks():
    from cropsight.harvest.segmentation import FRAME_RELATIVE_COLUMNS, frame_relative

    feats = np.zeros((3, 16))
    feats[:, 0] = [0.1, 0.2, 0.6]  # hue means: median 0.2
    feats[:, 6] = [5.0, 1.0, 3.0]  # gradient magnitude: median 3
    feats[:, 10] = 7.0  # orientation histogram: not made relative
    rel = frame_relative(feats)
    assert rel.shape == (3, FRAME_RELATIVE_COLUMNS)
    np.testing.assert_allclose(rel[:, 0], [-0.1, 0.0, 0.4])
    np.testing.assert_allclose(rel[:, 6], [2.0, -2.0, 0.0])
    np.testing.assert_array_equal(rel[:, 1:6], 0.0)
    np.testing.assert_array_equal(frame_relative(np.ones((1, 16))), 0.0)  # one superpixel
    with pytest.raises(InputError, match="superpixel features"):
        frame_relative(np.ones((0, 16)))
    with pytest.raises(InputError, match="superpixel features"):
        frame_relative(np.ones(16))


def test_frame_relative_features_in_segmentation_and_old_models(small_model, tmp_path):
    from cropsight.harvest.segmentation import compute_superpixels

    img, _ = edge_image(seed=9)
    on = SegmentationConfig(work_width_px=320, n_segments_count=120)
    _, f_on = compute_superpixels(img, on)
    _, f_off = compute_superpixels(img, on.replace(frame_relative_features=False))
    assert f_off.shape[1] == 16 and f_on.shape[1] == 23
    np.testing.assert_allclose(f_on[:, :16], f_off, rtol=1e-6, atol=1e-9)
    # a model file written before the option existed was made with the 16-D features
    path = save_model(small_model, tmp_path / "m.joblib")
    meta_path = tmp_path / "m.joblib.json"
    meta = json.loads(meta_path.read_text())
    del meta["segmentation"]["frame_relative_features"]
    meta_path.write_text(json.dumps(meta))
    assert load_model(path).segmentation.frame_relative_features is False
