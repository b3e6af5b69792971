"""Row polylines: exact straight and curved perspective patterns, degenerate and bad
input, and CRBD (real data)."""

import cv2
import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.eval.metrics import (
    CrbdGroundTruth,
    crbd_gt_rows,
    crbd_u_from_columns,
    crda_crbd,
    read_crbd_gt,
)
from cropsight.rows import RowLinesConfig, detect_row_lines, naive_row_lines
from cropsight.rows.row_lines import (
    _best_path,
    _moves,
    _parabola_offset,
    _profile_index,
    _step_limits,
)

H, W = 120, 160


def _rows_image(c: np.ndarray, d: np.ndarray, half_width_ratio: float = 0.15) -> np.ndarray:
    """Green rows on soil at u = W/2 + c(v) + k d(v), each ±half_width_ratio·d wide."""
    uu = np.arange(W)[None, :]
    phase = (uu - W / 2 - c[:, None]) / d[:, None]
    crop = np.abs(phase - np.round(phase)) < half_width_ratio
    rgb = np.empty((H, W, 3), np.uint8)
    rgb[:] = (120, 90, 60)
    rgb[crop] = (40, 170, 40)
    return rgb


def _straight():
    """Rows converging to a vanishing point above the image: d = 20 + 0.5 v, c = 6 px."""
    v = np.arange(H, dtype=np.float64)
    return np.full(H, 6.0), 20.0 + 0.5 * v


def _curved():
    """Rows bending to the right towards the top: c = 6 + 14 (1 − v/H)² px."""
    v = np.arange(H, dtype=np.float64)
    return 6.0 + 14.0 * (1.0 - v / H) ** 2, 20.0 + 0.5 * v


#: the default fit (graded ExG, smoothing splines) and the alternatives it replaced
FIT_VARIANTS = {
    "default": RowLinesConfig(),
    "mask": RowLinesConfig(binarise_profile=True, min_band_green_share=0.02),
    "chromatic": RowLinesConfig(profile_index="exg_chromatic"),
    "polynomial": RowLinesConfig(offset_smoothing=0, spacing_smoothing=0, spacing_degree=1),
}


@pytest.mark.parametrize("variant", sorted(FIT_VARIANTS))
@pytest.mark.parametrize("pattern", [_straight, _curved])
def test_detect_row_lines_recovers_known_rows(pattern, variant):
    c, d = pattern()
    lines = detect_row_lines(_rows_image(c, d), FIT_VARIANTS[variant])
    assert lines.ok and lines.reason == ""
    truth = crbd_gt_rows(c, d, 3, 0, W)
    # every image row, the three central rows: within 3 px (a band is 4 px high)
    assert np.nanmax(np.abs(lines.u_px - truth)) < 3.0
    assert np.abs(lines.spacing_px - d).max() < 3.0
    assert crda_crbd(lines.u_px, CrbdGroundTruth(0, c, d), image_width_px=W) > 0.9
    # all visible rows: the central rows are among them, each inside the image
    visible = lines.visible_u_px
    assert visible.shape[1] >= 5
    assert np.nanmin(visible) >= 0 and np.nanmax(visible) <= W - 1
    central = lines.u_px[-1][(lines.u_px[-1] >= 0) & (lines.u_px[-1] <= W - 1)]
    bottom = visible[-1][np.isfinite(visible[-1])]
    assert central.size >= 2 and bottom.size >= central.size
    assert np.abs(bottom[:, None] - central[None, :]).min(axis=0).max() < 1e-9
    assert len(lines.polylines()) == 3 and len(lines.polylines(visible=True)) >= 5


def test_detect_row_lines_quadratic_spacing():
    """Spacing curved in v (lens distortion): the smoothing spline (default) and the
    quadratic d(v) follow it, a straight line does not."""
    v = np.arange(H, dtype=np.float64)
    c, d = np.full(H, -4.0), 18.0 + 0.2 * v + 0.003 * v ** 2
    rgb = _rows_image(c, d)
    spline = detect_row_lines(rgb)
    quadratic = detect_row_lines(rgb, RowLinesConfig(spacing_smoothing=0, offset_smoothing=0))
    line = detect_row_lines(rgb, RowLinesConfig(spacing_smoothing=0, spacing_degree=1))
    error = {name: np.abs(r.spacing_px - d) / d for name, r in
             (("spline", spline), ("quadratic", quadratic), ("line", line))}
    assert spline.ok and quadratic.ok and line.ok
    assert error["spline"].max() < 0.05 and error["quadratic"].max() < 0.05
    assert error["line"].max() > 2 * max(error["spline"].max(), error["quadratic"].max())
    assert np.abs(spline.offset_px - c).max() < 1.0


def test_profile_index_values():
    """'exg_rgb' is 2G − R − B of RGB/255 (brightness kept: the same colour ten times
    darker gives a tenth of the value); 'exg_chromatic' is 2g − r − b of the chromatic
    coordinates (brightness cancels)."""
    rgb = np.array([[[50, 200, 100], [5, 20, 10], [0, 0, 0]]], np.uint8)
    rgb_index = _profile_index(rgb, RowLinesConfig())
    np.testing.assert_allclose(rgb_index, [[250 / 255, 25 / 255, 0.0]], atol=1e-6)
    chromatic = _profile_index(rgb, RowLinesConfig(profile_index="exg_chromatic"))
    np.testing.assert_allclose(chromatic[0, :2], [5.0 / 7.0, 5.0 / 7.0], atol=1e-6)
    assert rgb_index.dtype == np.float32 and rgb_index.shape == (1, 3)


def test_step_limits_in_pixels_per_image_row():
    """A band of 4 rows at 0.75 px/row sideways is 3 px: 12 of 32 phase bins at d = 8 px,
    the 2-bin floor at d ≥ 48 px; a spacing change of 0.8 px/row at d = 8 px is
    log(1 + 3.2/8) in log spacing, at d = 80 px less than the 1-bin floor."""
    config = RowLinesConfig()
    d = 8.0 * 1.1 ** np.arange(25)  # log step log(1.1); d[24] = 78.8 px
    d_limit, phi_limit = _step_limits(d, config)
    np.testing.assert_allclose(phi_limit[[0, 24]], [12.0, 2.0])
    np.testing.assert_allclose(d_limit[0], np.log(1.4) / np.log(1.1))
    assert d_limit[24] == 1.0
    fixed = RowLinesConfig(max_row_shift_px=0.0, max_spacing_change_px=0.0)
    np.testing.assert_allclose(_step_limits(d, fixed)[1], 2.0)
    np.testing.assert_allclose(_step_limits(d, fixed)[0], 1.0)  # 4 × 0.017 < log(1.1)


def test_best_path_follows_fast_phase_moves_at_small_spacing():
    """A ridge of score 1 that moves 5 phase bins per band at the smallest spacing: the
    pixel limits (5 bins ≤ 12 allowed at d = 8 px) follow it exactly; the fixed 2-bin
    limit cannot."""
    d = np.geomspace(8.0, 64.0, 4)
    n_b, n_phi = 6, 32
    score = np.zeros((n_b, d.size, n_phi), np.float32)
    truth_phi = (5 * np.arange(n_b)) % n_phi
    score[np.arange(n_b), 0, truth_phi] = 1.0
    for config, follows in ((RowLinesConfig(), True),
                            (RowLinesConfig(max_row_shift_px=0.0), False)):
        path = _best_path(score, _moves(tuple(d.tolist()), config))
        assert np.array_equal(path == truth_phi, np.full(n_b, True)) is follows
    # the pixel limits change nothing where the fixed ones already allow the move
    slow = np.zeros_like(score)
    slow[np.arange(n_b), 2, np.arange(n_b) % n_phi] = 1.0
    for config in (RowLinesConfig(), RowLinesConfig(max_row_shift_px=0.0)):
        path = _best_path(slow, _moves(tuple(d.tolist()), config))
        np.testing.assert_array_equal(path, 2 * n_phi + np.arange(n_b))


def test_best_path_spacing_never_grows_upwards():
    """A ridge whose spacing is larger in the upper bands (index 0 = top) than below:
    with spacing_shrinks_upwards the path never takes a larger spacing in the band above;
    without, it follows the ridge."""
    d = np.geomspace(10.0, 80.0, 8)
    n_b, n_phi = 8, 32
    score = np.zeros((n_b, d.size, n_phi), np.float32)
    ridge_d = np.where(np.arange(n_b) < n_b // 2, 5, 3)  # top bands at the larger spacing
    score[np.arange(n_b), ridge_d, 0] = 1.0
    free = RowLinesConfig(spacing_shrinks_upwards=False, max_spacing_change_px=100.0)
    path_d = _best_path(score, _moves(tuple(d.tolist()), free)) // n_phi
    np.testing.assert_array_equal(path_d, ridge_d)
    shrink = RowLinesConfig(max_spacing_change_px=100.0)
    path_d = _best_path(score, _moves(tuple(d.tolist()), shrink)) // n_phi
    assert np.all(path_d[:-1] <= path_d[1:])  # each band's spacing ≤ the one below


def test_parabola_offset_exact_vertex():
    """Scores on a parabola with its vertex at x0 (steps from the centre) give x0; a centre
    that is not a maximum gives 0."""
    x0 = np.array([-0.4, -0.1, 0.0, 0.25, 0.45])
    score = lambda x: 1.0 - 2.0 * (x - x0) ** 2  # noqa: E731
    np.testing.assert_allclose(_parabola_offset(score(-1.0), score(0.0), score(1.0)), x0,
                               atol=1e-12)
    assert _parabola_offset(np.array([2.0]), np.array([1.0]), np.array([0.5]))[0] == 0.0
    assert _parabola_offset(np.array([1.0]), np.array([1.0]), np.array([1.0]))[0] == 0.0


def test_naive_row_lines_follows_straight_rows():
    c, d = _straight()
    lines = naive_row_lines(_rows_image(c, d))
    truth = crbd_gt_rows(c, d, 3, 0, W)
    # strip peaks are at least as coarse as a 10 px strip on converging rows
    assert np.nanmedian(np.abs(lines.u_px - truth)) < 3.0


def test_detect_row_lines_degenerate():
    flat = np.full((60, 80, 3), 90, np.uint8)
    r = detect_row_lines(flat)
    assert not r.ok and "no vegetation" in r.reason and np.isnan(r.u_px).all()
    green = np.zeros((60, 80, 3), np.uint8)
    green[:] = (40, 170, 40)
    green[::7, ::5] = (41, 169, 40)  # a tiny ExG spread, still all vegetation
    r = detect_row_lines(green)
    assert not r.ok and np.isnan(r.u_px).all()
    # green pixels and blobs at random, no rows: no periodic pattern
    rng = np.random.default_rng(0)
    for blur_px in (0.0, 0.7):
        green = rng.random((H, W)).astype(np.float32)
        if blur_px:
            green = cv2.GaussianBlur(green, (0, 0), blur_px)
        noise = np.full((H, W, 3), (120, 90, 60), np.uint8)
        noise[green > np.quantile(green, 0.7)] = (40, 170, 40)
        r = detect_row_lines(noise)
        assert not r.ok and "periodic" in r.reason
    assert not naive_row_lines(flat).ok


def test_detect_row_lines_bad_input():
    with pytest.raises(InputError, match="uint8"):
        detect_row_lines(np.zeros((60, 80, 3)))
    with pytest.raises(InputError, match="RGB"):
        detect_row_lines(np.zeros((60, 80), np.uint8))
    with pytest.raises(InputError, match="odd"):
        detect_row_lines(np.zeros((60, 80, 3), np.uint8), RowLinesConfig(count=2))
    with pytest.raises(InputError, match="too small"):
        detect_row_lines(np.zeros((60, 10, 3), np.uint8))


#: CRBD images scored in the test (every 4th of the sorted odd-numbered set)
CRBD_STEP = 4


def test_crbd_crda(dataset):
    root = dataset("crbd-odd")
    images = sorted((root / "images").iterdir())[::CRBD_STEP]
    ours, naive = [], []
    for path in images:
        gt = read_crbd_gt(root / "gt" / f"{path.stem}.crp")
        rgb = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
        ours.append(crda_crbd(crbd_u_from_columns(detect_row_lines(rgb).u_px), gt))
        naive.append(crda_crbd(crbd_u_from_columns(naive_row_lines(rgb).u_px), gt))
    # measured on these 36 images: ours 0.846, naive 0.533 (all 141: ours 0.865, naive 0.537)
    assert np.mean(ours) > 0.8
    assert np.mean(ours) > np.mean(naive) + 0.1
