"""The harvest superpixel classifier as a file: save, load, version checks, default model.

A model is two files: ``NAME`` (joblib pickle of the sklearn classifier) and
``NAME.json`` (metadata: library versions it was made with, classes, the segmentation
settings and seeds it was trained with, and its cross-validation report). The JSON is read
first, so a model made with another scikit-learn is never unpickled silently.

The default model is trained on synthetic harvest scenes (:func:`train_default_model`)
and cached in ``$CROPSIGHT_CACHE/harvest`` (else the platform's user cache folder); when
the cached one was made with other library versions it is retrained, with a log message.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path
from typing import Any

import joblib
import numpy as np

from cropsight.errors import ConfigError, InputError
from cropsight.harvest.config import SegmentationConfig
from cropsight.harvest.segmentation import training_samples
from cropsight.vision.boosting import CVReport, train_boosted_trees
from cropsight.vision.model_store import library_versions, user_cache_dir, versions_match

__all__ = [
    "HarvestModel",
    "CLASS_NAMES",
    "library_versions",
    "versions_match",
    "save_model",
    "load_model",
    "train_model",
    "user_cache_dir",
    "DEFAULT_TRAIN_SEED",
    "DEFAULT_TRAIN_SCENES",
    "labelled_folder_pairs",
]

log = logging.getLogger("cropsight.harvest")

CLASS_NAMES: dict[int, str] = {0: "harvested", 1: "unharvested", 2: "lodged"}
#: first seed of the synthetic training scenes of the default model (test scenes use
#: seeds below 10_000; these never overlap them)
DEFAULT_TRAIN_SEED = 910_000
#: synthetic scenes rendered to train the default model
DEFAULT_TRAIN_SCENES = 160
METADATA_SUFFIX = ".json"
DEFAULT_MODEL_NAME = "harvest-default.joblib"


@dataclasses.dataclass(frozen=True, eq=False)
class HarvestModel:
    """A fitted superpixel classifier with what it was made from.

    ``classifier``: sklearn estimator with ``predict_proba`` over classes 0 harvested,
    1 unharvested[, 2 lodged]; ``segmentation``: the settings its features were computed
    with (use the same at inference); ``metadata``: versions, seeds, training source.
    """

    classifier: Any
    segmentation: SegmentationConfig
    report: CVReport | None
    metadata: dict[str, Any]

    @property
    def classes(self) -> tuple[int, ...]:
        """Class values the classifier predicts."""
        return tuple(int(c) for c in self.classifier.classes_)


def _metadata_path(path: Path) -> Path:
    return path.with_name(path.name + METADATA_SUFFIX)


def save_model(model: HarvestModel, path: str | Path) -> Path:
    """Write ``path`` (joblib) and ``path.json`` (metadata + CV report); returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        **model.metadata,
        "versions": library_versions(),
        "classes": list(model.classes),
        "class_names": {str(k): CLASS_NAMES[k] for k in model.classes},
        "segmentation": model.segmentation.model_dump(mode="json"),
        "cv_report": model.report.to_dict() if model.report is not None else None,
    }
    joblib.dump(model.classifier, path)
    _metadata_path(path).write_text(json.dumps(meta, indent=2), encoding="utf-8")
    return path


def _saved_segmentation(saved: dict[str, Any] | None) -> SegmentationConfig:
    """The segmentation settings of a saved model; one saved before
    ``frame_relative_features`` existed was made with the 16-D features (off)."""
    saved = dict(saved or {})
    saved.setdefault("frame_relative_features", False)
    return SegmentationConfig.from_dict(saved)


def load_model(path: str | Path, *, allow_version_mismatch: bool = True) -> HarvestModel:
    """Read a model written by :func:`save_model`.

    On a library-version mismatch it logs a warning and loads anyway when
    ``allow_version_mismatch`` (a user's model cannot be retrained here), else raises
    :class:`ConfigError`; a file that no longer unpickles raises :class:`ConfigError`
    saying to retrain with ``cropsight train harvest``.
    """
    path = Path(path)
    meta_path = _metadata_path(path)
    if not path.is_file() or not meta_path.is_file():
        raise InputError(
            f"harvest model not found: need {path} and {meta_path} "
            "(write one with `cropsight train harvest`)"
        )
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{meta_path}: unreadable model metadata ({exc})") from None
    same, diff = versions_match(meta.get("versions", {}))
    if not same:
        msg = f"harvest model {path} was made with other library versions: {diff}"
        if not allow_version_mismatch:
            raise ConfigError(msg + "; retrain it with `cropsight train harvest`")
        log.warning("%s; loading it anyway, retrain with `cropsight train harvest`", msg)
    try:
        classifier = joblib.load(path)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means "retrain"
        raise ConfigError(
            f"{path} does not load with this scikit-learn ({exc}); retrain it with "
            "`cropsight train harvest`"
        ) from None
    report = meta.get("cv_report")
    return HarvestModel(
        classifier=classifier,
        segmentation=_saved_segmentation(meta.get("segmentation")),
        report=CVReport.from_dict(report) if report else None,
        metadata={k: v for k, v in meta.items() if k not in ("segmentation", "cv_report")},
    )


def train_model(
    pairs, config: SegmentationConfig, *, candidates=None, source: str = "user images"
) -> HarvestModel:
    """Train from (image RGB uint8 (H, W, 3), mask uint8 (H, W)) pairs with CV selection.

    ``candidates``: (n_estimators, max_depth[, learning_rate]) settings; default
    ``config.cv_candidates``.
    """
    features, classes = training_samples(pairs, config)
    cands = candidates if candidates is not None else config.cv_candidates
    classifier, report = train_boosted_trees(
        features, classes, candidates=[tuple(c) for c in cands],
        folds=config.cv_folds_count, seed=config.seed, class_names=CLASS_NAMES,
        positive_label=1,
    )
    metadata = {
        "trained_on": source,
        "samples_count": int(classes.size),
        "positive_label": 1,
        "estimators_fitted_count": len(getattr(classifier, "estimators_", ())),
    }
    return HarvestModel(classifier, config, report, metadata)


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def labelled_folder_pairs(images_dir: str | Path, masks_dir: str | Path):
    """(image RGB uint8, mask uint8) pairs matched by file stem: ``a.jpg`` ↔ ``masks/a.png``.

    Mask values: 0 harvested, 1 unharvested, 2 lodged, 255 ignore (single-channel PNG).
    """
    import cv2

    images_dir, masks_dir = Path(images_dir), Path(masks_dir)
    for d in (images_dir, masks_dir):
        if not d.is_dir():
            raise InputError(f"not a folder: {d}")
    images = sorted(p for p in images_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    masks = {p.stem: p for p in masks_dir.iterdir() if p.suffix.lower() == ".png"}
    matched = [(p, masks[p.stem]) for p in images if p.stem in masks]
    if not matched:
        raise InputError(
            f"no image in {images_dir} has a mask of the same name in {masks_dir} "
            "(masks: single-channel PNG, 0 harvested, 1 unharvested, 2 lodged, 255 ignore)"
        )
    pairs = []
    for img_path, mask_path in matched:
        bgr = cv2.imread(str(img_path), cv2.IMREAD_COLOR)
        mask = cv2.imread(str(mask_path), cv2.IMREAD_UNCHANGED)
        if bgr is None or mask is None:
            raise InputError(f"cannot read {img_path if bgr is None else mask_path}")
        if mask.ndim != 2 or mask.dtype != np.uint8:
            raise InputError(
                f"{mask_path}: a mask must be a single-channel 8-bit PNG, got shape "
                f"{mask.shape} {mask.dtype}"
            )
        if mask.shape != bgr.shape[:2]:
            raise InputError(f"{mask_path} is {mask.shape[::-1]} but its image is "
                             f"{bgr.shape[1::-1]}")
        pairs.append((cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), mask))
    return pairs
