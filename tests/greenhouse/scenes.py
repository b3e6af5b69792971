"""Small synthetic greenhouse benches for the tests: pots (cylinders with a rim and soil) with
height-field plants, seen top-down by a D435-like camera through cropsight.synth's renderer.

The bench is the ground plane z = 0; its slope and the camera misalignment are both a tilt
of the camera relative to the bench (what the measurement sees), applied as pitch and roll.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cropsight.camera import Frame, Intrinsics
from cropsight.synth import Scene, camera_pose, render_rgbd

POT_RADIUS_M = 0.05
POT_HEIGHT_M = 0.09
RIM_WIDTH_M = 0.006
SOIL_DROP_M = 0.012
CELL_M = 0.002
D435_NOISE_PER_M = 0.004

ALBEDO = {
    1: (0.45, 0.45, 0.45),
    2: (0.55, 0.25, 0.12),
    3: (0.18, 0.11, 0.06),
    4: (0.12, 0.42, 0.08),
}
NAMES = {0: "none", 1: "bench", 2: "pot", 3: "soil", 4: "plant"}


@dataclasses.dataclass(frozen=True)
class Pot:
    x_m: float
    y_m: float
    plant_height_m: float  # above the rim
    plant_radius_m: float = 0.045


@dataclasses.dataclass
class BenchRender:
    frame: Frame
    truth_m: np.ndarray  # (n_pots,) highest plant point above the rim
    pots: list[Pot]
    T_ground_camera: np.ndarray


def d435(width: int = 320, height: int = 240) -> Intrinsics:
    f = 385.0 * width / 640.0
    return Intrinsics(f, f, (width - 1) / 2, (height - 1) / 2, width, height)


def build_scene(pots: list[Pot], seed: int = 0, half_x_m: float = 0.75, half_y_m: float = 0.6):
    """Height-field scene and the GT plant heights above the rim (m)."""
    rng = np.random.default_rng(seed)
    x = np.arange(-half_x_m, half_x_m + 1e-9, CELL_M)
    y = np.arange(-half_y_m, half_y_m + 1e-9, CELL_M)
    X, Y = np.meshgrid(x, y)
    H = np.zeros(X.shape)
    lab = np.ones(X.shape, np.uint8)
    truth = []
    for p in pots:
        r = np.hypot(X - p.x_m, Y - p.y_m)
        inside = r <= POT_RADIUS_M
        rim = inside & (r > POT_RADIUS_M - RIM_WIDTH_M)
        H[inside] = POT_HEIGHT_M - SOIL_DROP_M
        lab[inside] = 3
        H[rim] = POT_HEIGHT_M
        lab[rim] = 2
        # plant: a dome with lobes (leaves), peak off-centre
        ang = np.arctan2(Y - p.y_m, X - p.x_m)
        lobes = 1.0 + 0.25 * np.cos(5 * ang + rng.uniform(0, 2 * np.pi))
        rr = r / (p.plant_radius_m * lobes)
        dome = np.clip(1.0 - rr**2, 0.0, None) ** 0.5  # rounded canopy
        bumps = 1.0 + 0.05 * np.sin(X * 180 + rng.uniform(0, 6)) * np.sin(
            Y * 160 + rng.uniform(0, 6)
        )
        plant = POT_HEIGHT_M + p.plant_height_m * dome * bumps / 1.05
        grow = (dome > 0.02) & (plant > H)
        H[grow] = plant[grow]
        lab[grow] = 4
        truth.append(float(plant[grow].max() - POT_HEIGHT_M) if grow.any() else 0.0)
    albedo = np.zeros(X.shape + (3,), np.float32)
    for k, rgb in ALBEDO.items():
        albedo[lab == k] = rgb
    z = np.zeros(X.shape, np.float32)
    scene = Scene(
        x0_m=float(x[0]),
        y0_m=float(y[0]),
        cell_m=CELL_M,
        height_m=H.astype(np.float32),
        albedo=albedo,
        labels=lab,
        instances=np.zeros(X.shape, np.int32),
        streak_weight=z,
        streak_angle_rad=z,
        detail_contrast=np.full(X.shape, 0.05, np.float32),
        class_names=NAMES,
        far_height_m=0.0,
        far_albedo=ALBEDO[1],
        far_label=1,
    )
    return scene, np.array(truth)


def render_bench(
    pots: list[Pot],
    *,
    tilt_x_deg: float = 0.0,
    tilt_y_deg: float = 0.0,
    camera_height_m: float = 0.8,
    intrinsics: Intrinsics | None = None,
    noise: bool = True,
    seed: int = 0,
    noise_correlation_px: float = 0.0,
    noise_seed: int | None = None,
) -> BenchRender:
    """Render a bench with ``pots``; tilts (deg) = bench slope + camera misalignment.

    Depth noise σ = c·z², spatially correlated with a Gaussian ρ(r) = exp(−r²/2ℓ²) of
    ``noise_correlation_px`` = ℓ (white noise blurred by a Gaussian of ℓ/√2, rescaled to
    unit variance; 0 = independent pixels as an ideal sensor); ``noise_seed`` draws
    another noise realisation of the same scene (default ``seed``)."""
    cam = intrinsics or d435()
    scene, truth = build_scene(pots, seed)
    T = camera_pose((0.0, 0.0, camera_height_m), 90.0)
    ax, ay = np.radians(tilt_x_deg), np.radians(tilt_y_deg)
    Ry = np.array([[np.cos(ax), 0, np.sin(ax)], [0, 1, 0], [-np.sin(ax), 0, np.cos(ax)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(ay), -np.sin(ay)], [0, np.sin(ay), np.cos(ay)]])
    T[:3, :3] = Ry @ Rx @ T[:3, :3]

    def noisy(depth, view, rng):
        if noise_seed is not None:
            rng = np.random.default_rng(noise_seed)
        unit = rng.normal(0.0, 1.0, depth.shape)
        if noise_correlation_px > 0.0:
            from scipy.ndimage import gaussian_filter

            unit = gaussian_filter(unit, noise_correlation_px / np.sqrt(2.0))
            unit /= unit.std()
        return (depth + unit * D435_NOISE_PER_M * depth**2).astype(np.float32)

    r = render_rgbd(scene, cam, T, seed=seed, depth_model=noisy if noise else None)
    frame = r.to_frame()
    frame = Frame(t_s=0.0, camera=cam, color=frame.color, depth=frame.depth)
    return BenchRender(frame, truth, pots, T)


def grid_pots(n_x: int, n_y: int, spacing_m: float, heights_m: np.ndarray) -> list[Pot]:
    xs = (np.arange(n_x) - (n_x - 1) / 2) * spacing_m
    ys = (np.arange(n_y) - (n_y - 1) / 2) * spacing_m
    pts = [(x, y) for y in ys for x in xs]
    return [Pot(x, y, float(h)) for (x, y), h in zip(pts, heights_m, strict=True)]
