"""Per-frame greenhouse result, per-plant measurements and PlantCV-style observations."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from cropsight.results import FrameResult

__all__ = ["PlantMeasurement", "GreenhouseResult", "observation_records", "add_observations"]

_METHOD = "cropsight.greenhouse (Bahman 2019 Eq. 22, levelled MSAC bench)"


@dataclasses.dataclass(frozen=True)
class PlantMeasurement:
    """One pot/plant (or group of plants grown together).

    ``height_m`` robust maximum above the reference (best ``window``-mean), ``height_sigma_m``
    its σ; ``raw_height_m`` highest single point, ``raw_height_sigma_m`` its σ; ``x_m``,
    ``y_m`` centroid on the bench (ground frame); ``top_u_px``/``top_v_px`` the robust top
    in the input image; ``area_m2`` canopy area seen from above; ``is_group`` larger than
    one plant; ``group_height_m`` mean of the highest points of its cells (004_ §1.2);
    ``u_px``/``v_px`` centroid in the input image; ``reference_m`` the level its height is
    measured from, above the bench plane (its own ring for reference 'local');
    ``touches_border`` the cluster reaches the image edge (or the image ROI's edge), so the
    plant is probably cut: reported, but left out of growth rates and stress flags.
    """

    id: int
    x_m: float
    y_m: float
    height_m: float
    height_sigma_m: float
    raw_height_m: float
    raw_height_sigma_m: float
    top_u_px: float
    top_v_px: float
    area_m2: float
    pixels_count: int
    is_group: bool
    group_height_m: float
    group_cells_count: int
    u_px: float = float("nan")
    v_px: float = float("nan")
    reference_m: float = float("nan")
    touches_border: bool = False


@dataclasses.dataclass(frozen=True)
class GreenhouseResult(FrameResult):
    """What the greenhouse stage says about one frame.

    ``plants`` per cluster; ``group_height_m`` over the whole canopy (004_ §1.2) with
    ``group_height_sigma_m``; ``reference`` and ``reference_height_m`` (above the bench);
    ``camera_height_m`` above the bench; ``bench_tilt_deg`` angle between the bench normal
    and the optical axis; ``levelled`` whether heights run along the bench normal;
    ``up`` which up was used ('fitted bench normal' or 'calibration'); ``segmentation``
    'colour' or 'depth_only'; ``notes`` assumptions (e.g. intrinsics assumed); ``decimation_count``
    working-resolution factor; ``depth_correlation_px`` the depth-noise correlation length
    used for the σ (working px, measured or configured). Debug arrays (``plant_mask``,
    ``height_map_m`` at the working resolution) stay out of ``to_dict``.
    """

    plants: tuple[PlantMeasurement, ...] = ()
    group_height_m: float = float("nan")
    group_height_sigma_m: float = float("nan")
    reference: str = ""
    reference_height_m: float = float("nan")
    camera_height_m: float = float("nan")
    bench_tilt_deg: float = float("nan")
    bench_inlier_ratio: float = float("nan")
    levelled: bool = True
    up: str = ""
    segmentation: str = ""
    hue_band_ratio: tuple[float, float] = (float("nan"), float("nan"))
    decimation_count: int = 1
    depth_correlation_px: float = float("nan")
    notes: tuple[str, ...] = ()
    T_ground_camera: np.ndarray | None = dataclasses.field(default=None, metadata={"debug": True})
    plant_mask: np.ndarray | None = dataclasses.field(default=None, metadata={"debug": True})
    height_map_m: np.ndarray | None = dataclasses.field(default=None, metadata={"debug": True})
    labels: np.ndarray | None = dataclasses.field(default=None, metadata={"debug": True})

    @property
    def heights_m(self) -> np.ndarray:
        """(N,) robust heights of the plants, m."""
        return np.array([p.height_m for p in self.plants], dtype=float)


def observation_records(
    result: GreenhouseResult, sample_prefix: str = "plant"
) -> list[dict[str, Any]]:
    """PlantCV observation records (sample/variable/trait/method/scale/datatype/value/label)
    for every plant and the group; heights in metres."""
    recs: list[dict[str, Any]] = []

    def add(sample: str, variable: str, value: float, trait: str, method: str, scale: str) -> None:
        v = float(value)
        recs.append(
            {
                "sample": sample,
                "variable": variable,
                "trait": trait,
                "method": method,
                "scale": scale,
                "datatype": str(type(v)),
                "value": v if np.isfinite(v) else None,
                "label": scale,
            }
        )

    ref = f"above {result.reference} ({result.reference_height_m:.4f} m over the bench)"
    for p in result.plants:
        s = f"{sample_prefix}{p.id}"
        add(
            s,
            "plant_height",
            p.height_m,
            f"plant height {ref}",
            f"{_METHOD}; robust maximum (best neighbourhood mean)",
            "m",
        )
        add(
            s,
            "plant_height_sigma",
            p.height_sigma_m,
            "1-σ uncertainty of plant_height",
            "depth noise c·z² over the neighbourhood",
            "m",
        )
        add(
            s, "plant_height_raw", p.raw_height_m, f"highest single plant point {ref}", _METHOD, "m"
        )
        add(
            s,
            "plant_height_raw_sigma",
            p.raw_height_sigma_m,
            "1-σ uncertainty of plant_height_raw",
            "depth noise c·z² at the point",
            "m",
        )
        add(
            s,
            "canopy_area",
            p.area_m2,
            "canopy area seen from above",
            "pixel footprints at depth",
            "m2",
        )
        add(s, "position_x", p.x_m, "centroid on the bench, ground x", "levelled cloud", "m")
        add(s, "position_y", p.y_m, "centroid on the bench, ground y", "levelled cloud", "m")
    if result.plants:
        add(
            "group",
            "group_height",
            result.group_height_m,
            f"canopy height {ref}: mean of the highest points of cells (004_ §1.2)",
            _METHOD,
            "m",
        )
    return recs


def add_observations(writer: Any, result: GreenhouseResult, sample_prefix: str = "plant") -> None:
    """Add :func:`observation_records` to a ``PlantCVObservationsWriter``."""
    for r in observation_records(result, sample_prefix):
        writer.add(
            r["sample"],
            r["variable"],
            r["value"],
            trait=r["trait"],
            method=r["method"],
            scale=r["scale"],
        )
