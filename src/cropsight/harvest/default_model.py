"""The default harvest classifier: trained on synthetic harvest scenes, shipped and cached.

The package ships ``cropsight/data/harvest-default.joblib`` (+ ``.json`` metadata), made by
:func:`train_default_model` from :data:`DEFAULT_TRAIN_SCENES` synthetic scenes (seeds
:data:`DEFAULT_TRAIN_SEED` + i, randomised light, crop colour, lodging, cut edge and camera
attitude; see :func:`random_scene_config`). It is **trained on synthetic images**, not on
real fields: for a real machine train your own with ``cropsight train harvest``.

:func:`default_model` loads, in order: the shipped file when it matches the running
library versions, else the cached retrained copy in ``user_cache_dir()/harvest`` when it
matches (so a newer shipped model is never shadowed by an old cache), else it retrains
from the synthetic set (a log message says so; it takes a few minutes once) and caches
the result. It never crashes on a version
mismatch and never loads a mismatched pickle silently.
"""

from __future__ import annotations

import logging
from importlib import resources
from pathlib import Path

import numpy as np

from cropsight.errors import ConfigError, InputError
from cropsight.harvest.config import (
    MASK_HARVESTED,
    MASK_IGNORE,
    MASK_LODGED,
    MASK_UNHARVESTED,
    SegmentationConfig,
)
from cropsight.harvest.model import (
    DEFAULT_MODEL_NAME,
    DEFAULT_TRAIN_SCENES,
    DEFAULT_TRAIN_SEED,
    HarvestModel,
    library_versions,
    load_model,
    save_model,
    train_model,
    user_cache_dir,
)
from cropsight.synth.harvest import HarvestClass, HarvestSceneConfig, render_harvest
from cropsight.synth.photometry import Photometry
from cropsight.vision.model_store import load_or_retrain, recorded_versions_match

__all__ = [
    "TRAIN_WIDTH_PX",
    "DEFAULT_MAX_DEPTH",
    "random_scene_config",
    "scene_mask",
    "synthetic_pairs",
    "train_default_model",
    "default_model",
    "shipped_model_path",
    "cached_model_path",
]

log = logging.getLogger("cropsight.harvest")

#: training frames are rendered at this width (the segmentation work width), 16:9
TRAIN_WIDTH_PX = 480
#: ripening crop colour runs from green to gold (sRGB 0-1); drawn between these
CANOPY_GREEN_SRGB = (0.46, 0.58, 0.20)
CANOPY_GOLD_SRGB = (0.78, 0.66, 0.30)
#: per-channel jitter of the drawn colours (sRGB, uniform ±)
COLOUR_JITTER_SRGB = 0.05
#: ranges of the randomised light and camera (deg, ratio)
SUN_ELEVATION_DEG = (15.0, 75.0)
EXPOSURE_RANGE = (0.65, 1.45)
WHITE_BALANCE_JITTER = 0.08
FLARE_MAX = 0.4
#: camera attitude jitter about the nominal 18° pitch of 000_ (deg)
PITCH_NOMINAL_DEG = 18.0
PITCH_JITTER_DEG = 3.0
ROLL_JITTER_DEG = 2.5
#: cut edge: direction (deg) and x at y = 0 (m) of the crop-side edge
ROUTE_ANGLE_DEG = (-12.0, 12.0)
ROUTE_OFFSET_M = (0.2, 1.6)
#: share of scenes with the standing crop on the left
LEFT_SIDE_SHARE = 0.25
#: deepest trees the shipped model's CV may choose: the package keeps it small (the
#: paper's 15 × depth 15 on the 160 scenes' 25 284 superpixels fits 15 real trees, 1.1 MB,
#: CV macro F1 0.984 against 0.980 for 15 × depth 6 at ~140 KB)
DEFAULT_MAX_DEPTH = 6


def random_scene_config(
    rng: np.random.Generator,
    width_px: int = TRAIN_WIDTH_PX,
    attitude_jitter: bool = True,
) -> HarvestSceneConfig:
    """A harvest scene with random light, crop colour, lodging, cut edge and attitude."""
    t = float(rng.uniform())
    canopy = np.array(CANOPY_GREEN_SRGB) * (1 - t) + np.array(CANOPY_GOLD_SRGB) * t
    canopy = np.clip(canopy + rng.uniform(-COLOUR_JITTER_SRGB, COLOUR_JITTER_SRGB, 3), 0, 1)
    lodged = np.clip(canopy * 1.1 + 0.08 + rng.uniform(-COLOUR_JITTER_SRGB,
                                                       COLOUR_JITTER_SRGB, 3), 0, 1)
    stubble = np.clip(np.array([0.80, 0.71, 0.50]) + rng.uniform(-0.1, 0.1, 3), 0, 1)
    photometry = Photometry(
        sun_elevation_deg=float(rng.uniform(*SUN_ELEVATION_DEG)),
        sun_azimuth_deg=float(rng.uniform(0.0, 360.0)),
        cloud_cover=float(rng.choice([0.0, rng.uniform(0, 1), 1.0])),
        exposure=float(rng.uniform(*EXPOSURE_RANGE)),
        white_balance_rgb=tuple(float(v) for v in 1 + rng.uniform(
            -WHITE_BALANCE_JITTER, WHITE_BALANCE_JITTER, 3)),
        flare_strength=float(rng.uniform(0, FLARE_MAX) if rng.uniform() < 0.3 else 0.0),
    )
    left = rng.uniform() < LEFT_SIDE_SHARE
    offset = float(rng.uniform(*ROUTE_OFFSET_M))
    pitch, roll = PITCH_NOMINAL_DEG, 0.0
    if attitude_jitter:
        pitch += float(rng.uniform(-PITCH_JITTER_DEG, PITCH_JITTER_DEG))
        roll = float(rng.uniform(-ROLL_JITTER_DEG, ROLL_JITTER_DEG))
    return HarvestSceneConfig(
        width_px=width_px, height_px=width_px * 9 // 16,
        camera_pitch_deg=pitch, camera_roll_deg=roll,
        route_angle_deg=float(rng.uniform(*ROUTE_ANGLE_DEG)),
        route_offset_m=-offset if left else offset,
        uncut_side="left" if left else "right",
        lodged_patches=int(rng.integers(0, 4)), inclined_patches=int(rng.integers(0, 3)),
        canopy_srgb=tuple(float(v) for v in canopy),
        lodged_srgb=tuple(float(v) for v in lodged),
        stubble_srgb=tuple(float(v) for v in stubble),
        mud_fraction=float(rng.uniform(0.0, 0.3)),
        photometry=photometry,
    )


def scene_mask(labels: np.ndarray, lodged_class: bool = False) -> np.ndarray:
    """Training mask (H, W) uint8 from synthetic per-pixel labels (:class:`HarvestClass`).

    Stubble → harvested; upright / inclined / lodged → unharvested (lodged → 2 when
    ``lodged_class``); sky and the far-field plane → ignore.
    """
    mask = np.full(labels.shape, MASK_IGNORE, np.uint8)
    mask[labels == HarvestClass.HARVESTED] = MASK_HARVESTED
    crop = np.isin(labels, (HarvestClass.UPRIGHT, HarvestClass.INCLINED, HarvestClass.LODGED))
    mask[crop] = MASK_UNHARVESTED
    if lodged_class:
        mask[labels == HarvestClass.LODGED] = MASK_LODGED
    return mask


def synthetic_pairs(first_seed: int, count: int, width_px: int = TRAIN_WIDTH_PX,
                    lodged_class: bool = False):
    """(left image RGB uint8, mask uint8) of ``count`` random scenes, seeds first_seed + i."""
    for i in range(count):
        seed = first_seed + i
        cfg = random_scene_config(np.random.default_rng(seed), width_px)
        sample = render_harvest(cfg, seed=seed)
        yield sample.render.left.image, scene_mask(sample.render.labels, lodged_class)


def train_default_model(
    scenes: int = DEFAULT_TRAIN_SCENES,
    first_seed: int = DEFAULT_TRAIN_SEED,
    config: SegmentationConfig | None = None,
) -> HarvestModel:
    """Render ``scenes`` synthetic scenes and train AdaBoost with 10-fold CV model selection.

    Seeds are ``first_seed .. first_seed + scenes - 1`` (default 910000…, never used by
    tests or benchmarks). The candidates are those of ``config.cv_candidates`` with trees
    no deeper than :data:`DEFAULT_MAX_DEPTH` (all of them when none is), so that the shipped
    file stays small; the CV report, with the trees each candidate really fitted, is kept
    in the model.
    """
    if scenes < 2:
        raise InputError(f"the default model needs at least 2 training scenes, got {scenes}")
    config = config or SegmentationConfig()
    pairs = list(synthetic_pairs(first_seed, scenes, lodged_class=config.lodged_class))
    small = [c for c in config.cv_candidates if c[1] <= DEFAULT_MAX_DEPTH]
    model = train_model(pairs, config, candidates=small or None,
                        source=f"cropsight synthetic harvest scenes, seeds {first_seed}.."
                               f"{first_seed + scenes - 1}, {TRAIN_WIDTH_PX} px wide")
    model.metadata.update({"train_first_seed": first_seed, "train_scenes_count": scenes,
                           "synthetic": True})
    return model


def shipped_model_path() -> Path:
    """Path of the model file shipped in the package (may be absent in a source tree)."""
    return Path(str(resources.files("cropsight") / "data" / DEFAULT_MODEL_NAME))


def cached_model_path() -> Path:
    """Where a retrained default model is cached: ``user_cache_dir()/harvest/…``, keyed by
    the scikit-learn and cropsight versions."""
    v = library_versions()
    key = f"sklearn-{v['scikit-learn']}_cropsight-{v['cropsight']}"
    return user_cache_dir() / "harvest" / key / DEFAULT_MODEL_NAME


def default_model(*, retrain_scenes: int = DEFAULT_TRAIN_SCENES) -> HarvestModel:
    """The default (synthetic-trained) model, loaded or retrained as the module docstring says
    (the sequence is :func:`cropsight.vision.model_store.load_or_retrain`)."""
    cached = cached_model_path()
    return load_or_retrain(
        "default harvest model", (shipped_model_path(), cached),
        load=lambda path: load_model(path, allow_version_mismatch=False),
        retrain=lambda: train_default_model(scenes=retrain_scenes),
        save=lambda model, path: save_model(model, path), cache_path=cached,
        matching=recorded_versions_match, log=log, load_errors=(ConfigError,),
    )
