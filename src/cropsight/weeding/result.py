"""WeedingResult: per-plant class, stem and canopy, the vegetation mask, PlantCV records."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from cropsight.results import FrameResult

__all__ = ["Plant", "WeedingResult", "observation_records"]


@dataclasses.dataclass(frozen=True)
class Plant:
    """One plant. Ground frame: x right, y forward (the top of the image: mount the camera
    with it toward travel), z up along the fitted soil normal, origin below the camera (mm)."""

    plant_id: int
    is_crop: bool | None  # None when no classifier was given
    crop_prob: float  # NaN when no classifier was given
    stem_u_px: float
    stem_v_px: float
    stem_x_mm: float
    stem_y_mm: float
    tool_x_mm: float
    tool_y_mm: float
    canopy_height_m: float  # highest measured point above the ground; NaN: no depth on it
    canopy_radius_m: float
    area_m2: float
    leaf_count: int
    refined: bool  # stem moved by the vein IRLS (003_ §3.5)
    from_wavelet: bool  # stem from a Mexican-hat peak (else a component centroid)
    area_px: int
    #: the plant's pixels reach the edge of the view (image border or usable-area circle,
    #: within ``ExtractionConfig.view_edge_px``): part of it is unseen, so its stem is less
    #: sure; a tracker can prefer the frame where the plant is whole
    cut_by_view: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "plant_id": self.plant_id, "is_crop": self.is_crop,
            "crop_prob": None if np.isnan(self.crop_prob) else float(self.crop_prob),
            "stem_u_px": self.stem_u_px, "stem_v_px": self.stem_v_px,
            "stem_x_mm": self.stem_x_mm, "stem_y_mm": self.stem_y_mm,
            "tool_x_mm": self.tool_x_mm, "tool_y_mm": self.tool_y_mm,
            "canopy_height_m": self.canopy_height_m, "canopy_radius_m": self.canopy_radius_m,
            "area_m2": self.area_m2, "leaf_count": self.leaf_count, "refined": self.refined,
            "from_wavelet": self.from_wavelet, "area_px": self.area_px,
            "cut_by_view": self.cut_by_view,
        }


@dataclasses.dataclass(frozen=True)
class WeedingResult(FrameResult):
    """What the weeding application says about one frame.

    ``plants`` all plants found; ``segmentation_mode`` fusion / colour / depth;
    ``camera_height_m`` above the fitted ground; ``ground_tilt_deg`` between the ground
    normal and the optical axis; ``ground_normal_camera`` (3,) unit (debug) or None;
    ``vegetation`` (H, W) bool and ``labels`` (H, W) int32 (plant k + 1) are debug fields,
    kept out of ``to_dict``; ``assumptions`` lists what had to be assumed (e.g. intrinsics).
    """

    plants: tuple[Plant, ...] = ()
    segmentation_mode: str = ""
    camera_height_m: float = float("nan")
    ground_tilt_deg: float = float("nan")
    ground_normal_camera: tuple[float, float, float] | None = dataclasses.field(
        default=None, metadata={"debug": True})
    #: (4, 4) pose of the camera in this frame's fitted ground frame, or None; with the
    #: camera's pose in a world frame (odometry) it places the plants in that world frame
    T_ground_camera: np.ndarray | None = dataclasses.field(
        default=None, metadata={"debug": True})
    vegetation_ratio: float = float("nan")
    process_time_s: float = float("nan")
    assumptions: tuple[str, ...] = ()
    vegetation: np.ndarray | None = dataclasses.field(default=None, metadata={"debug": True})
    labels: np.ndarray | None = dataclasses.field(default=None, metadata={"debug": True})
    features: Any = dataclasses.field(default=None, metadata={"debug": True})
    leaf_labels: np.ndarray | None = dataclasses.field(default=None, metadata={"debug": True})

    @property
    def crops(self) -> tuple[Plant, ...]:
        return tuple(p for p in self.plants if p.is_crop)

    @property
    def crop_count(self) -> int:
        return len(self.crops)


def observation_records(result: WeedingResult, sample_prefix: str = "plant") -> list[dict]:
    """PlantCV-style observations, one per plant trait: sample / variable / trait / method /
    scale / datatype / value / label."""
    rows = []
    traits = (
        ("canopy_height", "canopy height above the fitted ground", "max distance to plane",
         "m", "canopy_height_m"),
        ("canopy_radius", "canopy bounding-circle radius", "min enclosing circle, ground",
         "m", "canopy_radius_m"),
        ("area", "canopy area projected on the ground", "pixel footprint sum", "m2", "area_m2"),
        ("leaf_count", "number of leaves", "marker watershed", "none", "leaf_count"),
        ("stem_x", "stem x in the ground frame", "wavelet peak / vein IRLS", "mm", "stem_x_mm"),
        ("stem_y", "stem y in the ground frame", "wavelet peak / vein IRLS", "mm", "stem_y_mm"),
        ("crop_probability", "P(crop)", "classifier", "probability", "crop_prob"),
    )
    for p in result.plants:
        sample = f"{sample_prefix}{p.plant_id}"
        for variable, trait, method, scale, attr in traits:
            value = getattr(p, attr)
            value = None if isinstance(value, float) and np.isnan(value) else value
            rows.append({
                "sample": sample, "variable": variable, "trait": trait, "method": method,
                "scale": scale, "datatype": type(value).__name__ if value is not None else "none",
                "value": value, "label": scale,
            })
    return rows
