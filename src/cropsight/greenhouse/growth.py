"""Growth over days: pots matched across dates by position (a global shift registered first,
then Hungarian assignment, gated by distance and by canopy shrinkage), per-pot height
series, growth rate per day (σ-weighted least squares; dates where the plant was cut by the
image border left out), CSV and a plot PNG, and a flag on pots growing significantly
below their neighbours (possible water stress)."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from cropsight.errors import InputError
from cropsight.greenhouse.config import GrowthConfig
from cropsight.greenhouse.result import GreenhouseResult

__all__ = [
    "PotTrack",
    "GrowthTable",
    "track_growth",
    "register_shift",
    "write_growth_csv",
    "growth_plot",
]

_SECONDS_PER_DAY = 86400.0
_PLOT_SIZE_PX = (900, 520)
_PLOT_MARGIN_PX = 60


@dataclasses.dataclass
class PotTrack:
    """One pot over the dates: ``t_s`` (N,), ``height_m`` (N,), ``sigma_m`` (N,),
    ``touches_border`` (N,) cut by the image border that date; last position on the bench
    (m) and in the image (px), last canopy ``area_m2``; ``rate_m_per_day`` and
    ``rate_sigma_m_per_day`` from the uncut dates; ``stressed`` flag (never on a track
    without a rate). ``shift`` the registration (m or px) applied to its last position."""

    id: int
    t_s: list[float]
    height_m: list[float]
    sigma_m: list[float]
    x_m: float
    y_m: float
    rate_m_per_day: float = float("nan")
    rate_sigma_m_per_day: float = float("nan")
    stressed: bool = False
    u_px: float = float("nan")
    v_px: float = float("nan")
    touches_border: list[bool] = dataclasses.field(default_factory=list)
    area_m2: float = float("nan")
    shift: tuple[float, float] = (0.0, 0.0)

    @property
    def truncated(self) -> bool:
        """Cut by the image border on some date (those dates carry no rate)."""
        return any(self.touches_border)


@dataclasses.dataclass
class GrowthTable:
    """All tracks, the dates (s) of the frames and the global shift registered at each date
    (m or px, in the matching space; (0, 0) at the first)."""

    tracks: list[PotTrack]
    dates_s: list[float]
    shifts: list[tuple[float, float]] = dataclasses.field(default_factory=list)


#: smallest height σ a rate fit weights with, m
_MIN_SIGMA_M = 1e-6


def _rate(t_s: np.ndarray, h: np.ndarray, s: np.ndarray) -> tuple[float, float]:
    """σ-weighted straight line through (t, h): slope (m/day) and its σ, the formal σ scaled
    by √(χ²/dof) when the heights scatter more than their σ says (jumps between dates)."""
    t = (t_s - t_s[0]) / _SECONDS_PER_DAY
    w = 1.0 / np.maximum(s, _MIN_SIGMA_M) ** 2
    A = np.stack([np.ones_like(t), t], axis=1)
    N = A.T @ (A * w[:, None])
    if abs(np.linalg.det(N)) < 1e-12:
        return float("nan"), float("nan")
    cov = np.linalg.inv(N)
    coef = cov @ (A.T @ (w * h))
    dof = t.size - 2
    scale = 1.0
    if dof > 0:
        chi2 = float(np.sum(w * (h - A @ coef) ** 2))
        scale = max(1.0, chi2 / dof)
    return float(coef[1]), float(np.sqrt(cov[1, 1] * scale))


def register_shift(P: np.ndarray, Q: np.ndarray, gate: float, max_shift: float
                   ) -> tuple[float, float]:
    """Global translation s (same unit as the points) with P − s ≈ Q for most points: each
    pairwise difference P_i − Q_j within ``max_shift`` is a candidate, scored by how many
    P_i − s lie within half the ``gate`` of some Q_j; the best candidate (the smallest on a
    tie: a regular grid of pots repeats at its spacing) is refined to the median
    difference of those pairs. (0, 0) when no candidate beats no shift."""
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    P, Q = P[np.isfinite(P).all(axis=1)], Q[np.isfinite(Q).all(axis=1)]
    if P.shape[0] == 0 or Q.shape[0] == 0:
        return 0.0, 0.0
    diff = (P[:, None] - Q[None]).reshape(-1, 2)
    cand = diff[np.hypot(diff[:, 0], diff[:, 1]) <= max_shift]
    cand = np.vstack([np.zeros((1, 2)), cand])
    half = 0.5 * gate
    # (C, n, m) distances of each shifted P_i to each Q_j
    d = np.linalg.norm(P[None, :, None] - cand[:, None, None] - Q[None, None], axis=3)
    near = d.min(axis=2) <= half
    score = near.sum(axis=1)
    best = np.flatnonzero(score == score.max())
    c = int(best[np.argmin(np.hypot(cand[best, 0], cand[best, 1]))])
    if c == 0 or score[c] <= score[0]:
        return 0.0, 0.0
    j = d[c].argmin(axis=1)
    inl = near[c]
    return tuple(float(v) for v in np.median(P[inl] - Q[j[inl]], axis=0))


def track_growth(results: list[GreenhouseResult], config: GrowthConfig | None = None
                 ) -> GrowthTable:
    """Match the plants of successive results (ordered by ``t_s``) by bench position, or
    by image centroid (``match_in='image'``, a fixed camera)."""
    config = config or GrowthConfig()
    if not results:
        raise InputError("track_growth needs at least one result")
    results = sorted(results, key=lambda r: r.t_s)
    image = config.match_in == "image"
    gate = config.max_match_distance_px if image else config.max_match_distance_m
    max_shift = config.max_shift_px if image else config.max_shift_m
    tracks: list[PotTrack] = []
    shifts: list[tuple[float, float]] = []
    total = np.zeros(2)  # shift of the current date against the first, accumulated
    for res in results:
        plants = list(res.plants) if res.ok else []
        if not plants:
            shifts.append(tuple(total))
            continue
        P = np.array([[p.u_px, p.v_px] if image else [p.x_m, p.y_m] for p in plants], float)
        assigned = set()
        if tracks:
            # positions of the tracks in the current date's coordinates, as last seen
            Q = np.array([[t.u_px, t.v_px] if image else [t.x_m, t.y_m] for t in tracks])
            Q = Q + (total - np.array([t.shift for t in tracks]))
            step = (register_shift(P, Q, gate, max_shift) if config.register_shift
                    else (0.0, 0.0))
            total = total + np.asarray(step)
            Q = Q + np.asarray(step)
            D = np.linalg.norm(P[:, None] - Q[None], axis=2)
            area_new = np.array([p.area_m2 for p in plants])[:, None]
            area_old = np.array([t.area_m2 for t in tracks])[None]
            with np.errstate(invalid="ignore"):
                shrunk = area_new < config.min_area_ratio * area_old
            D = np.where(np.isfinite(D) & ~shrunk, D, np.inf)
            rows, cols = linear_sum_assignment(np.minimum(D, 1e9))
            for i, j in zip(rows, cols, strict=True):
                if D[i, j] <= gate:
                    _extend(tracks[j], plants[i], res.t_s, total)
                    assigned.add(i)
        shifts.append(tuple(float(v) for v in total))
        for i, p in enumerate(plants):
            if i not in assigned:
                tr = PotTrack(len(tracks) + 1, [], [], [], p.x_m, p.y_m)
                _extend(tr, p, res.t_s, total)
                tracks.append(tr)
    for tr in tracks:
        uncut = ~np.array(tr.touches_border, bool)
        if np.count_nonzero(uncut) >= config.min_dates_count:
            tr.rate_m_per_day, tr.rate_sigma_m_per_day = _rate(
                np.array(tr.t_s)[uncut], np.array(tr.height_m)[uncut],
                np.array(tr.sigma_m)[uncut])
    rated = [t for t in tracks if np.isfinite(t.rate_m_per_day)]  # from uncut dates
    if len(rated) > 1:
        XY = np.array([[t.x_m, t.y_m] for t in rated])
        rates = np.array([t.rate_m_per_day for t in rated])
        D = np.linalg.norm(XY[:, None] - XY[None], axis=2)
        np.fill_diagonal(D, np.inf)
        k = min(config.neighbours_count, len(rated) - 1)
        nb = np.argsort(D, axis=1)[:, :k]
        ref = np.median(rates[nb], axis=1)
        sig = np.array([t.rate_sigma_m_per_day for t in rated])
        significant = (ref - rates) > config.stress_sigmas * sig
        enough = np.array([len(t.t_s) - sum(t.touches_border) for t in rated]) >= (
            config.stress_min_dates_count)
        stressed = (ref > 0) & (rates < config.stress_ratio * ref) & significant & enough
        for t, s in zip(rated, stressed, strict=True):
            t.stressed = bool(s)
    return GrowthTable(tracks, [r.t_s for r in results], shifts)


def _extend(track: PotTrack, plant, t_s: float, shift: np.ndarray) -> None:
    """Append one date's measurement of ``plant`` to ``track``."""
    track.t_s.append(t_s)
    track.height_m.append(plant.height_m)
    track.sigma_m.append(plant.height_sigma_m)
    track.touches_border.append(bool(plant.touches_border))
    track.x_m, track.y_m, track.u_px, track.v_px = plant.x_m, plant.y_m, plant.u_px, plant.v_px
    track.area_m2 = plant.area_m2
    track.shift = (float(shift[0]), float(shift[1]))


def write_growth_csv(table: GrowthTable, path: str | Path) -> Path:
    """One row per pot and date: pot_id, t_s, height_m, height_sigma_m, x_m, y_m,
    rate_m_per_day, rate_sigma_m_per_day, stressed, touches_border (that date's plant cut
    by the image border: not in the rate)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["pot_id", "t_s", "height_m", "height_sigma_m", "x_m", "y_m",
                    "rate_m_per_day", "rate_sigma_m_per_day", "stressed", "touches_border"])
        for tr in table.tracks:
            for t, h, s, cut in zip(tr.t_s, tr.height_m, tr.sigma_m, tr.touches_border,
                                    strict=True):
                w.writerow([tr.id, f"{t:.3f}", f"{h:.5f}", f"{s:.5f}", f"{tr.x_m:.4f}",
                            f"{tr.y_m:.4f}", f"{tr.rate_m_per_day:.6f}",
                            f"{tr.rate_sigma_m_per_day:.6f}", int(tr.stressed), int(cut)])
    return path


def growth_plot(table: GrowthTable, path: str | Path | None = None) -> np.ndarray:
    """Height (mm) over days, one polyline per pot (red: flagged, grey: no rate), dates cut
    by the image border as hollow circles, as an RGB image; written as PNG when ``path``
    is given."""
    wid, hgt = _PLOT_SIZE_PX
    m = _PLOT_MARGIN_PX
    img = np.full((hgt, wid, 3), 255, np.uint8)
    t0 = min(table.dates_s) if table.dates_s else 0.0
    days = [(t - t0) / _SECONDS_PER_DAY for t in table.dates_s] or [0.0]
    d_max = max(max(days), 1e-6)
    hs = [h for tr in table.tracks for h in tr.height_m if np.isfinite(h)]
    h_max = max(max(hs) * 1000.0, 1.0) if hs else 1.0

    def px(day: float, h_mm: float) -> tuple[int, int]:
        return (int(m + day / d_max * (wid - 2 * m)), int(hgt - m - h_mm / h_max * (hgt - 2 * m)))

    cv2.line(img, (m, hgt - m), (wid - m, hgt - m), (0, 0, 0), 1)
    cv2.line(img, (m, hgt - m), (m, m), (0, 0, 0), 1)
    cv2.putText(img, "days", (wid // 2, hgt - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    cv2.putText(img, f"height (mm), max {h_max:.0f}", (5, m - 20), cv2.FONT_HERSHEY_SIMPLEX,
                0.5, (0, 0, 0), 1)
    for d in days:
        x, _ = px(d, 0.0)
        cv2.putText(img, f"{d:.1f}", (x - 10, hgt - m + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (0, 0, 0), 1)
    for tr in table.tracks:
        pts = np.array([px((t - t0) / _SECONDS_PER_DAY, h * 1000.0)
                        for t, h in zip(tr.t_s, tr.height_m, strict=True)], np.int32)
        colour = ((220, 30, 30) if tr.stressed else (40, 140, 40)
                  if np.isfinite(tr.rate_m_per_day) else (170, 170, 170))
        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, colour, 1, cv2.LINE_AA)
        for p, cut in zip(pts, tr.touches_border, strict=True):
            cv2.circle(img, tuple(int(v) for v in p), 3 if cut else 2, colour, 1 if cut else -1)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    return img
