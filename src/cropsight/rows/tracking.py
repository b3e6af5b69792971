"""Temporal tracking of (ψ, e): smoothing, outlier gate, hold-last-good, end of row.

End of row is reported when, after the row was tracked, ``end_of_row_frames``
consecutive frames show no crop ahead (not for other failures, e.g. a frame with crop but
no clean edge); it is never extrapolated.

The outlier gate weighs evidence: a track rests on the measurements it has accepted since
it started (its support). Outliers that agree with one another (each within the gate of
the one before) replace the track as soon as there are more of them than its support, so
a first estimate with nothing behind it is not held against the frames after it (a wrong
row at start-up was held for ``hold_frames`` frames while every later frame disagreed);
otherwise a track is held over up to ``hold_frames`` outliers, as before.
"""

from __future__ import annotations

import dataclasses
import math
from enum import Enum

from cropsight.rows.config import TrackingConfig

__all__ = ["TrackStatus", "TrackOutput", "RowTracker"]


class TrackStatus(str, Enum):
    """What the tracker's output rests on."""

    TRACKING = "tracking"  # this frame's measurement, smoothed
    HELD = "held"  # the last good estimate, held (frame failed or was an outlier)
    LOST = "lost"  # nothing to hold
    END_OF_ROW = "end_of_row"  # crop ended after a tracked row


@dataclasses.dataclass(frozen=True)
class TrackOutput:
    """Tracked ψ (deg) and e (m) (NaN when lost), status, and bookkeeping counts."""

    psi_deg: float
    e_m: float
    status: TrackStatus
    held_frames: int
    outlier: bool


@dataclasses.dataclass
class RowTracker:
    """Mutable per-run tracking state (the runner passes it in; no module state)."""

    config: TrackingConfig = dataclasses.field(default_factory=TrackingConfig)
    psi_deg: float = math.nan
    e_m: float = math.nan
    held_frames: int = 0
    outliers_in_a_row: int = 0
    no_crop_frames: int = 0
    tracked_once: bool = False
    goal_left_m: float = math.nan
    goal_outliers_in_a_row: int = 0
    #: measurements accepted since the (ψ, e) track / the goal track (re)started, count
    support: int = 0
    goal_support: int = 0
    #: the last rejected measurement (ψ deg, e m) / goal offset (m), NaN when none
    candidate_psi_deg: float = math.nan
    candidate_e_m: float = math.nan
    goal_candidate_m: float = math.nan

    def reset(self) -> None:
        """Forget everything (e.g. at a headland turn)."""
        self.psi_deg = self.e_m = self.goal_left_m = math.nan
        self.held_frames = self.outliers_in_a_row = self.no_crop_frames = 0
        self.goal_outliers_in_a_row = self.support = self.goal_support = 0
        self.candidate_psi_deg = self.candidate_e_m = self.goal_candidate_m = math.nan
        self.tracked_once = False

    def _outvoted(self, outliers: int, support: int, consistent: bool) -> bool:
        """Whether a run of ``outliers`` consecutive outliers (this one included) replaces a
        track of ``support``: past ``hold_frames``, or, agreeing with one another, more
        of them than the track's support."""
        return outliers > self.config.hold_frames or (consistent and outliers > support)

    def update_goal(self, goal_left_m: float) -> float:
        """Smooth the pure-pursuit goal's lateral offset (m, + left), with the same gain and
        a ``max_jump_goal_m`` gate (a jump is held over up to ``hold_frames`` frames, then
        taken as the new value); returns the tracked offset (m)."""
        cfg = self.config
        if not math.isfinite(goal_left_m):
            return self.goal_left_m
        if not math.isfinite(self.goal_left_m):
            self.goal_left_m = float(goal_left_m)
            self.goal_support, self.goal_candidate_m = 1, math.nan
            return self.goal_left_m
        if abs(goal_left_m - self.goal_left_m) > cfg.max_jump_goal_m:
            consistent = abs(goal_left_m - self.goal_candidate_m) <= cfg.max_jump_goal_m
            if not self._outvoted(self.goal_outliers_in_a_row + 1, self.goal_support,
                                  consistent):
                self.goal_outliers_in_a_row += 1
                self.goal_candidate_m = float(goal_left_m)
                return self.goal_left_m
            self.goal_left_m = float(goal_left_m)
            self.goal_support = 0
        else:
            self.goal_left_m += cfg.goal_smoothing * (goal_left_m - self.goal_left_m)
        self.goal_support += 1
        self.goal_outliers_in_a_row = 0
        self.goal_candidate_m = math.nan
        return self.goal_left_m

    def _hold(self, outlier: bool) -> TrackOutput:
        if math.isfinite(self.e_m) and self.held_frames < self.config.hold_frames:
            self.held_frames += 1
            return TrackOutput(self.psi_deg, self.e_m, TrackStatus.HELD, self.held_frames, outlier)
        self.psi_deg = self.e_m = self.goal_left_m = math.nan
        return TrackOutput(math.nan, math.nan, TrackStatus.LOST, self.held_frames, outlier)

    def update(
        self, psi_deg: float | None, e_m: float | None, no_crop: bool = False
    ) -> TrackOutput:
        """Feed one frame: its (ψ, e) or None when it failed; ``no_crop`` when it saw no crop."""
        cfg = self.config
        if psi_deg is None or e_m is None or not (math.isfinite(psi_deg) and math.isfinite(e_m)):
            self.no_crop_frames = self.no_crop_frames + 1 if no_crop else 0
            if self.tracked_once and self.no_crop_frames >= cfg.end_of_row_frames:
                self.psi_deg = self.e_m = self.goal_left_m = math.nan
                return TrackOutput(math.nan, math.nan, TrackStatus.END_OF_ROW,
                                   self.held_frames, False)
            return self._hold(False)
        self.no_crop_frames = 0
        if math.isfinite(self.e_m):
            jump = abs(e_m - self.e_m) > cfg.max_jump_e_m or abs(
                psi_deg - self.psi_deg) > cfg.max_jump_psi_deg
            consistent = (abs(e_m - self.candidate_e_m) <= cfg.max_jump_e_m
                          and abs(psi_deg - self.candidate_psi_deg) <= cfg.max_jump_psi_deg)
            if jump and not self._outvoted(self.outliers_in_a_row + 1, self.support,
                                           consistent):
                self.outliers_in_a_row += 1
                self.candidate_psi_deg, self.candidate_e_m = float(psi_deg), float(e_m)
                return self._hold(True)
            if jump:  # outvoted: the old track was wrong; restart on the new measurement
                self.psi_deg = self.e_m = math.nan
        self.outliers_in_a_row = 0
        self.held_frames = 0
        self.candidate_psi_deg = self.candidate_e_m = math.nan
        if math.isfinite(self.e_m):
            g = cfg.smoothing
            self.psi_deg += g * (psi_deg - self.psi_deg)
            self.e_m += g * (e_m - self.e_m)
            self.support += 1
        else:
            self.psi_deg, self.e_m = float(psi_deg), float(e_m)
            self.support = 1
        self.tracked_once = True
        return TrackOutput(self.psi_deg, self.e_m, TrackStatus.TRACKING, 0, False)
