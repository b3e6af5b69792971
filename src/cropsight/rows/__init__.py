"""Row-crop robots: crop-row navigation angle and offset, and the motion instruction."""

from cropsight.rows.confidence import confidence_image
from cropsight.rows.config import (
    EdgeConfig,
    ElevationConfig,
    FollowConfig,
    GroundConfig,
    InstructionConfig,
    NavigationConfig,
    RowLinesConfig,
    RowsConfig,
    SteeringConfig,
    TrackingConfig,
)
from cropsight.rows.edges import EdgeContours, edge_contours, vegetation_mask
from cropsight.rows.elevation import (
    ElevationImage,
    elevation_image,
    heights_above_ground,
    rasterise_heights,
)
from cropsight.rows.follow import (
    FollowedRow,
    GroundCellHistory,
    crop_ground_cells,
    fit_followed_row,
)
from cropsight.rows.ground import (
    fit_soil_plane,
    forward_axis,
    ground_frame_from_plane,
    ground_transform,
)
from cropsight.rows.instructions import Instruction, instruction, instructions
from cropsight.rows.navigation import (
    NavigationEstimate,
    line_angle_deg,
    navigation_parameters,
    pixels_to_ground,
)
from cropsight.rows.process import RowsState, process
from cropsight.rows.result import RowsResult, draw_overlay
from cropsight.rows.row_lines import RowLines, detect_row_lines, naive_row_lines
from cropsight.rows.steering import (
    FittedCurveSteering,
    PurePursuit,
    SteeringModel,
    fourier_series,
    pure_pursuit_goal_rad,
    pure_pursuit_rad,
    steering_model,
)
from cropsight.rows.tracking import RowTracker, TrackOutput, TrackStatus

__all__ = [
    "RowsConfig", "GroundConfig", "ElevationConfig", "EdgeConfig", "NavigationConfig",
    "FollowConfig", "FollowedRow", "GroundCellHistory", "crop_ground_cells", "fit_followed_row",
    "forward_axis",
    "ground_frame_from_plane", "InstructionConfig", "SteeringConfig", "RowLinesConfig",
    "TrackingConfig",
    "confidence_image", "EdgeContours", "edge_contours", "vegetation_mask",
    "ElevationImage", "elevation_image", "heights_above_ground", "rasterise_heights",
    "fit_soil_plane", "ground_transform", "Instruction", "instruction", "instructions",
    "NavigationEstimate", "line_angle_deg", "navigation_parameters", "pixels_to_ground",
    "RowsState", "process", "RowsResult", "draw_overlay", "RowLines", "detect_row_lines",
    "naive_row_lines", "FittedCurveSteering", "PurePursuit", "SteeringModel",
    "fourier_series", "pure_pursuit_rad", "pure_pursuit_goal_rad",
    "steering_model", "RowTracker", "TrackOutput",
    "TrackStatus",
]
