"""The one table mapping an application name to its process function, state, config, overlay.

Every entry names its parts by dotted path (``"module:attribute"``) and is imported only
when used, so ``cropsight run rows`` never imports the harvest model. An application is
listed here once its ``process(frame, state, config) -> FrameResult`` exists; users add
their own with :func:`register_app`.

Contract of an application (DESIGN.md, "The way data flows"):

- ``process(frame, state, config)`` returns a :class:`~cropsight.results.FrameResult`
  subclass (``ok``/``reason``, ``to_dict()``); it raises only for bad input.
- ``state`` is made once per run (per recording) by the state factory, called with the
  config when ``state_takes_config``, else with none; it must pickle (``--resume``).
- overlays: either ``overlay(frame, result) -> (H, W, 3) uint8 RGB``, or process keyword
  arguments (``overlay_request``, e.g. ``{"overlays": True}``) that make the result carry
  ``result.overlays`` (name → RGB image); the runner asks for them only on frames it saves.
- ``finish(state, out_dir) -> list[Path]`` writes end-of-run products (a field map).
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cropsight.config import StageConfig
from cropsight.errors import ConfigError, DependencyError

__all__ = ["AppSpec", "LoadedApp", "APPS", "register_app", "get_app", "app_names", "resolve",
           "harvest_field_map", "WeedingRunState", "weeding_process", "weeding_tracks",
           "WEEDING_TRACKS_CSV"]


@dataclasses.dataclass(frozen=True)
class AppSpec:
    """Where an application's parts live (``"module:attribute"``) and what to plot.

    ``series``: result keys (dotted for nested dicts, e.g. ``"route.angle_deg"``) the
    report plots first along the run; other numeric keys follow. ``item_series``:
    (list key, value key) pairs of per-item curves, one line per item ``id`` (e.g.
    ``("plants", "height_m")``: each pot's growth curve).
    """

    name: str
    process: str
    state: str
    config: str
    overlay: str | None = None
    description: str = ""
    series: tuple[str, ...] = ()
    item_series: tuple[tuple[str, str], ...] = ()
    state_takes_config: bool = False
    overlay_request: tuple[tuple[str, Any], ...] = ()
    finish: str | None = None


@dataclasses.dataclass(frozen=True)
class LoadedApp:
    """An :class:`AppSpec` with its parts imported."""

    spec: AppSpec
    process: Callable[..., Any]
    state_factory: Callable[..., Any]
    config_class: type[StageConfig]
    overlay: Callable[..., Any] | None
    finish: Callable[..., Any] | None = None

    @property
    def name(self) -> str:
        """The application's name."""
        return self.spec.name

    def new_state(self, config: StageConfig) -> Any:
        """A fresh per-run state (the factory gets ``config`` when the spec says so)."""
        return self.state_factory(config) if self.spec.state_takes_config else (
            self.state_factory())

    def make_config(self, data: StageConfig | dict | str | None) -> StageConfig:
        """The app's config from an instance, a dict, a YAML path, or defaults (None)."""
        if data is None:
            return self.config_class()
        if isinstance(data, self.config_class):
            return data
        if isinstance(data, StageConfig):
            raise ConfigError(f"{self.name} needs a {self.config_class.__name__}, got "
                              f"{type(data).__name__}")
        if isinstance(data, dict):
            return self.config_class.from_dict(data)
        return self.config_class.from_yaml(data)


#: application name → where its parts live
APPS: dict[str, AppSpec] = {
    "harvest": AppSpec(
        name="harvest",
        process="cropsight.harvest.process:process",
        state="cropsight.harvest.process:HarvestState",
        config="cropsight.harvest.config:HarvestConfig",
        state_takes_config=True,
        overlay_request=(("overlays", True),),
        finish="cropsight.pipeline.apps:harvest_field_map",
        description="combine harvester: route line, crop height, lodging, set-point (000_, 001_)",
        series=("route.angle_deg", "route.ground_angle_deg", "route.ground_offset_m",
                "height.crop_height_m", "lodging.upright_ratio", "lodging.inclined_ratio",
                "lodging.lodged_ratio", "setpoint.height_m"),
    ),
    "rows": AppSpec(
        name="rows",
        process="cropsight.rows.process:process",
        state="cropsight.rows.process:RowsState.for_config",
        config="cropsight.rows.config:RowsConfig",
        state_takes_config=True,
        overlay_request=(("overlays", True),),
        description="row-crop robot: row centre, navigation angle θ and offset d (002_)",
        series=("theta_deg", "d_m", "steering_deg"),
    ),
    "weeding": AppSpec(
        name="weeding",
        process="cropsight.pipeline.apps:weeding_process",
        state="cropsight.pipeline.apps:WeedingRunState",
        config="cropsight.weeding.config:WeedingConfig",
        state_takes_config=True,
        overlay="cropsight.weeding.overlay:weeding_frame_overlay",
        finish="cropsight.pipeline.apps:weeding_tracks",
        description="weeding robot: crop/weed plants, stem positions (mm), canopy (003_)",
        series=("camera_height_m", "ground_tilt_deg", "vegetation_ratio"),
    ),
    "greenhouse": AppSpec(
        name="greenhouse",
        process="cropsight.greenhouse.process:process",
        state="cropsight.greenhouse.process:GreenhouseState",
        config="cropsight.greenhouse.config:GreenhouseConfig",
        description="plant height per pot and group (004_), RGB-D top-down",
        series=("group_height_m", "camera_height_m", "bench_tilt_deg", "reference_height_m"),
        item_series=(("plants", "height_m"),),
    ),
}


def register_app(spec: AppSpec) -> AppSpec:
    """Add (or replace) an application in :data:`APPS`; returns the spec."""
    for part in (spec.process, spec.state, spec.config, spec.overlay, spec.finish):
        if part is None:
            continue
        if ":" not in part:
            raise ConfigError(f"app '{spec.name}': '{part}' must be 'module:attribute'")
    APPS[spec.name] = spec
    return spec


def resolve(path: str) -> Any:
    """Import ``"module:attribute"`` (attribute may be dotted, e.g. ``Class.method``)."""
    module_name, _, attr = path.partition(":")
    try:
        obj: Any = importlib.import_module(module_name)
    except ImportError as exc:
        raise DependencyError(f"cannot import {module_name} ({exc})") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigError(f"{module_name} has no '{attr}'") from None
    return obj


def app_names() -> list[str]:
    """Names of the registered applications, sorted."""
    return sorted(APPS)


def get_app(name: str) -> LoadedApp:
    """Import application ``name``'s parts; ConfigError naming the known ones if unknown."""
    if name not in APPS:
        known = ", ".join(app_names()) or "(none yet)"
        raise ConfigError(f"no application named '{name}'; known: {known}")
    spec = APPS[name]
    return LoadedApp(
        spec=spec,
        process=resolve(spec.process),
        state_factory=resolve(spec.state),
        config_class=resolve(spec.config),
        overlay=resolve(spec.overlay) if spec.overlay else None,
        finish=resolve(spec.finish) if spec.finish else None,
    )


#: pixels per field-map cell in the PNG written at the end of a harvest run
FIELD_MAP_PIXELS_PER_CELL = 4


def harvest_field_map(state: Any, out_dir: Path) -> list[Path]:
    """End of a harvest run: the field map as ``field_map.png`` and ``field_map.geojson``."""
    field_map = state.field_map
    if not field_map.frames_count:
        return []
    return [field_map.write_png(out_dir / "field_map.png", FIELD_MAP_PIXELS_PER_CELL),
            field_map.write_geojson(out_dir / "field_map.geojson")]


class WeedingRunState:
    """Per-run state of weeding: one :class:`~cropsight.weeding.WeedingPipeline` (its
    colour model and classifier are built once per run, not per frame) and one
    :class:`~cropsight.weeding.StemTracker` that fuses each plant over the frames.

    A frame is placed in the world by its ``pose`` (``T_world_vehicle``; the vehicle's
    origin taken at the camera's foot, its +y = the top of the image, as the weeding ground
    frame) or, without one, by dead reckoning at ``tool.speed_mps`` along +y since the
    first frame (the speed the tool prediction assumes)."""

    def __init__(self, config: Any) -> None:
        from cropsight.weeding import StemTracker
        from cropsight.weeding.pipeline import WeedingPipeline

        self.pipeline = WeedingPipeline(config)
        self.tracker = StemTracker(config.tracking, config.classifier.crop_threshold)
        self.first_t_s: float | None = None

    def track(self, frame: Any, result: Any) -> None:
        """Add ``result``'s plants to the tracker (a frame without ground adds nothing)."""
        from cropsight.weeding import dead_reckoning_pose

        if self.first_t_s is None:
            self.first_t_s = float(frame.t_s)
        if frame.pose is not None:
            T_world_ground = frame.pose
        else:
            travel = (float(frame.t_s) - self.first_t_s) * self.pipeline.config.tool.speed_mps
            T_world_ground = dead_reckoning_pose(travel)
        self.tracker.update(result, T_world_ground)


def weeding_process(frame: Any, state: WeedingRunState, config: Any) -> Any:
    """The runner's ``process(frame, state, config)`` for weeding: the run's pipeline on
    ``frame`` (``config`` is the one the state was made with), its plants then tracked."""
    result = state.pipeline.process(frame)
    state.track(frame, result)
    return result


#: end-of-run file of the tracked plants (one row per plant)
WEEDING_TRACKS_CSV = "tracked_plants.csv"


def weeding_tracks(state: WeedingRunState, out_dir: Path) -> list[Path]:
    """End of a weeding run: every tracked plant (stem fused over frames, world frame of
    the poses, m) as ``tracked_plants.csv``; nothing when no plant was seen."""
    import csv

    from cropsight.weeding import PlantTrack

    state.tracker.flush()
    tracks = state.tracker.finished
    if not tracks:
        return []
    path = Path(out_dir) / WEEDING_TRACKS_CSV
    names = [f.name for f in dataclasses.fields(PlantTrack)]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for t in tracks:
            w.writerow([getattr(t, n) for n in names])
    return [path]
