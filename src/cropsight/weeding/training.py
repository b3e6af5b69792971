"""Training sets for the crop classifier from synthetic beds (cropsight.synth.weeding).

Scenes span 003_'s five growth-stage bins (3-7 … 23-27 days after transplanting, weed
cover rising with them) and both weathers; each extracted plant is labelled crop when
most of its pixels lie on a true crop instance.
"""

from __future__ import annotations

import numpy as np

from cropsight.errors import InputError
from cropsight.vision.colour_logistic import ColourLogisticConfig, ColourLogisticModel
from cropsight.weeding.classify import label_plants
from cropsight.weeding.config import WeedingConfig
from cropsight.weeding.pipeline import WeedingPipeline

__all__ = ["DAT_BINS", "scene_training_set", "scene_feature_sets", "scene_colour_model",
           "LABEL_CROP", "LABEL_WEED", "plant_label_image", "labelled_training_set",
           "labelled_feature_sets", "two_layer_comparison"]

#: single-channel label images: 0 = soil / unlabelled, 1 = crop, 2 = weed; RGB label
#: images use CWFID's colours, green (0, 255, 0) = crop and red (255, 0, 0) = weed
LABEL_CROP = 1
LABEL_WEED = 2
_RGB_CROP = (0, 255, 0)
_RGB_WEED = (255, 0, 0)

#: 003_ Tables 1-2 growth-stage bins, days after transplanting
DAT_BINS = ((3.0, 7.0), (8.0, 12.0), (13.0, 17.0), (18.0, 22.0), (23.0, 27.0))


def _processed_beds(n_scenes: int, crop: str, seed: int, pipe: WeedingPipeline):
    """Yield (scene index, days after transplanting, weather, SynthWeeding sample,
    WeedingResult) for ``n_scenes`` synthetic beds cycling through DAT_BINS and, every
    len(DAT_BINS) scenes, the weather; bed i is rendered with seed ``seed + i``."""
    from cropsight.synth.weeding import WeedingSceneConfig, render_weeding

    if n_scenes < 1:
        raise InputError(f"need at least one scene, got {n_scenes}")
    rng = np.random.default_rng(seed)
    for i in range(n_scenes):
        lo, hi = DAT_BINS[i % len(DAT_BINS)]
        dat = float(rng.uniform(lo, hi))
        weather = "sunny" if (i // len(DAT_BINS)) % 2 else "cloudy"
        sample = render_weeding(WeedingSceneConfig(
            crop=crop, days_after_transplanting=dat, weather=weather), seed=seed + i)
        yield i, dat, weather, sample, pipe.process(sample.render.to_frame())


def scene_training_set(n_scenes: int, crop: str = "lettuce", seed: int = 0,
                       config: WeedingConfig | None = None):
    """Render ``n_scenes`` synthetic beds; returns (X (N, 61), y (N,) bool, per-scene info).

    ``config`` defaults to the canopy-and-leaves pipeline (``extract_leaves=True``)."""
    cfg = config if config is not None else WeedingConfig(extract_leaves=True)
    pipe = WeedingPipeline(cfg, always_features=True)
    xs, ys, info = [], [], []
    for i, dat, weather, sample, res in _processed_beds(n_scenes, crop, seed, pipe):
        if res.features is None or not res.plants:
            info.append({"scene": i, "dat": dat, "weather": weather, "plants": 0})
            continue
        n_crop = len(sample.truth.plant_heights_m)
        y = label_plants(res.labels, sample.truth.plant_instances, n_crop)
        xs.append(res.features.matrix)
        ys.append(y)
        info.append({"scene": i, "dat": dat, "weather": weather, "plants": len(y),
                     "crops": int(y.sum())})
    if not xs:
        raise InputError("no plants were extracted from the synthetic scenes")
    return np.concatenate(xs), np.concatenate(ys), info


def scene_feature_sets(n_scenes: int, crop: str = "lettuce", seed: int = 0,
                       config: WeedingConfig | None = None):
    """For 003_'s two-layer classifier: per synthetic bed its PlantFeatures, the (K,) crop
    label of each plant and the (L,) crop label of each leaf (most of its pixels on a true
    crop). Leaves are always extracted. Returns (features, plant labels, leaf labels)."""
    cfg = (config if config is not None else WeedingConfig()).replace(extract_leaves=True)
    pipe = WeedingPipeline(cfg, always_features=True)
    feats, plant_y, leaf_y = [], [], []
    for _, _, _, sample, res in _processed_beds(n_scenes, crop, seed, pipe):
        if res.features is None or not res.plants:
            continue
        n_crop = len(sample.truth.plant_heights_m)
        inst = sample.truth.plant_instances
        feats.append(res.features)
        plant_y.append(label_plants(res.labels, inst, n_crop))
        n_leaves = len(res.features.leaves)
        on_crop = np.zeros(n_leaves, bool)
        if n_leaves:
            v = label_plants(res.features.leaf_labels, inst, n_crop)[:n_leaves]
            on_crop[:v.size] = v
        leaf_y.append(on_crop)
    if not feats:
        raise InputError("no plants were extracted from the synthetic scenes")
    return feats, plant_y, leaf_y


def scene_colour_model(n_scenes: int, crop: str = "lettuce", seed: int = 0,
                       config: ColourLogisticConfig | None = None) -> ColourLogisticModel:
    """Eq. 6 fitted per crop (as 003_ did) on ``n_scenes`` synthetic beds spread over the
    growth bins and both weathers; label ground = no plant instance (soil)."""
    from cropsight.synth.weeding import WeedingSceneConfig, render_weeding

    if n_scenes < 1:
        raise InputError(f"need at least one scene, got {n_scenes}")
    images, ground = [], []
    for i in range(n_scenes):
        lo, hi = DAT_BINS[(2 * i) % len(DAT_BINS)]
        sample = render_weeding(WeedingSceneConfig(
            crop=crop, days_after_transplanting=0.5 * (lo + hi),
            weather="sunny" if i % 2 else "cloudy"), seed=seed + i)
        images.append(sample.render.color)
        ground.append(sample.truth.plant_instances == 0)
    return ColourLogisticModel(config).fit(images, ground,
                                           trained_on=f"{n_scenes} synthetic {crop} beds")


def plant_label_image(labels: np.ndarray) -> np.ndarray:
    """(H, W) uint8 0 / 1 crop / 2 weed from a single-channel label image (those values)
    or an RGB one (CWFID colours: green crop, red weed)."""
    lab = np.asarray(labels)
    if lab.ndim == 3 and lab.shape[2] in (3, 4):
        out = np.zeros(lab.shape[:2], np.uint8)
        out[np.all(lab[..., :3] == _RGB_CROP, axis=2)] = LABEL_CROP
        out[np.all(lab[..., :3] == _RGB_WEED, axis=2)] = LABEL_WEED
        return out
    if lab.ndim != 2:
        raise InputError(f"a label image must be (H, W) or (H, W, 3), got {lab.shape}")
    if not np.isin(np.unique(lab), (0, LABEL_CROP, LABEL_WEED)).all():
        raise InputError("single-channel label images hold 0 (soil), 1 (crop) and 2 (weed) "
                         f"only, got values {np.unique(lab)[:10]}")
    return lab.astype(np.uint8)


def labelled_training_set(frames, label_images, config: WeedingConfig | None = None,
                          colour_model: ColourLogisticModel | None = None):
    """Features of the plants the pipeline extracts from labelled RGB-D ``frames``.

    ``label_images``: one per frame, on the frame's colour grid (see
    :func:`plant_label_image`). A plant is crop when most of its crop-or-weed labelled
    pixels are crop; plants without labelled pixels are left out. Returns (X (N, 61),
    y (N,) bool, per-frame info)."""
    cfg = config if config is not None else WeedingConfig()
    pipe = WeedingPipeline(cfg, colour_model, always_features=True)
    frames, label_images = list(frames), list(label_images)
    if not frames or len(frames) != len(label_images):
        raise InputError(f"need one label image per frame, got {len(frames)} frames and "
                         f"{len(label_images)} label images")
    xs, ys, info = [], [], []
    for i, (frame, raw) in enumerate(zip(frames, label_images, strict=True)):
        lab = plant_label_image(raw)
        res = pipe.process(frame)
        if res.features is None or not res.plants:
            info.append({"frame": i, "plants": 0, "reason": res.reason})
            continue
        if lab.shape != res.labels.shape:
            raise InputError(f"label image {i} is {lab.shape}, the frame's plants "
                             f"{res.labels.shape}")
        k = len(res.plants)
        on = res.labels > 0
        ids = res.labels[on]
        crop = np.bincount(ids, weights=lab[on] == LABEL_CROP, minlength=k + 1)[1:]
        weed = np.bincount(ids, weights=lab[on] == LABEL_WEED, minlength=k + 1)[1:]
        known = (crop + weed) > 0
        is_crop = (crop > weed)[known]
        xs.append(res.features.matrix[known])
        ys.append(is_crop)
        info.append({"frame": i, "plants": int(known.sum()), "crops": int(is_crop.sum())})
    if not xs or not sum(len(y) for y in ys):
        raise InputError("no labelled plants were extracted from the frames")
    return np.concatenate(xs), np.concatenate(ys), info


def labelled_feature_sets(frames, label_images, config: WeedingConfig | None = None,
                          colour_model: ColourLogisticModel | None = None):
    """For 003_'s two-layer classifier on labelled RGB-D ``frames`` (label images as in
    :func:`labelled_training_set`): per frame its PlantFeatures, the (K,) crop label of each
    plant and the (L,) crop label of each leaf (more crop than weed labelled pixels).
    Leaves are always extracted; plants and leaves without labelled pixels count as weeds
    (the PlantFeatures rows must stay whole). Returns (features, plant labels, leaf labels)."""
    cfg = (config if config is not None else WeedingConfig()).replace(extract_leaves=True)
    pipe = WeedingPipeline(cfg, colour_model, always_features=True)
    frames, label_images = list(frames), list(label_images)
    if not frames or len(frames) != len(label_images):
        raise InputError(f"need one label image per frame, got {len(frames)} frames and "
                         f"{len(label_images)} label images")
    feats, plant_y, leaf_y = [], [], []
    for i, (frame, raw) in enumerate(zip(frames, label_images, strict=True)):
        lab = plant_label_image(raw)
        res = pipe.process(frame)
        if res.features is None or not res.plants:
            continue
        if lab.shape != res.labels.shape:
            raise InputError(f"label image {i} is {lab.shape}, the frame's plants "
                             f"{res.labels.shape}")
        votes = []
        for regions, n in ((res.labels, len(res.plants)),
                           (res.features.leaf_labels, len(res.features.leaves))):
            on = regions > 0
            ids = regions[on]
            crop = np.bincount(ids, weights=lab[on] == LABEL_CROP, minlength=n + 1)[1:n + 1]
            weed = np.bincount(ids, weights=lab[on] == LABEL_WEED, minlength=n + 1)[1:n + 1]
            votes.append(crop > weed)
        feats.append(res.features)
        plant_y.append(votes[0])
        leaf_y.append(votes[1])
    if not feats:
        raise InputError("no labelled plants were extracted from the frames")
    return feats, plant_y, leaf_y


def two_layer_comparison(feature_sets, plant_labels, leaf_labels, config=None,
                         trained_on: str = "labelled plants"):
    """003_ §3.6 two-layer scheme, compared like Tables 3-5: the eight classifiers by CV on
    the leaves (layer 1, 11 leaf features, crop leaf or not), then on the plants (layer 2,
    canopy features + statistics of the leaves the fitted layer-1 model keeps; that model
    saw every leaf, so layer 2's CV errors are slightly optimistic). Returns (leaf rows,
    plant rows, the fitted two-layer CropClassifier of ``config.model``)."""
    from cropsight.weeding.classify import CropClassifier, compare_classifiers
    from cropsight.weeding.config import ClassifierConfig
    from cropsight.weeding.features import plant_matrix

    cfg = config if config is not None else ClassifierConfig()
    sets, ys, ls = list(feature_sets), list(plant_labels), list(leaf_labels)
    clf = CropClassifier(cfg).fit_two_layer(sets, ys, ls, trained_on)
    LX = np.concatenate([f.leaves for f in sets])
    leaf_rows = compare_classifiers(LX, np.concatenate([np.asarray(v, bool) for v in ls]), cfg)
    X = np.concatenate([plant_matrix(f.canopy, f.leaves, f.leaf_plant, clf._leaf_keep(f))
                        for f in sets])
    plant_rows = compare_classifiers(X, np.concatenate(ys), cfg)
    return leaf_rows, plant_rows, clf
