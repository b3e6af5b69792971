"""Greenhouses: plant height per pot and group, and growth over days."""

from cropsight.greenhouse.config import (
    GreenhouseConfig,
    GrowthConfig,
    HeightConfig,
    LettuceRaftsConfig,
    PotConfig,
    SegmentationConfig,
)
from cropsight.greenhouse.growth import (
    GrowthTable,
    PotTrack,
    growth_plot,
    register_shift,
    track_growth,
    write_growth_csv,
)
from cropsight.greenhouse.height import (
    depth_sigma_m,
    effective_sample_count,
    measure_correlation_px,
    quadratic_peak,
    robust_field,
)
from cropsight.greenhouse.overlay import colourise_depth, overlay
from cropsight.greenhouse.pots import group_height, label_plants, measure_plants
from cropsight.greenhouse.process import GreenhouseState, process, working_camera
from cropsight.greenhouse.result import (
    GreenhouseResult,
    PlantMeasurement,
    add_observations,
    observation_records,
)
from cropsight.greenhouse.segmentation import depth_band_mask, hue_band_mask, learn_hue_band
from cropsight.greenhouse.series import find_series, growth_series, read_frame

__all__ = [
    "GreenhouseConfig",
    "SegmentationConfig",
    "HeightConfig",
    "LettuceRaftsConfig",
    "PotConfig",
    "GrowthConfig",
    "GreenhouseState",
    "GreenhouseResult",
    "PlantMeasurement",
    "process",
    "working_camera",
    "observation_records",
    "add_observations",
    "hue_band_mask",
    "learn_hue_band",
    "depth_band_mask",
    "depth_sigma_m",
    "quadratic_peak",
    "robust_field",
    "label_plants",
    "measure_plants",
    "group_height",
    "PotTrack",
    "GrowthTable",
    "track_growth",
    "register_shift",
    "effective_sample_count",
    "measure_correlation_px",
    "write_growth_csv",
    "growth_plot",
    "overlay",
    "colourise_depth",
    "find_series",
    "growth_series",
    "read_frame",
]
