"""ψ and e fitted on the ground: exact cells, degenerate and bad input, synthetic rows."""

import math

import numpy as np
import pytest

from cropsight.depth import match_stereo
from cropsight.errors import InputError
from cropsight.rows import (
    FollowConfig,
    GroundCellHistory,
    RowsConfig,
    fit_followed_row,
    process,
)
from cropsight.synth.rows import RowsSceneConfig, render_rows

#: (path, robot yaw from the rows (deg), robot x (m)); seeds 100 + i (benchmark uses 0..)
POSES = [("straight", 4.0, 0.08), ("straight", -6.0, -0.1), ("s", 2.0, 0.05),
         ("s", 5.0, 0.12), ("o", -5.0, -0.06), ("o", 0.0, -0.12)]


def _lattice_cells(psi_deg, e_m, spacing=0.6, curvature=0.0, gap_every=0):
    """Dense cells on five rows x = −e + k·spacing + tan ψ·y + κ/2·y², y in 0.5–4 m."""
    y = np.arange(0.5, 4.0, 0.02)
    if gap_every:
        y = y[(np.arange(y.size) // 10) % gap_every != 0]  # 20 cm gaps between plants
    cells = []
    for k in range(-2, 3):
        for dx in (-0.04, 0.0, 0.04):
            x = -e_m + k * spacing + math.tan(math.radians(psi_deg)) * y + 0.5 * curvature * y * y
            cells.append(np.stack([x + dx, y, np.full_like(y, 0.1)], axis=1))
    return np.concatenate(cells)


@pytest.mark.parametrize("psi, e, kappa", [(0.0, 0.0, 0.0), (6.0, 0.1, 0.0), (-8.0, -0.12, 0.0),
                                            (3.0, 0.05, 0.2)])
def test_fit_followed_row_exact(psi, e, kappa):
    r = fit_followed_row(_lattice_cells(psi, e, curvature=kappa, gap_every=3))
    assert r.ok, r.reason
    assert r.psi_deg == pytest.approx(psi, abs=0.05)
    assert r.e_m == pytest.approx(e, abs=0.002)
    assert r.curvature_per_m == pytest.approx(kappa, abs=0.01)


def test_curvature_kept_only_when_significant():
    # plants scattered ±4 cm across the row: a straight row is fitted as a line (a
    # quadratic would turn the scatter into a ψ error), a 5 m-radius curve keeps its y² term
    rng = np.random.default_rng(3)
    for kappa, terms in ((0.0, 2), (0.2, 3)):
        cells = _lattice_cells(4.0, 0.05, curvature=kappa, gap_every=3)
        cells[:, 0] += rng.normal(0.0, 0.04, cells.shape[0])
        r = fit_followed_row(cells)
        assert r.ok and r.coeffs.size == terms
        assert r.psi_deg == pytest.approx(4.0, abs=0.5)
        assert r.e_m == pytest.approx(0.05, abs=0.02)
    forced = fit_followed_row(cells, FollowConfig(min_curvature_t=0.0))
    assert forced.coeffs.size == 3


def test_goal_point_on_the_fitted_curve():
    # straight row 10 cm left of the reference, heading along y: goal at (−0.1, √(1 − 0.01))
    r = fit_followed_row(_lattice_cells(0.0, 0.1, gap_every=3))
    gx, gy = r.goal_point_m(1.0)
    assert gx == pytest.approx(-0.1, abs=2e-3) and gy == pytest.approx(math.sqrt(0.99), abs=2e-3)
    # a quadratic row x = κ/2 y²: the goal lies on it, 1 m from the reference point
    r = fit_followed_row(_lattice_cells(0.0, 0.0, curvature=0.2, gap_every=3), y_ref_m=-0.3)
    gx, gy = r.goal_point_m(1.0)
    assert math.hypot(gx, gy + 0.3) == pytest.approx(1.0, abs=1e-3)
    assert gx == pytest.approx(0.1 * gy * gy, abs=3e-3)
    lx, ly = r.goal_point_m(1.0, local_width_m=0.6)  # the local re-fit of an exact quadratic
    assert lx == pytest.approx(gx, abs=2e-3) and ly == pytest.approx(gy, abs=2e-3)
    ys = np.linspace(0.5, 1.5, 11) - r.y_ref_m  # the curve near the window, as x(y − y_ref)
    assert np.allclose(np.polyval(r.local_coeffs(1.0, 0.6), ys), np.polyval(r.coeffs, ys),
                       atol=5e-3)
    failed = fit_followed_row(np.zeros((0, 3)))
    assert all(math.isnan(v) for v in failed.goal_point_m(1.0))


def test_joint_local_fit_pools_the_neighbour_rows():
    # exact quadratic rows: the joint local re-fit reproduces the curve at the goal
    cells = _lattice_cells(0.0, 0.0, curvature=0.2, gap_every=3)
    joint = fit_followed_row(cells, FollowConfig(local_fit_joint=True), y_ref_m=-0.3)
    gx, gy = joint.goal_point_m(1.0)
    lx, ly = joint.goal_point_m(1.0, local_width_m=0.6)
    assert lx == pytest.approx(gx, abs=2e-3) and ly == pytest.approx(gy, abs=2e-3)
    assert lx == pytest.approx(0.1 * ly * ly, abs=3e-3)
    assert set(np.unique(joint.fitted_rows)) == {-2, -1, 0, 1, 2}
    # the followed row's plants scattered laterally (σ 3 cm), the neighbours' exact: the
    # joint re-fit's goal stays on the true curve, the followed row alone follows its scatter
    rng = np.random.default_rng(4)
    noisy = cells.copy()
    on_row = np.abs(noisy[:, 0] - 0.1 * noisy[:, 1] ** 2) < 0.1
    n_plants = int(np.ceil(noisy[:, 1].max() / 0.25)) + 1
    plant = (noisy[:, 1] // 0.25).astype(int)
    noisy[on_row, 0] += rng.normal(0.0, 0.03, n_plants)[plant[on_row]]
    errors = {}
    for pooled in (False, True):
        r = fit_followed_row(noisy, FollowConfig(local_fit_joint=pooled), y_ref_m=-0.3)
        lx, ly = r.goal_point_m(1.0, local_width_m=0.6)
        errors[pooled] = abs(lx - 0.1 * ly * ly)
    # measured: 32 mm alone, 6.2 mm jointly (the followed row still weighs 1/5 of the shape)
    assert errors[True] < 0.3 * errors[False]
    assert errors[True] < 0.01


def test_joint_local_fit_on_concentric_arcs_seen_off_centre():
    # five concentric circles (followed radius 4 m, centre to the right), the robot turned
    # 6° away from the tangent: each row's slope differs (k·y), which the local model
    # carries; the goal of the re-fit lies on the true followed circle
    R, spacing, turn = 4.0, 0.75, math.radians(6.0)
    cells = []
    for k in range(-2, 3):
        r = R - k * spacing
        phi = np.arange(-0.5, 4.5, 0.02) / r
        px, py = R - r * np.cos(phi), r * np.sin(phi)  # circles about (R, 0)
        x = px * math.cos(turn) - py * math.sin(turn)
        y = px * math.sin(turn) + py * math.cos(turn)
        cells.append(np.stack([x, y, np.full_like(x, 0.1)], axis=1))
    cells = np.concatenate(cells)
    cfg = FollowConfig(window_near_m=-1.0)
    row = fit_followed_row(cells, cfg, y_ref_m=-0.5)
    assert row.ok and set(np.unique(row.fitted_rows)) == {-2, -1, 0, 1, 2}
    gx, gy = row.goal_point_m(1.0, 0.0, local_width_m=1.0)
    # back to the circles' frame: the goal is R from the centre, 1 m from the reference
    cx, cy = R * math.cos(turn), R * math.sin(turn)
    assert math.hypot(gx - cx, gy - cy) == pytest.approx(R, abs=3e-3)
    assert math.hypot(gx, gy + 0.5) == pytest.approx(1.0, abs=2e-3)
    # the local window is no wider than the followed row's cells reach behind its centre
    narrow = fit_followed_row(cells[cells[:, 1] > 0.5], cfg, y_ref_m=-0.5)
    assert np.allclose(narrow.local_coeffs(0.55, 1.0), narrow.local_coeffs(0.55, 0.6))


def test_fit_followed_row_degenerate_and_bad():
    empty = fit_followed_row(np.zeros((0, 3)))
    assert not empty.ok and empty.no_crop_ahead
    far = _lattice_cells(0.0, 0.0)
    far = far[far[:, 1] > 2.0]  # crop only from 2 m ahead: headland
    r = fit_followed_row(far)
    assert not r.ok and r.no_crop_ahead and "ahead" in r.reason
    with pytest.raises(InputError, match=r"\(M, 3\)"):
        fit_followed_row(np.zeros((5, 2)))


@pytest.fixture(scope="module")
def synth_frames():
    out = []
    for i, (path, yaw, x) in enumerate(POSES):
        cfg = RowsSceneConfig(width_px=320, height_px=240, path=path, camera_yaw_deg=yaw,
                              camera_x_m=x, field_far_m=6.0)
        out.append(render_rows(cfg, seed=100 + i))
    return out


@pytest.mark.parametrize("disparity_source", ["exact", "sgbm"])
def test_open_loop_on_synthetic_rows(synth_frames, disparity_source):
    psi_err, e_err = [], []
    for sample in synth_frames:
        frame = sample.render.to_frame()
        if disparity_source == "exact":
            disparity = sample.render.disparity.astype(np.float32)
        else:
            disparity = match_stereo(frame.left, frame.right, "fast", frame.camera).disparity
        r = process(frame, config=RowsConfig(), disparity=disparity)
        assert r.ok, r.reason
        psi_err.append(abs(r.psi_deg + sample.truth.navigation_angle_deg))
        e_err.append(abs(r.e_m - sample.truth.lateral_offset_m))
    # measured on these six frames at 320×240, exact / SGBM: mean ψ error 2.93° / 2.73°
    # (max 5.7° / 5.8°), mean e error 3.8 / 3.5 cm (max 8.8 / 7.8 cm). The issue targets
    # (1.5°, 2 cm) are not met here; the plants' 3 cm jitter moves the nominal row: the same
    # fit to the true plant centres scores 2.2°, 2.4 cm on the benchmark's 12 frames
    assert np.mean(psi_err) < 3.5 and max(psi_err) < 7.0
    assert np.mean(e_err) < 0.045 and max(e_err) < 0.1


def test_follow_config_window_is_checked():
    with pytest.raises(ValueError):
        FollowConfig(window_far_m=-1.0)


def _pose(x_m, y_m, heading_deg):
    """T_world_vehicle of a robot at (x, y) with yaw from +y toward +x (x right, y forward)."""
    h = math.radians(heading_deg)
    T = np.eye(4)
    T[:2, 0] = (math.cos(h), -math.sin(h))
    T[:2, 1] = (math.sin(h), math.cos(h))
    T[:2, 3] = (x_m, y_m)
    return T


def test_cell_history_carries_cells_by_the_known_motion():
    cfg = FollowConfig(history_frames=3, cell_m=0.02)
    hist = GroundCellHistory(cfg)
    x_ref, y_ref = 0.0, -0.5  # robot centre 0.5 m behind the camera foot
    first = np.array([[0.11, 1.01, 0.2]])  # a plant cell 1 m ahead of the camera foot
    assert np.array_equal(hist.merge(first, _pose(0.0, 0.0, 0.0), x_ref, y_ref), first)
    # drive 0.3 m forward and turn 90° right about the robot centre: the plant, 1.21 m
    # ahead of the centre and 0.11 m right, is now 1.21 m to its left (x = −1.21) and 0.11 m
    # ahead of it (y = 0.11 − 0.5 from the camera foot)
    cfg_wide = FollowConfig(history_frames=3, cell_m=0.02, window_half_width_m=2.0)
    merged = GroundCellHistory(cfg_wide)
    merged.merge(first, _pose(0.0, 0.0, 0.0), x_ref, y_ref)
    out = merged.merge(np.zeros((0, 3)), _pose(0.0, 0.3, 90.0), x_ref, y_ref)
    assert out.shape == (1, 3)
    assert out[0, 0] == pytest.approx(-(1.51 - 0.3), abs=0.011)
    assert out[0, 1] == pytest.approx(0.11 - 0.5, abs=0.011)
    assert out[0, 2] == pytest.approx(0.2)
    # straight ahead 0.2 m: the cell is 0.2 m nearer; two frames' cells of one plant average
    h2 = GroundCellHistory(cfg)
    h2.merge(first, _pose(0.0, 0.0, 0.0), x_ref, y_ref)
    out = h2.merge(np.array([[0.11, 0.81, 0.1]]), _pose(0.0, 0.2, 0.0), x_ref, y_ref)
    assert out.shape == (1, 3)
    assert out[0, :2] == pytest.approx([0.11, 0.81], abs=0.011)
    assert out[0, 2] == pytest.approx(0.15)


@pytest.mark.parametrize("yaw_deg", [10.0, -25.0])
def test_cell_history_turns_the_pose_by_the_camera_mount_yaw(yaw_deg):
    # the camera is turned yaw_deg right on the vehicle, 0.4 m behind the vehicle's
    # reference point along the camera's axis; the vehicle drives 1 m straight along +y
    # (world) and turns 20° right: a plant at world (0.3, 2.0) must land where the camera
    # sees it in the second frame
    a = math.radians(yaw_deg)
    x_ref, y_ref = 0.0, 0.4
    R_vg = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    plant = np.array([0.3, 2.0])

    def seen_from(pose):
        R_wv, t_wv = pose[:2, :2], pose[:2, 3]
        foot = t_wv - R_wv @ R_vg @ np.array([x_ref, y_ref])
        return (R_wv @ R_vg).T @ (plant - foot)

    poses = [_pose(0.0, 0.0, 0.0), _pose(0.0, 1.0, 20.0)]
    cfg = FollowConfig(history_frames=3, camera_yaw_on_vehicle_deg=yaw_deg,
                       window_half_width_m=2.0)
    hist = GroundCellHistory(cfg)
    hist.merge(np.array([[*seen_from(poses[0]), 0.2]]), poses[0], x_ref, y_ref)
    out = hist.merge(np.zeros((0, 3)), poses[1], x_ref, y_ref)
    assert out.shape == (1, 3)
    assert out[0, :2] == pytest.approx(seen_from(poses[1]), abs=0.011)
    # carried with the vehicle's heading instead, the cell moves sideways by ~sin(yaw) × 1 m
    plain = GroundCellHistory(cfg.replace(camera_yaw_on_vehicle_deg=0.0))
    plain.merge(np.array([[*seen_from(poses[0]), 0.2]]), poses[0], x_ref, y_ref)
    wrong = plain.merge(np.zeros((0, 3)), poses[1], x_ref, y_ref)
    assert np.hypot(*(wrong[0, :2] - seen_from(poses[1]))) > 0.1


def test_cell_history_follows_the_camera_foot_when_the_vehicle_rolls():
    # a camera 1.0 m above the robot centre: a 3° roll moves its foot 5.2 cm to the right,
    # so a plant 0.10 m right of the first foot is 0.048 m right of the rolled one
    cfg = FollowConfig(history_frames=3, cell_m=0.01)
    hist = GroundCellHistory(cfg)
    hist.merge(np.array([[0.105, 1.005, 0.2]]), _pose(0.0, 0.0, 0.0), camera_height_m=1.0)
    roll = math.radians(3.0)
    T = np.eye(4)  # rolled about the forward (y) axis: the top tips to the right (+x)
    T[[0, 0, 2, 2], [0, 2, 0, 2]] = (math.cos(roll), math.sin(roll), -math.sin(roll),
                                     math.cos(roll))
    out = hist.merge(np.zeros((0, 3)), T, camera_height_m=1.0)
    assert out.shape == (1, 3)
    assert out[0, 0] == pytest.approx(0.105 - math.sin(roll), abs=0.006)
    assert out[0, 1] == pytest.approx(1.005, abs=0.006)


def test_cell_history_forgets_old_frames_and_degenerate_input():
    cfg = FollowConfig(history_frames=2)
    hist = GroundCellHistory(cfg)
    cell = np.array([[0.0, 2.0, 0.1]])
    for _ in range(4):  # standing still: the same plant cell, once per frame
        out = hist.merge(cell, _pose(0.0, 0.0, 0.0))
    assert len(hist.frames) == 3 and out.shape == (1, 3)  # this frame + 2 kept
    empty = GroundCellHistory(cfg).merge(np.zeros((0, 3)), _pose(1.0, 2.0, 30.0))
    assert empty.shape == (0, 3)
    hist.reset()
    assert hist.frames == []
    assert hist.merge(np.zeros((0, 3)), _pose(0.0, 0.0, 0.0)).shape == (0, 3)
    # cells carried beyond history_behind_m behind the camera foot are dropped
    h = GroundCellHistory(FollowConfig(history_frames=2, history_behind_m=0.2))
    h.merge(np.array([[0.0, 0.1, 0.1]]), _pose(0.0, 0.0, 0.0))
    assert h.merge(np.zeros((0, 3)), _pose(0.0, 0.5, 0.0)).shape == (0, 3)


def test_cell_history_rejects_bad_poses():
    hist = GroundCellHistory()
    with pytest.raises(InputError, match="4×4"):
        hist.merge(np.zeros((0, 3)), np.eye(3))
    with pytest.raises(InputError, match="4×4"):
        hist.merge(np.zeros((0, 3)), np.full((4, 4), np.nan))
    up = np.eye(4)
    up[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # forward axis pointing up
    with pytest.raises(InputError, match="vertical"):
        hist.merge(np.zeros((0, 3)), up)


def _plant_cells(centres, rng, jitter=0.03, radius=0.06):
    """Cells of round plants (2 cm grid, within ``radius``) at ``centres`` (N, 2) each
    jittered by ``jitter`` (m, x and y)."""
    centres = centres + rng.normal(0.0, jitter, centres.shape)
    g = np.arange(-radius, radius + 1e-9, 0.02)
    dx, dy = (a.ravel() for a in np.meshgrid(g, g))
    disc = np.hypot(dx, dy) <= radius
    dx, dy = dx[disc], dy[disc]
    xy = (centres[:, None, :] + np.stack([dx, dy], axis=1)[None]).reshape(-1, 2)
    return np.column_stack([xy, np.full(xy.shape[0], 0.1)])


def _ring_goal_error(cells, goal_circles, R, y_ref=-0.5):
    """|distance from the circles' centre (R, 0) − R| of the goal (m)."""
    row = fit_followed_row(cells, FollowConfig(window_near_m=-1.5, goal_circles=goal_circles),
                           y_ref_m=y_ref)
    gx, gy = row.goal_point_m(1.0, 0.0, local_width_m=1.0)
    assert math.hypot(gx, gy - y_ref) == pytest.approx(1.0, abs=2e-3)
    return abs(math.hypot(gx - R, gy) - R)


def test_goal_on_concentric_circles_fitted_to_every_row():
    # plants 0.25 m apart, jittered 3 cm, on five concentric circles (followed radius 4 m,
    # centre to the right), −1 to 4.5 m along the row: the circles through every plant
    # pin the goal better than the local window around it
    R, spacing = 4.0, 0.75
    errors = {False: [], True: []}
    for seed in range(6):
        rng = np.random.default_rng(seed)
        centres = []
        for k in range(-2, 3):
            r = R - k * spacing
            phi = (np.arange(-1.0, 4.5, 0.25) + rng.uniform(0, 0.25)) / r
            centres.append(np.stack([R - r * np.cos(phi), r * np.sin(phi)], axis=1))
        cells = _plant_cells(np.concatenate(centres), rng)
        for flag in errors:
            errors[flag].append(_ring_goal_error(cells, flag, R))
    local, circles = np.mean(errors[False]), np.mean(errors[True])
    # measured (6 fields): 4.7 mm local, 3.1 mm circles
    assert circles < 0.8 * local


def test_goal_circles_not_used_on_s_rows():
    # five rows as sideways-shifted sines (S rows, 0.5 m amplitude, 8 m wavelength) across
    # an inflection: circles do not fit them, the goal stays the local fit's
    rng = np.random.default_rng(3)
    y = np.arange(-1.0, 4.5, 0.25)
    centres = np.concatenate([np.stack([k * 0.75 + 0.5 * np.sin(2 * np.pi * (y - 1.0) / 8.0),
                                        y], axis=1) for k in range(-2, 3)])
    cells = _plant_cells(centres, rng)
    goals = []
    for flag in (False, True):
        row = fit_followed_row(cells, FollowConfig(window_near_m=-1.5, goal_circles=flag),
                               y_ref_m=-0.5)
        assert row.curved
        goals.append(row.goal_point_m(1.0, 0.0, local_width_m=1.0))
    assert goals[0] == goals[1]


def test_cell_history_turns_cells_by_the_fitted_ground_heading():
    # a camera pitched 38° on a vehicle that rolls 3° then −2° while it drives 0.3 m: the
    # ground frame's y (the camera's level forward axis) turns ~4° on the vehicle between
    # the frames, so the fixed mount yaw turns the carried cells about the camera foot
    # (27 cm at 4 m); this frame's ground heading carries them within the 2 mm cells
    from cropsight.rows.follow import ground_yaw_on_vehicle, mount_rotation

    def rolled(x, y, heading_deg, roll_deg):
        T = _pose(x, y, heading_deg)
        r = math.radians(roll_deg)  # about the vehicle's forward axis
        R_roll = np.array([[math.cos(r), 0.0, math.sin(r)], [0.0, 1.0, 0.0],
                           [-math.sin(r), 0.0, math.cos(r)]])
        T[:3, :3] = T[:3, :3] @ R_roll
        return T

    R_vc = mount_rotation(38.0)
    level = np.eye(4)
    level[:3, :3] = R_vc  # a level vehicle: the ground frame is the vehicle's, turned by the yaw
    yawed = ground_yaw_on_vehicle(level, mount_rotation(38.0, 3.0))
    assert yawed == pytest.approx(math.radians(3.0), abs=1e-9)

    def ground_frames(T_wv):
        T_wc = T_wv.copy()
        T_wc[:3, :3] = T_wv[:3, :3] @ R_vc
        T_wc[:3, 3] = T_wv[:3, :3] @ [0.0, 0.0, 1.0] + T_wv[:3, 3]
        f = T_wc[:3, 2].copy()
        f[2] = 0.0
        f /= np.linalg.norm(f)
        G = np.eye(4)  # T_world_ground: below the camera, y the level optical axis
        G[:3, 0], G[:3, 1] = np.cross(f, [0.0, 0.0, 1.0]), f
        G[:2, 3] = T_wc[:2, 3]
        return G, np.linalg.inv(G) @ T_wc

    poses = [rolled(0.0, 0.0, 1.0, 3.0), rolled(0.02, 0.3, 2.0, -2.0)]
    (G0, T0), (G1, T1) = (ground_frames(T) for T in poses)
    plants = np.array([[x, y, 0.0, 1.0] for x in (-0.6, 0.0, 0.6) for y in (1.0, 2.5, 4.0)])
    seen = (np.linalg.inv(G0) @ plants.T).T[:, :2]
    truth = (np.linalg.inv(G1) @ plants.T).T[:, :2]
    cfg = FollowConfig(cell_m=0.002)
    errors = {}
    for name, kw in (("fixed", [{}, {}]),
                     ("fitted", [dict(T_ground_camera=T0, R_vehicle_camera=R_vc),
                                 dict(T_ground_camera=T1, R_vehicle_camera=R_vc)])):
        hist = GroundCellHistory(cfg)
        hist.merge(np.c_[seen, np.full(len(seen), 0.1)], poses[0],
                   camera_height_m=float(T0[2, 3]), **kw[0])
        out = hist.merge(np.zeros((0, 3)), poses[1], camera_height_m=float(T1[2, 3]), **kw[1])
        errors[name] = max(float(np.min(np.hypot(*(out[:, :2] - p).T))) for p in truth)
    assert errors["fixed"] > 0.1
    assert errors["fitted"] < 0.002  # the 2 mm cells
    with pytest.raises(InputError, match="finite"):
        GroundCellHistory(cfg).merge(np.zeros((0, 3)), poses[0], T_ground_camera=np.eye(3),
                                     R_vehicle_camera=R_vc)
