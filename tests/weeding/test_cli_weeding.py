"""`cropsight config dump weeding` and `cropsight train weeding` wiring."""

from __future__ import annotations

from typer.testing import CliRunner

from cropsight.cli import CONFIGS, app
from cropsight.weeding import WeedingConfig


def test_weeding_config_dump_round_trips():
    assert CONFIGS["weeding"] == "cropsight.weeding.config:WeedingConfig"
    out = CliRunner().invoke(app, ["config", "dump", "weeding"])
    assert out.exit_code == 0, out.output
    assert WeedingConfig.from_yaml(out.output) == WeedingConfig()


def test_train_weeding_is_registered_and_checks_its_arguments():
    runner = CliRunner()
    out = runner.invoke(app, ["train", "weeding", "--help"])
    assert out.exit_code == 0 and "--scenes" in out.output
    bad = runner.invoke(app, ["train", "weeding", "--scenes", "0"])
    assert bad.exit_code != 0 and "at least one scene" in bad.output


def test_scene_helpers_refuse_zero_scenes():
    import pytest

    from cropsight.errors import InputError
    from cropsight.weeding import scene_colour_model, scene_training_set

    with pytest.raises(InputError, match="at least one scene"):
        scene_colour_model(0)
    with pytest.raises(InputError, match="at least one scene"):
        scene_training_set(0)


def test_train_weeding_on_a_labelled_recording(tmp_path):
    """`train weeding --images REC --labels DIR`: a two-frame synthetic recording, its
    class labels turned into 0 / 1 crop / 2 weed PNGs; model and versions written."""
    import json

    import cv2
    import numpy as np

    from cropsight.synth.export import write_recording
    from cropsight.synth.weeding import WeedingClass, WeedingSceneConfig

    rec = write_recording(tmp_path / "rec", "weeding", frames=2, seed=3, config=(
        WeedingSceneConfig(width_px=256, height_px=212, days_after_transplanting=20.0)))
    labels = tmp_path / "labels"
    labels.mkdir()
    for f in sorted((rec / "truth" / "labels").glob("*.png")):
        cls = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        out = np.zeros(cls.shape, np.uint8)
        out[cls == WeedingClass.CROP] = 1
        out[cls == WeedingClass.WEED] = 2
        cv2.imwrite(str(labels / f.name), out)
    cfg = tmp_path / "weeding.yaml"
    # the colour fill only: with the unfiltered-depth fill this 2-frame recording's leaves
    # are all on crops (one class for the leaf layer: an InputError, tested below)
    cfg.write_text(WeedingConfig().replace(
        segmentation={"fill_from_unfiltered_depth": False},
        classifier={"cv_folds": 2, "boosting_rounds": 5, "forest_trees": 5}).to_yaml())
    model = tmp_path / "m.pkl"
    res = CliRunner().invoke(app, ["train", "weeding", "--images", str(rec), "--labels",
                                   str(labels), "--config", str(cfg), "--out", str(model)])
    assert res.exit_code == 0, res.output
    assert "labelled frames" in res.output and "adaboost" in res.output
    meta = json.loads(model.with_name(model.name + ".json").read_text())
    assert "scikit-learn" in meta["versions"]
    half = CliRunner().invoke(app, ["train", "weeding", "--images", str(rec)])
    assert half.exit_code != 0 and "go together" in half.output
    # 003_'s two layers: both comparison tables, a model with its leaf layer
    two = tmp_path / "two.pkl"
    res = CliRunner().invoke(app, ["train", "weeding", "--images", str(rec), "--labels",
                                   str(labels), "--config", str(cfg), "--out", str(two),
                                   "--layers", "2", "--model", "lr"])
    assert res.exit_code == 0, res.output
    assert "layer 1:" in res.output and "layer 2:" in res.output and "2 layers" in res.output
    from cropsight.weeding import CropClassifier

    clf = CropClassifier.load(two)
    assert clf.leaf_model is not None and clf.with_leaves
    one = CropClassifier.load(model)
    assert one.leaf_model is None and not one.with_leaves  # the config's canopy features
    # with the unfiltered-depth fill (the default) every extracted leaf of this small
    # recording lies on a crop: the leaf layer cannot be trained, and the error says why
    fill = tmp_path / "fill.yaml"
    fill.write_text(WeedingConfig().replace(classifier={"cv_folds": 2}).to_yaml())
    one_class = CliRunner().invoke(app, ["train", "weeding", "--images", str(rec), "--labels",
                                         str(labels), "--config", str(fill), "--out",
                                         str(tmp_path / "no.pkl"), "--layers", "2"])
    assert one_class.exit_code != 0 and "leaves lie on crops" in one_class.output
    assert "--layers 1" in one_class.output
    bad = CliRunner().invoke(app, ["train", "weeding", "--layers", "3"])
    assert bad.exit_code != 0


def test_plant_label_images_and_bad_input():
    import numpy as np
    import pytest

    from cropsight.errors import InputError
    from cropsight.weeding.training import labelled_training_set, plant_label_image

    rgb = np.zeros((2, 2, 3), np.uint8)
    rgb[0, 0] = (0, 255, 0)
    rgb[1, 1] = (255, 0, 0)
    np.testing.assert_array_equal(plant_label_image(rgb), [[1, 0], [0, 2]])
    with pytest.raises(InputError, match="0 \\(soil\\), 1 \\(crop\\) and 2"):
        plant_label_image(np.full((2, 2), 7, np.uint8))
    with pytest.raises(InputError, match="one label image per frame"):
        labelled_training_set([], [])
