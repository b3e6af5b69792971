"""Depth from images: dense and sparse stereo matching, disparity to depth, depth uncertainty."""

from cropsight.depth.config import STEREO_PRESETS, SparseStereoConfig, StereoConfig
from cropsight.depth.disparity import (
    disparity_to_depth,
    disparity_to_points,
    reproject_with_Q,
    rig_disparity_geometry,
)
from cropsight.depth.holes import fill_disparity_holes
from cropsight.depth.pair import StereoPair, check_rectified_rig, check_stereo_pair
from cropsight.depth.sgbm import (
    DisparityResult,
    create_sgbm,
    left_padding_px,
    match_frame,
    match_stereo,
)
from cropsight.depth.sparse import SparseMatches, match_sparse
from cropsight.depth.uncertainty import DISPARITY_RESOLUTION_PX, depth_sigma_m

__all__ = [
    "StereoConfig",
    "SparseStereoConfig",
    "STEREO_PRESETS",
    "DisparityResult",
    "match_stereo",
    "match_frame",
    "create_sgbm",
    "left_padding_px",
    "disparity_to_depth",
    "disparity_to_points",
    "reproject_with_Q",
    "rig_disparity_geometry",
    "fill_disparity_holes",
    "StereoPair",
    "check_stereo_pair",
    "check_rectified_rig",
    "SparseMatches",
    "match_sparse",
    "DISPARITY_RESOLUTION_PX",
    "depth_sigma_m",
]
