"""Plants tracked over frames: one stem per plant, fused from every frame that saw it.

A weeding machine sees each plant in several frames as it drives along the bed, and acts
on it once, when the tool reaches it. A plant the view cuts shows only its inner side and
its stem is less sure (``Plant.cut_by_view``; on the broccoli beds of ``bench_weeding``
22 mm against 10.7 mm for whole views), so the tracker fuses a plant's stems by weighted
mean, a cut view counting ``cut_view_weight`` (0.05) of a whole one, and P(crop) the same
way; a plant only ever seen cut keeps the mean of its cut views.

Frames: every frame's plants are in its own fitted ground frame
(:class:`cropsight.weeding.WeedingResult`); the caller gives ``T_world_ground`` (4×4) of
that frame, e.g. :func:`ground_pose_in_world` from the camera's pose in a world frame
(odometry, GNSS), or :func:`dead_reckoning_pose` from the distance driven along +y.
Tracks are matched one to one to the frame's plants (Hungarian assignment on the ground
distance, gated at ``gate_m``); a track unmatched for more than ``max_missed`` updates is
finished and returned by :meth:`StemTracker.update` (nothing computed is dropped).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from cropsight.errors import InputError
from cropsight.weeding.config import StemTrackingConfig
from cropsight.weeding.result import WeedingResult

__all__ = ["PlantTrack", "StemTracker", "ground_pose_in_world", "dead_reckoning_pose"]

_MM_TO_M = 1e-3


@dataclasses.dataclass(frozen=True)
class PlantTrack:
    """One tracked plant: fused stem (world frame, m), fused P(crop) (NaN without a
    classifier), hits (frames that saw it) of which ``whole_hits`` saw it whole, the first
    and last frame times (s), largest canopy height and radius seen (m)."""

    track_id: int
    stem_x_m: float
    stem_y_m: float
    crop_prob: float
    is_crop: bool | None
    hits: int
    whole_hits: int
    first_t_s: float
    last_t_s: float
    canopy_height_m: float
    canopy_radius_m: float

    @property
    def stem_xy_m(self) -> np.ndarray:
        """(2,) fused stem in the world frame, m."""
        return np.array([self.stem_x_m, self.stem_y_m])

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class _Track:
    track_id: int
    w: float = 0.0
    wxy: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    wp: float = 0.0  # Σ w over observations with a finite P(crop)
    wprob: float = 0.0
    crop_votes: int = 0
    class_votes: int = 0
    hits: int = 0
    whole_hits: int = 0
    missed: int = 0
    first_t_s: float = math.nan
    last_t_s: float = math.nan
    height_m: float = math.nan
    radius_m: float = math.nan

    @property
    def xy(self) -> np.ndarray:
        return self.wxy / self.w

    def add(self, xy: np.ndarray, weight: float, plant, t_s: float) -> None:
        self.w += weight
        self.wxy = self.wxy + weight * xy
        if math.isfinite(plant.crop_prob):
            self.wp += weight
            self.wprob += weight * plant.crop_prob
        if plant.is_crop is not None:
            self.class_votes += 1
            self.crop_votes += int(plant.is_crop)
        self.hits += 1
        self.whole_hits += int(not plant.cut_by_view)
        self.missed = 0
        if self.hits == 1:
            self.first_t_s = t_s
        self.last_t_s = t_s
        self.height_m = float(np.fmax(self.height_m, plant.canopy_height_m))
        self.radius_m = float(np.fmax(self.radius_m, plant.canopy_radius_m))

    def snapshot(self, crop_threshold: float) -> PlantTrack:
        prob = self.wprob / self.wp if self.wp > 0 else math.nan
        if math.isfinite(prob):
            is_crop: bool | None = bool(prob > crop_threshold)
        elif self.class_votes:
            is_crop = 2 * self.crop_votes > self.class_votes
        else:
            is_crop = None
        x, y = self.xy
        return PlantTrack(self.track_id, float(x), float(y), float(prob), is_crop, self.hits,
                          self.whole_hits, self.first_t_s, self.last_t_s, self.height_m,
                          self.radius_m)


def _check_pose(T: np.ndarray, name: str) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise InputError(f"{name} must be a finite 4×4 transform, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise InputError(f"{name} must hold a rotation (orthonormal, det +1)")
    return T


def ground_pose_in_world(result: WeedingResult, T_world_camera: np.ndarray) -> np.ndarray:
    """``T_world_ground`` (4×4) of a frame: the camera's world pose ``T_world_camera`` (4×4,
    e.g. ``T_world_vehicle @ T_vehicle_camera`` from odometry) times the inverse of the
    frame's fitted ``result.T_ground_camera``. InputError when the frame has no ground."""
    if not isinstance(result, WeedingResult):
        raise InputError(f"result must be a WeedingResult, got {type(result).__name__}")
    if result.T_ground_camera is None:
        raise InputError(f"frame at t = {result.t_s} s has no fitted ground "
                         f"({result.reason or 'no ground'}): it cannot be placed in the world")
    T_wc = _check_pose(T_world_camera, "T_world_camera")
    return T_wc @ np.linalg.inv(_check_pose(result.T_ground_camera, "T_ground_camera"))


def dead_reckoning_pose(travel_m: float) -> np.ndarray:
    """``T_world_ground`` (4×4) of a frame taken after driving ``travel_m`` (m) straight
    along the ground's +y from the first frame (no odometry: constant heading assumed)."""
    if not math.isfinite(travel_m):
        raise InputError(f"travel_m must be finite, got {travel_m}")
    T = np.eye(4)
    T[1, 3] = travel_m
    return T


class StemTracker:
    """Tracks plants over frames; see the module docstring. One tracker per run."""

    def __init__(self, config: StemTrackingConfig | None = None, crop_threshold: float = 0.5):
        self.config = config or StemTrackingConfig()
        if not isinstance(self.config, StemTrackingConfig):
            raise InputError(f"config must be a StemTrackingConfig, got "
                             f"{type(self.config).__name__}")
        self.crop_threshold = float(crop_threshold)
        self._active: list[_Track] = []
        self._finished: list[PlantTrack] = []
        self._next_id = 1
        self.skipped = 0  # frames without a ground (nothing to place)

    @property
    def tracks(self) -> tuple[PlantTrack, ...]:
        """The active tracks (plants still in or near the view)."""
        return tuple(t.snapshot(self.crop_threshold) for t in self._active)

    @property
    def finished(self) -> tuple[PlantTrack, ...]:
        """Every track finished so far, in the order they finished."""
        return tuple(self._finished)

    def update(self, result: WeedingResult, T_world_ground: np.ndarray | None
               ) -> list[PlantTrack]:
        """Add one frame's plants; returns the tracks that finished with this update.

        ``T_world_ground`` (4×4) places this frame's ground frame in the world. A frame
        without a ground fit (``result.T_ground_camera`` None, or ``T_world_ground`` None)
        carries no plants: it is counted in ``skipped`` and changes nothing.
        """
        if not isinstance(result, WeedingResult):
            raise InputError(f"result must be a WeedingResult, got {type(result).__name__}")
        if T_world_ground is None or result.T_ground_camera is None:
            self.skipped += 1
            return []
        T = _check_pose(T_world_ground, "T_world_ground")
        plants = [p for p in result.plants
                  if math.isfinite(p.stem_x_mm) and math.isfinite(p.stem_y_mm)]
        xy = np.array([[p.stem_x_mm * _MM_TO_M, p.stem_y_mm * _MM_TO_M] for p in plants]
                      ).reshape(-1, 2)
        world = xy @ T[:2, :2].T + T[:2, 3]
        matched_tracks: set[int] = set()
        matched_plants: set[int] = set()
        if self._active and plants:
            centres = np.array([t.xy for t in self._active])
            dist = np.hypot(*(centres[:, None, :] - world[None, :, :]).transpose(2, 0, 1))
            cost = np.where(dist <= self.config.gate_m, dist, 1e6)
            rows, cols = linear_sum_assignment(cost)
            for i, j in zip(rows, cols, strict=True):
                if dist[i, j] <= self.config.gate_m:
                    self._add(self._active[i], world[j], plants[j], result.t_s)
                    matched_tracks.add(i)
                    matched_plants.add(j)
        done = []
        keep = []
        for i, t in enumerate(self._active):
            if i not in matched_tracks:
                t.missed += 1
            if t.missed > self.config.max_missed:
                done.append(t.snapshot(self.crop_threshold))
            else:
                keep.append(t)
        self._active = keep
        for j, p in enumerate(plants):
            if j not in matched_plants:
                t = _Track(self._next_id)
                self._next_id += 1
                self._add(t, world[j], p, result.t_s)
                self._active.append(t)
        self._finished.extend(done)
        return done

    def flush(self) -> list[PlantTrack]:
        """Finish every active track (end of the run) and return them."""
        done = [t.snapshot(self.crop_threshold) for t in self._active]
        self._active = []
        self._finished.extend(done)
        return done

    def _add(self, track: _Track, xy: np.ndarray, plant, t_s: float) -> None:
        weight = self.config.cut_view_weight if plant.cut_by_view else 1.0
        track.add(xy, weight, plant, t_s)
