"""The rows step is mirror-symmetric: a frame flipped left-right (image, disparity, attitude)
gives ψ, e and 002_'s d with the other sign, θ (the angle between the two edges) and the
points O, A, B mirrored. Asymmetries found this way: the soil fit's strided columns, the
LoG zero crossings marked on the first pixel of each pair, the run middle and the O peak
tie-breaks that took the left one."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.camera.frame import Frame
from cropsight.rows import RowsConfig, process
from cropsight.rows.config import GroundConfig
from cropsight.rows.edges import edge_contours
from cropsight.rows.ground import fit_soil_plane, mirror_symmetric_columns
from cropsight.synth.rows import RowsSceneConfig, render_rows

#: x ↦ −x, in the camera frame and in the ground frame alike
MIRROR = np.diag([-1.0, 1.0, 1.0])


def _mirrored(frame: Frame, disparity: np.ndarray) -> tuple[Frame, np.ndarray]:
    """The frame seen in a mirror: images and disparity flipped left-right (the principal
    point of the synthetic rig is the image centre), attitude M R M (a rotation again)."""
    flip = lambda a: np.ascontiguousarray(a[:, ::-1])  # noqa: E731
    mirrored = Frame(t_s=frame.t_s, camera=frame.camera, left=flip(frame.left),
                     right=flip(frame.right), attitude=MIRROR @ frame.attitude @ MIRROR)
    return mirrored, flip(disparity)


@pytest.fixture(scope="module")
def frames():
    out = []
    for path, yaw, x, seed in (("s", 5.0, 0.12, 106), ("o", 3.0, 0.05, 108)):
        cfg = RowsSceneConfig(width_px=320, height_px=240, path=path, camera_yaw_deg=yaw,
                              camera_x_m=x, field_far_m=6.0)
        sample = render_rows(cfg, seed=seed)
        frame = sample.render.to_frame()
        assert abs(frame.camera.rectification.intrinsics.cx - (320 - 1) / 2) < 1e-9
        out.append((frame, sample.render.disparity.astype(np.float32)))
    return out


@pytest.mark.parametrize("stride", [1, 2])
def test_mirrored_frame_gives_opposite_psi_and_e(frames, stride):
    # before the soil fit sampled mirror-symmetric columns these two frames differed by
    # 0.037° / 0.040° in ψ and 0.6 / 0.9 mm in e (stride 1); with follow's default stride 2
    # the crop sample took columns 0, 2, … 318 of 320 and the heading histogram's bins sat
    # 0.9 mm off x' = 0: up to 0.716° / 1.36 cm apart on bench_rows' 640×480 open-loop
    # frames (these two agreed even so: the unit tests below are the ones that fail)
    config = RowsConfig(follow={"sample_stride_px": stride})
    for frame, disparity in frames:
        a = process(frame, config=config, disparity=disparity)
        mirrored, mirrored_disparity = _mirrored(frame, disparity)
        b = process(mirrored, config=config, disparity=mirrored_disparity)
        assert a.ok and b.ok
        assert abs(a.psi_deg) > 1.0  # the test needs a frame with a heading to flip
        assert a.psi_deg + b.psi_deg == pytest.approx(0.0, abs=0.01)
        assert a.e_m + b.e_m == pytest.approx(0.0, abs=2e-4)


def test_mirrored_frame_mirrors_the_paper_navigation_parameters(frames):
    # 002_'s 4×4 elevation dilation has no centre pixel (OpenCV anchors it at (2, 2): a
    # blob grows 1 px left, 2 px right), so an odd element is used for this test
    config = RowsConfig(elevation={"dilation_px": 5})
    w = frames[0][0].shape[1]
    for frame, disparity in frames:
        a = process(frame, config=config, disparity=disparity)
        mirrored, mirrored_disparity = _mirrored(frame, disparity)
        b = process(mirrored, config=config, disparity=mirrored_disparity)
        assert np.isfinite(a.theta_deg) and abs(a.d_m) > 0.01
        assert b.theta_deg == pytest.approx(a.theta_deg, abs=1e-6)
        assert b.d_m == pytest.approx(-a.d_m, abs=1e-9)
        assert b.reference_px[0] == w - 1 - a.reference_px[0]
        assert (b.edge_a_px[0], b.edge_b_px[0]) == (w - 1 - a.edge_b_px[0],
                                                    w - 1 - a.edge_a_px[0])


def test_soil_plane_of_mirrored_points_is_mirrored():
    rng = np.random.default_rng(3)
    h, w = 60, 81  # 80 = (W − 1) is a multiple of 4: use widths that are not, too
    for width in (w, w + 1, w + 2):
        u, v = np.meshgrid(np.arange(width) - (width - 1) / 2, np.arange(h) + 20.0)
        z = 100.0 / v  # a plane below the camera
        pts = np.stack([u * z / 100.0, v * z / 100.0, z], axis=-1)
        pts += rng.normal(0.0, 0.02, pts.shape)  # rough soil: the robust re-fit keeps some
        soil = rng.random((h, width)) < 0.7
        cfg = GroundConfig(min_soil_points=20)
        n, d = fit_soil_plane(pts.astype(np.float32), soil, cfg)
        mirrored = np.ascontiguousarray((pts * [-1.0, 1.0, 1.0])[:, ::-1]).astype(np.float32)
        n2, d2 = fit_soil_plane(mirrored, np.ascontiguousarray(soil[:, ::-1]), cfg)
        sign = np.sign(n @ (MIRROR @ n2))
        assert sign * (MIRROR @ n2) == pytest.approx(n, abs=1e-5)
        assert sign * d2 == pytest.approx(d, abs=1e-5)


def test_mirror_symmetric_columns():
    for width, stride in ((640, 4), (641, 4), (320, 2), (7, 3), (1, 4), (5, 1)):
        cols = mirror_symmetric_columns(width, stride)
        assert np.array_equal(np.sort(width - 1 - cols), cols)
        assert cols.min() == 0 and cols.max() == width - 1
        gaps = np.diff(cols)
        # every stride-th column on each side; one gap across the centre of 1 to 2s − 1
        assert np.all(gaps >= 1) and np.count_nonzero(gaps != stride) <= 1
        assert gaps.max(initial=1) <= 2 * stride - 1
    assert np.array_equal(mirror_symmetric_columns(5, 1), np.arange(5))
    from cropsight.errors import InputError

    with pytest.raises(InputError):
        mirror_symmetric_columns(10, 0)


def test_edge_region_of_a_mirrored_image_is_mirrored():
    rgb = np.zeros((40, 61, 3), np.uint8)
    rgb[...] = (120, 90, 60)  # soil
    rgb[5:35, 10:27] = (60, 160, 40)  # a crop blob, off-centre, of even and odd widths
    rgb[12:30, 38:52] = (60, 160, 40)
    a = edge_contours(rgb)
    b = edge_contours(np.ascontiguousarray(rgb[:, ::-1]))
    assert np.array_equal(b.region, a.region[:, ::-1])
    assert np.array_equal(b.edges, a.edges[:, ::-1])
    # a step edge's zero crossing lies half-way between two pixels: the inner one is the
    # edge, so the region is the blob, no wider on one side (was: a pixel more on the left)
    assert np.array_equal(np.flatnonzero(a.region[20]), np.r_[10:27, 38:52])


def test_reference_column_tie_takes_the_higher_peak_on_either_side():
    from cropsight.rows.config import NavigationConfig
    from cropsight.rows.navigation import reference_column

    cfg = NavigationConfig(density_smoothing_px=1, min_elevated_points=1)
    elevated = np.zeros((40, 41), bool)  # centre column 20
    elevated[:30, 25] = True  # the higher peak, 5 columns right of the centre
    elevated[:20, 15] = True  # as far left, lower (≥ half the highest: a candidate)
    assert reference_column(elevated, cfg) == 25.0
    assert reference_column(np.ascontiguousarray(elevated[:, ::-1]), cfg) == 15.0


def test_run_middle_is_mirror_symmetric():
    from cropsight.rows.navigation import _run_middle

    for width in (10, 11):
        for a in range(width):
            for b in range(a, width):
                m = _run_middle(a, b, width)
                assert a <= m <= b and abs(2 * m - (a + b)) <= 1
                if a + b != width - 1:  # a run centred on the image has no nearer middle
                    assert _run_middle(width - 1 - b, width - 1 - a, width) == width - 1 - m


def test_heading_histogram_bins_are_symmetric_about_zero():
    from cropsight.rows.config import FollowConfig
    from cropsight.rows.follow import _heading_and_rows

    rng = np.random.default_rng(5)
    cells = np.column_stack([rng.uniform(-1, 1, 200), rng.uniform(0.5, 4, 200),
                             rng.uniform(0.05, 0.3, 200)])
    for half_width in (1.5, 1.23):  # reach a whole number of cells or not
        cfg = FollowConfig(window_half_width_m=half_width)
        _, hist, centres = _heading_and_rows(cells, 0.0, cfg)
        assert centres == pytest.approx(-centres[::-1], abs=1e-9)
        mirrored = cells * [-1.0, 1.0, 1.0]
        _, hist_m, _ = _heading_and_rows(mirrored, 0.0, cfg)
        assert hist_m == pytest.approx(hist[::-1], abs=1e-9)


def test_crop_cells_of_a_mirrored_frame_are_mirrored():
    from cropsight.camera import camera_pose
    from cropsight.rows.config import FollowConfig
    from cropsight.rows.follow import crop_ground_cells

    rng = np.random.default_rng(8)
    h, w = 40, 64  # stride 2: [::2] took columns 0 … 62, the mirror image's 63 … 1
    T = camera_pose(1.0, 40.0)
    u, v = np.meshgrid(np.arange(w) - (w - 1) / 2, np.arange(h, 0, -1))
    # each pixel sees a plant top on a ground grid (x 1.3 cm per column, y 5 cm per row)
    g = np.stack([0.013 * u, 0.4 + 0.05 * v, rng.uniform(0.01, 0.2, (h, w))], axis=-1)
    T_cg = np.linalg.inv(T)
    pts = (g @ T_cg[:3, :3].T + T_cg[:3, 3]).astype(np.float32)
    crop = rng.random((h, w)) < 0.6
    cfg = FollowConfig(min_crop_height_m=0.0)
    a = crop_ground_cells(pts, crop, T, cfg)
    mirrored = np.ascontiguousarray((pts * np.float32([-1.0, 1.0, 1.0]))[:, ::-1])
    b = crop_ground_cells(mirrored, np.ascontiguousarray(crop[:, ::-1]), T, cfg)
    assert a.shape[0] > 50
    order = lambda c: c[np.lexsort((np.round(c[:, 1], 6), np.round(c[:, 0], 6)))]  # noqa: E731
    assert order(b * [-1.0, 1.0, 1.0]) == pytest.approx(order(a), abs=1e-6)
