"""Weeding robots: crop/weed classification and stem positions from colour and depth."""

from cropsight.weeding.classify import (
    CLASSIFIER_NAMES,
    ComparisonRow,
    CropClassifier,
    compare_classifiers,
    format_comparison,
    label_plants,
    make_classifier,
)
from cropsight.weeding.config import (
    ClassifierConfig,
    ExtractionConfig,
    LeafConfig,
    PlantingPriorConfig,
    PreprocessConfig,
    SegmentationConfig,
    StemRefineConfig,
    StemTrackingConfig,
    ToolConfig,
    VeinConfig,
    WeedingConfig,
)
from cropsight.weeding.default_model import (
    DEFAULT_CROPS,
    default_classifier,
    save_classifier,
    train_default_classifier,
)
from cropsight.weeding.extraction import (
    PlantExtraction,
    above_ground_map,
    extract_plants,
    mexican_hat_responses,
    regroup_at_crowns,
)
from cropsight.weeding.features import (
    CANOPY_FEATURES,
    LEAF_FEATURES,
    PLANT_FEATURES,
    PlantFeatures,
    plant_features,
    plant_matrix,
)
from cropsight.weeding.leaves import leaf_gradient, segment_leaves
from cropsight.weeding.overlay import draw_weeding_overlay
from cropsight.weeding.pipeline import WeedingPipeline, merge_crop_pieces, process_weeding
from cropsight.weeding.planting import CropRows, fit_crop_rows
from cropsight.weeding.preprocess import prefilter_depth, preprocess_depth, register_colour_to_depth
from cropsight.weeding.result import Plant, WeedingResult, observation_records
from cropsight.weeding.segmentation import Segmentation, segment_vegetation
from cropsight.weeding.stems import (
    IrlsCentre,
    canopy_top_stems,
    crown_spreads,
    footprint_stems,
    ground_to_tool,
    irls_centre,
    segment_weights,
    stems_to_ground,
    truncated_crown_stems,
    view_distance,
)
from cropsight.weeding.tracking import (
    PlantTrack,
    StemTracker,
    dead_reckoning_pose,
    ground_pose_in_world,
)
from cropsight.weeding.training import (
    DAT_BINS,
    labelled_feature_sets,
    labelled_training_set,
    plant_label_image,
    scene_colour_model,
    scene_feature_sets,
    scene_training_set,
    two_layer_comparison,
)
from cropsight.weeding.veins import (
    PrimaryVeins,
    VeinBranches,
    leaf_axes,
    primary_veins,
    ridge_strength,
    vein_branches,
)

__all__ = [
    "ClassifierConfig", "ExtractionConfig", "LeafConfig", "PreprocessConfig",
    "SegmentationConfig", "StemRefineConfig", "ToolConfig", "VeinConfig", "WeedingConfig",
    "PlantExtraction", "above_ground_map", "extract_plants", "mexican_hat_responses",
    "WeedingPipeline", "process_weeding", "merge_crop_pieces", "prefilter_depth",
    "preprocess_depth", "register_colour_to_depth",
    "Plant", "WeedingResult", "observation_records", "Segmentation", "segment_vegetation",
    "IrlsCentre", "ground_to_tool", "irls_centre", "segment_weights", "stems_to_ground",
    "CLASSIFIER_NAMES", "ComparisonRow", "CropClassifier", "compare_classifiers",
    "format_comparison", "label_plants", "make_classifier", "CANOPY_FEATURES", "LEAF_FEATURES",
    "PLANT_FEATURES", "PlantFeatures", "plant_features", "leaf_gradient", "segment_leaves",
    "draw_weeding_overlay", "DAT_BINS", "scene_colour_model", "scene_training_set",
    "VeinBranches", "ridge_strength", "vein_branches", "PrimaryVeins", "primary_veins",
    "leaf_axes",
    "footprint_stems", "canopy_top_stems", "truncated_crown_stems", "view_distance",
    "crown_spreads",
    "regroup_at_crowns", "PlantingPriorConfig",
    "CropRows", "fit_crop_rows", "DEFAULT_CROPS", "default_classifier",
    "save_classifier",
    "train_default_classifier", "plant_matrix", "labelled_training_set", "plant_label_image",
    "scene_feature_sets", "labelled_feature_sets", "two_layer_comparison",
    "StemTrackingConfig", "PlantTrack", "StemTracker", "ground_pose_in_world",
    "dead_reckoning_pose",
]
