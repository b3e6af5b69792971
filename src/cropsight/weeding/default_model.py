"""Default crop/weed classifiers trained on synthetic beds, shipped with the package.

``cropsight/data/weeding-<crop>-default.pkl`` (+ ``.json`` with the library versions) are
made by :func:`train_default_classifier` from :data:`DEFAULT_TRAIN_SCENES` synthetic beds
per crop (seeds :data:`DEFAULT_TRAIN_SEED` + i, 003_'s five growth bins, cloudy and sunny;
canopy features only, the pipeline's default ``extract_leaves=False``), with the
:data:`DEFAULT_MODEL` classifier. They are **trained on synthetic images**: for a real
field train your own with ``cropsight train weeding``.

:func:`default_classifier` loads the shipped file when its recorded versions match the
running libraries, else the retrained copy cached in ``user_cache_dir()/weeding``, else it
retrains from the synthetic beds (a log message says so) and caches the result — the
sequence of :func:`cropsight.vision.model_store.load_or_retrain`, shared with harvest.
"""

from __future__ import annotations

import json
import logging
from importlib import resources
from pathlib import Path

from cropsight.errors import InputError
from cropsight.vision.model_store import library_versions, load_or_retrain, user_cache_dir
from cropsight.weeding.classify import CropClassifier
from cropsight.weeding.config import ClassifierConfig, WeedingConfig
from cropsight.weeding.training import scene_training_set

__all__ = [
    "DEFAULT_CROPS",
    "DEFAULT_TRAIN_SCENES",
    "DEFAULT_TRAIN_SEED",
    "DEFAULT_MODEL",
    "train_default_classifier",
    "save_classifier",
    "shipped_classifier_path",
    "cached_classifier_path",
    "default_classifier",
]

log = logging.getLogger("cropsight.weeding")

DEFAULT_CROPS = ("lettuce", "broccoli")
#: synthetic beds per crop for the default classifier, and the first seed (never used by
#: tests or benchmarks: those use 0-10 000, 50 000+, 60 000+, 70 000+)
DEFAULT_TRAIN_SCENES = 20
DEFAULT_TRAIN_SEED = 920_000
#: classifier of the shipped models: the RBF SVM with Platt-scaled P(crop) (003_ Tables 4-5:
#: with AdaBoost the lowest CV errors). The synthetic training beds are separable: one
#: depth-4 tree has no training error, so AdaBoost (ClassifierConfig's default) stops after
#: it and P(crop) takes two values (0.12 / 0.88); the SVM's sigmoid is fitted on
#: cross-validated scores. 10-fold CV on the shipped sets: log-loss 0.005 / 0.004 (lettuce
#: / broccoli) against AdaBoost's 0.134 / 0.127, errors 0.09 / 0.13 % against 0.38 / 0 %.
DEFAULT_MODEL = "svm"


def _check_crop(crop: str) -> str:
    if crop not in DEFAULT_CROPS:
        raise InputError(f"no default weeding classifier for {crop!r}; crops: {DEFAULT_CROPS}")
    return crop


def _name(crop: str) -> str:
    return f"weeding-{_check_crop(crop)}-default.pkl"


def train_default_classifier(crop: str = "lettuce", scenes: int = DEFAULT_TRAIN_SCENES,
                             first_seed: int = DEFAULT_TRAIN_SEED,
                             model: str = DEFAULT_MODEL) -> CropClassifier:
    """Render ``scenes`` synthetic beds of ``crop`` and fit ``model`` (default
    :data:`DEFAULT_MODEL`) on their canopy features."""
    _check_crop(crop)
    X, y, _ = scene_training_set(scenes, crop, first_seed, WeedingConfig())
    return CropClassifier(ClassifierConfig(model=model)).fit(
        X, y, with_leaves=False,
        trained_on=f"cropsight synthetic {crop} beds, seeds {first_seed}..{first_seed + scenes - 1}"
                   f", canopy features ({len(y)} plants, {int(y.sum())} crops)")


def save_classifier(classifier: CropClassifier, path: str | Path) -> Path:
    """Save ``classifier`` and a ``<name>.json`` beside it recording the library versions."""
    path = Path(path)
    classifier.save(path)
    meta = {"versions": library_versions(), "trained_on": classifier.trained_on,
            "model": classifier.config.model, "with_leaves": classifier.with_leaves,
            "n_features": classifier.n_features, "synthetic": True}
    path.with_name(path.name + ".json").write_text(json.dumps(meta, indent=2), encoding="utf-8")
    return path


def shipped_classifier_path(crop: str = "lettuce") -> Path:
    """The model file shipped in the package for ``crop`` (may be absent in a source tree)."""
    return Path(str(resources.files("cropsight") / "data" / _name(crop)))


def cached_classifier_path(crop: str = "lettuce") -> Path:
    """Where a retrained default is cached, keyed by the scikit-learn and cropsight versions."""
    v = library_versions()
    key = f"sklearn-{v['scikit-learn']}_cropsight-{v['cropsight']}"
    return user_cache_dir() / "weeding" / key / _name(crop)


def default_classifier(crop: str = "lettuce", *, retrain_scenes: int = DEFAULT_TRAIN_SCENES
                       ) -> CropClassifier:
    """The default synthetic-trained classifier of ``crop``, loaded or retrained (see the
    module docstring); never a crash on a version mismatch."""
    cached = cached_classifier_path(crop)
    return load_or_retrain(
        f"default weeding classifier ({crop})", (shipped_classifier_path(crop), cached),
        load=CropClassifier.load,
        retrain=lambda: train_default_classifier(crop, retrain_scenes),
        save=save_classifier, cache_path=cached, log=log, load_errors=(InputError,),
    )
