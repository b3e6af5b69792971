"""Combine harvesters: route line, crop height, lodging grades, header set-point, field map."""

from cropsight.harvest.config import (
    FieldMapConfig,
    HarvestConfig,
    HeightConfig,
    LodgingConfig,
    MountConfig,
    RouteConfig,
    RouteTrackerConfig,
    SegmentationConfig,
    SetpointConfig,
)
from cropsight.harvest.default_model import default_model, train_default_model
from cropsight.harvest.field_map import FieldMap, enu_to_wgs84
from cropsight.harvest.height import (
    CropHeightGrid,
    RouteStrip,
    TerrainSlope,
    crop_height_grid,
    ground_transform,
    terrain_slope,
    track_terrain_slope,
)
from cropsight.harvest.lodging import (
    LodgedRegion,
    LodgingResult,
    LodgingState,
    assess_lodging,
    classify_cells,
    state_shares,
    update_upright_height,
)
from cropsight.harvest.model import HarvestModel, load_model, save_model, train_model
from cropsight.harvest.process import HarvestState, process
from cropsight.harvest.result import HarvestResult
from cropsight.harvest.route import (
    GroundRoute,
    ImageRoute,
    RouteTracker,
    TrackedRoute,
    detect_route,
    route_region_mask,
    route_to_ground,
    route_to_ground_with_depth,
)
from cropsight.harvest.segmentation import Segmentation, segment, training_samples
from cropsight.harvest.setpoint import HeaderSetpoint, header_setpoint

__all__ = [
    "HarvestConfig",
    "RouteConfig",
    "RouteTrackerConfig",
    "SegmentationConfig",
    "MountConfig",
    "HeightConfig",
    "LodgingConfig",
    "SetpointConfig",
    "FieldMapConfig",
    "HarvestModel",
    "load_model",
    "save_model",
    "train_model",
    "default_model",
    "train_default_model",
    "GroundRoute",
    "ImageRoute",
    "RouteTracker",
    "TrackedRoute",
    "detect_route",
    "route_region_mask",
    "route_to_ground",
    "route_to_ground_with_depth",
    "Segmentation",
    "segment",
    "training_samples",
    "CropHeightGrid",
    "RouteStrip",
    "crop_height_grid",
    "ground_transform",
    "TerrainSlope",
    "terrain_slope",
    "track_terrain_slope",
    "LodgingState",
    "LodgedRegion",
    "LodgingResult",
    "assess_lodging",
    "classify_cells",
    "state_shares",
    "update_upright_height",
    "HeaderSetpoint",
    "header_setpoint",
    "FieldMap",
    "enu_to_wgs84",
    "HarvestResult",
    "HarvestState",
    "process",
]
