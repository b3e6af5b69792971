"""Harvested / unharvested segmentation of a frame by superpixels + AdaBoost (000_ §3.2–3.4).

The frame is resized to the configured work width (aspect kept), V-equalised, cut into
SLIC superpixels, described by the 16-D feature of :mod:`cropsight.vision.superpixels`
(plus its colour and gradient terms relative to the frame's median, 23-D, when
``SegmentationConfig.frame_relative_features``; see :func:`frame_relative`)
and classified per superpixel. Class values: 0 harvested, 1 unharvested, 2 lodged (only
in a 3-class model); see :mod:`cropsight.harvest.config` for the training-mask values.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import cv2
import numpy as np

from cropsight.camera.frame import check_image
from cropsight.errors import InputError
from cropsight.harvest.config import (
    MASK_HARVESTED,
    MASK_IGNORE,
    MASK_LODGED,
    MASK_UNHARVESTED,
    SegmentationConfig,
)
from cropsight.vision.superpixels import equalize_value, slic_superpixels, superpixel_features

__all__ = [
    "Segmentation",
    "work_size",
    "prepare_work_image",
    "compute_superpixels",
    "frame_relative",
    "superpixel_majority_labels",
    "training_samples",
    "segment",
]

#: a superpixel label that takes no part in training (mostly ignored or impure)
NO_LABEL = -1


@dataclasses.dataclass(frozen=True, eq=False)
class Segmentation:
    """Per-superpixel classification of one frame, at the work resolution.

    labels: (h, w) int32 superpixel ids 0..n-1; classes: (n,) int class per superpixel;
    unharvested_prob: (n,) probability that a superpixel is not harvested (all crop
    classes together); features: (n, 16) or (n, 23).
    """

    labels: np.ndarray
    classes: np.ndarray
    unharvested_prob: np.ndarray
    features: np.ndarray

    @property
    def n_superpixels(self) -> int:
        """Number of superpixels."""
        return int(self.classes.size)

    def class_map(self, size: tuple[int, int] | None = None) -> np.ndarray:
        """(h, w) uint8 class per pixel, or resized (nearest) to ``size`` = (W, H)."""
        out = self.classes.astype(np.uint8)[self.labels]
        if size is not None and (out.shape[1], out.shape[0]) != tuple(size):
            out = cv2.resize(out, tuple(size), interpolation=cv2.INTER_NEAREST)
        return out

    def probability_map(self) -> np.ndarray:
        """(h, w) float32 unharvested probability per pixel at the work resolution."""
        return self.unharvested_prob.astype(np.float32)[self.labels]


def work_size(width: int, height: int, config: SegmentationConfig) -> tuple[int, int]:
    """(W, H) of the work image: ``config.work_width_px`` wide, aspect kept, never upscaled."""
    w = min(width, config.work_width_px)
    return w, max(2, int(round(height * w / width)))


def prepare_work_image(image: np.ndarray, config: SegmentationConfig) -> np.ndarray:
    """Resize (area) to the work size and V-equalise when configured. (h, w, 3) uint8 RGB."""
    check_image(image, "image")
    size = work_size(image.shape[1], image.shape[0], config)
    if size != (image.shape[1], image.shape[0]):
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    return equalize_value(image) if config.equalize else image


def compute_superpixels(
    image: np.ndarray, config: SegmentationConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Superpixel labels (h, w) int32 and features (n, 16) of an RGB frame (H, W, 3) uint8;
    (n, 23) with ``config.frame_relative_features`` (:func:`frame_relative` appended)."""
    work = prepare_work_image(image, config)
    labels = slic_superpixels(
        work,
        config.n_segments_count,
        algorithm=config.slic_algorithm,
        iterations=config.slic_iterations_count,
        ruler=config.slic_ruler,
        min_element_size_pct=config.min_element_size_pct,
    )
    feats = superpixel_features(work, labels)
    if config.frame_relative_features:
        feats = np.hstack([feats, frame_relative(feats)])
    return labels, feats


#: the leading columns of the 16-D feature that get a frame-relative copy: HSV mean and
#: spread (6) and the mean gradient magnitude (1); the orientation histogram is normalised
FRAME_RELATIVE_COLUMNS = 7


def frame_relative(features: np.ndarray) -> np.ndarray:
    """(n, 7) colour moments and gradient magnitude of each superpixel minus their median
    over the frame's superpixels; ``features`` (n, 16) from :func:`superpixel_features`."""
    if features.ndim != 2 or features.shape[1] < FRAME_RELATIVE_COLUMNS or not len(features):
        raise InputError(f"frame_relative needs (n ≥ 1, 16) superpixel features, got "
                         f"{features.shape}")
    head = features[:, :FRAME_RELATIVE_COLUMNS]
    return head - np.median(head, axis=0)


def superpixel_majority_labels(
    labels: np.ndarray, mask: np.ndarray, config: SegmentationConfig
) -> np.ndarray:
    """Class of each superpixel from a training mask by majority; -1 where none applies.

    labels: (h, w) 0..n-1; mask: (h, w) uint8 with the values of
    :mod:`cropsight.harvest.config` (0 harvested, 1 unharvested, 2 lodged, 255 ignore).
    Lodged counts as unharvested unless ``config.lodged_class``. A superpixel gets a class
    when that class covers more than ``min_label_purity_ratio`` of its non-ignored pixels
    and at least half of its pixels are not ignored.
    """
    if mask.shape != labels.shape:
        raise InputError(f"mask shape {mask.shape} differs from the labels {labels.shape}")
    known = (MASK_HARVESTED, MASK_UNHARVESTED, MASK_LODGED, MASK_IGNORE)
    bad = ~np.isin(mask, known)
    if bad.any():
        raise InputError(
            f"mask has values {np.unique(mask[bad])[:5].tolist()} outside {list(known)} "
            "(0 harvested, 1 unharvested, 2 lodged, 255 ignore)"
        )
    cls = mask.astype(np.intp)
    if not config.lodged_class:
        cls = np.where(cls == MASK_LODGED, MASK_UNHARVESTED, cls)
    n_cls = MASK_LODGED + 1
    n = int(labels.max()) + 1
    flat = labels.ravel().astype(np.intp)
    total = np.bincount(flat, minlength=n)
    valid = cls.ravel() != MASK_IGNORE
    votes = np.bincount(
        flat[valid] * n_cls + cls.ravel()[valid], minlength=n * n_cls
    ).reshape(n, n_cls)
    labelled = votes.sum(axis=1)
    winner = votes.argmax(axis=1)
    share = votes.max(axis=1) / np.maximum(labelled, 1)
    ok = (share > config.min_label_purity_ratio) & (2 * labelled >= total) & (labelled > 0)
    return np.where(ok, winner, NO_LABEL)


def training_samples(
    pairs: Iterable[tuple[np.ndarray, np.ndarray]], config: SegmentationConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Features (N, 16 or 23) and classes (N,) from (image RGB (H, W, 3) uint8, mask (H, W))
    pairs."""
    xs, ys = [], []
    for image, mask in pairs:
        check_image(image, "training image")
        mask = np.asarray(mask)
        if mask.dtype != np.uint8 or mask.shape != image.shape[:2]:
            raise InputError(
                f"a training mask must be uint8 (H, W) like its image {image.shape[:2]}, "
                f"got {mask.dtype} {mask.shape}"
            )
        labels, feats = compute_superpixels(image, config)
        small = cv2.resize(mask, (labels.shape[1], labels.shape[0]),
                           interpolation=cv2.INTER_NEAREST)
        cls = superpixel_majority_labels(labels, small, config)
        keep = cls != NO_LABEL
        xs.append(feats[keep])
        ys.append(cls[keep])
    if not xs:
        raise InputError("no training images were given")
    return np.concatenate(xs), np.concatenate(ys).astype(np.int64)


def segment(image: np.ndarray, classifier, config: SegmentationConfig) -> Segmentation:
    """Classify every superpixel of an RGB frame (H, W, 3) uint8 with a fitted classifier.

    ``classifier`` has sklearn's ``predict_proba`` and ``classes_`` (0 harvested, 1
    unharvested[, 2 lodged]).
    """
    labels, feats = compute_superpixels(image, config)
    proba = classifier.predict_proba(feats)
    classes_ = np.asarray(classifier.classes_)
    cls = classes_[np.argmax(proba, axis=1)].astype(np.int64)
    harvested_col = np.flatnonzero(classes_ == MASK_HARVESTED)
    p_unharvested = 1.0 - (proba[:, harvested_col[0]] if harvested_col.size else 0.0)
    return Segmentation(labels=labels, classes=cls, unharvested_prob=p_unharvested,
                        features=feats)
