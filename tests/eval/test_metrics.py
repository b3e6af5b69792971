"""Tests of cropsight.eval.metrics: hand-computed cases, degenerate input, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.eval.metrics import (
    CRBD_IMAGE_HEIGHT_PX,
    PRF,
    CrbdGroundTruth,
    angle_error_deg,
    bad_pixel_rate,
    crbd_gt_rows,
    crbd_u_from_columns,
    crda,
    crda_crbd,
    disparity_density,
    iou,
    mae,
    precision_recall_f1,
    r2,
    read_crbd_gt,
    rmse,
)

# ----------------------------------------------------------------------------- PRF / IoU

PRED = np.array([1, 1, 1, 0, 0, 1], dtype=bool)
TRUTH = np.array([1, 1, 0, 1, 0, 0], dtype=bool)


def test_prf_hand_computed():
    # tp = elements 0,1 -> 2; fp = elements 2,5 -> 2; fn = element 3 -> 1
    # precision = 2/4 = 0.5; recall = 2/3; f1 = 2*2 / (2*2 + 2 + 1) = 4/7
    r = precision_recall_f1(PRED, TRUTH)
    assert isinstance(r, PRF)
    assert (r.tp, r.fp, r.fn) == (2, 2, 1)
    assert r.precision == pytest.approx(0.5)
    assert r.recall == pytest.approx(2 / 3)
    assert r.f1 == pytest.approx(4 / 7)


def test_prf_matches_scikit_learn():
    sk = pytest.importorskip("sklearn.metrics")
    rng = np.random.default_rng(0)
    p, t = rng.random((40, 30)) > 0.6, rng.random((40, 30)) > 0.5
    r = precision_recall_f1(p, t)
    assert r.precision == pytest.approx(sk.precision_score(t.ravel(), p.ravel()))
    assert r.recall == pytest.approx(sk.recall_score(t.ravel(), p.ravel()))
    assert r.f1 == pytest.approx(sk.f1_score(t.ravel(), p.ravel()))


def test_prf_mask_restricts_counting():
    # masking out elements 2 and 3 removes one fp and the fn: tp=2, fp=1, fn=0
    # precision = 2/3, recall = 2/2 = 1, f1 = 4 / (4 + 1) = 0.8
    mask = np.array([1, 1, 0, 0, 1, 1], dtype=bool)
    r = precision_recall_f1(PRED, TRUTH, mask)
    assert (r.tp, r.fp, r.fn) == (2, 1, 0)
    assert r.precision == pytest.approx(2 / 3)
    assert r.recall == 1.0
    assert r.f1 == pytest.approx(0.8)


def test_prf_zero_division_convention():
    empty = np.zeros(5, dtype=bool)
    some = np.array([1, 0, 0, 0, 0], dtype=bool)
    both_empty = precision_recall_f1(empty, empty)
    assert (both_empty.precision, both_empty.recall, both_empty.f1) == (1.0, 1.0, 1.0)
    nothing_predicted = precision_recall_f1(empty, some)  # tp=0, fp=0, fn=1
    assert (nothing_predicted.precision, nothing_predicted.recall) == (1.0, 0.0)
    assert nothing_predicted.f1 == 0.0
    strict = precision_recall_f1(empty, empty, zero_division=0.0)
    assert (strict.precision, strict.recall, strict.f1) == (0.0, 0.0, 0.0)


def test_prf_accepts_integer_01():
    r = precision_recall_f1(PRED.astype(np.uint8), TRUTH.astype(int))
    assert (r.tp, r.fp, r.fn) == (2, 2, 1)


def test_prf_bad_input():
    with pytest.raises(InputError, match="shape"):
        precision_recall_f1(PRED, TRUTH[:5])
    with pytest.raises(InputError, match="empty"):
        precision_recall_f1(np.array([], bool), np.array([], bool))
    with pytest.raises(InputError, match="boolean"):
        precision_recall_f1(PRED.astype(float), TRUTH)
    with pytest.raises(InputError, match="0 and 1"):
        precision_recall_f1(PRED.astype(int) * 255, TRUTH)
    with pytest.raises(InputError, match="mask has shape"):
        precision_recall_f1(PRED, TRUTH, np.ones(3, bool))
    with pytest.raises(InputError, match="zero_division"):
        precision_recall_f1(PRED, TRUTH, zero_division=2.0)


def test_iou_hand_computed():
    # intersection = {0,1} -> 2; union = {0,1,2,3,5} -> 5; IoU = 0.4
    assert iou(PRED, TRUTH) == pytest.approx(0.4)
    # masked to elements 0..2: intersection 2, union {0,1,2} 3 -> 2/3
    assert iou(PRED, TRUTH, np.array([1, 1, 1, 0, 0, 0], bool)) == pytest.approx(2 / 3)


def test_iou_degenerate_and_bad():
    empty = np.zeros((4, 4), bool)
    assert iou(empty, empty) == 1.0
    assert iou(~empty, empty) == 0.0
    with pytest.raises(InputError, match="shape"):
        iou(empty, np.zeros((4, 5), bool))


# ----------------------------------------------------------------------------- regression


def test_mae_rmse_r2_hand_computed():
    truth = np.array([1.0, 2.0, 3.0, 4.0])
    pred = np.array([1.0, 2.0, 4.0, 2.0])
    # errors 0, 0, 1, -2 -> MAE = 3/4; RMSE = sqrt(5/4)
    assert mae(pred, truth) == pytest.approx(0.75)
    assert rmse(pred, truth) == pytest.approx(np.sqrt(1.25))
    # mean(truth) = 2.5, SS_tot = 2.25+0.25+0.25+2.25 = 5; SS_res = 5 -> R² = 0
    assert r2(pred, truth) == pytest.approx(0.0)
    assert r2(truth, truth) == 1.0
    # predicting a constant 0: SS_res = 1+4+9+16 = 30 -> R² = 1 - 30/5 = -5
    assert r2(np.zeros(4), truth) == pytest.approx(-5.0)


def test_regression_nan_handling():
    truth = np.array([1.0, np.nan, 3.0, 4.0])
    pred = np.array([2.0, 5.0, 3.0, np.nan])
    with pytest.raises(InputError, match="ignore_nan"):
        mae(pred, truth)
    # only pairs 0 and 2 remain: errors 1, 0
    assert mae(pred, truth, ignore_nan=True) == pytest.approx(0.5)
    assert rmse(pred, truth, ignore_nan=True) == pytest.approx(np.sqrt(0.5))
    with pytest.raises(InputError, match="nothing left"):
        rmse([np.nan], [1.0], ignore_nan=True)


def test_r2_constant_truth():
    assert r2([2.0, 2.0], [2.0, 2.0]) == 1.0
    assert r2([2.0, 3.0], [2.0, 2.0]) == 0.0


def test_regression_bad_input():
    with pytest.raises(InputError, match="shape"):
        mae([1.0, 2.0], [1.0])
    with pytest.raises(InputError, match="empty"):
        rmse([], [])
    with pytest.raises(InputError, match="inf"):
        r2([np.inf, 1.0], [1.0, 2.0])


# ----------------------------------------------------------------------------- angles


def test_angle_error_wraps():
    assert angle_error_deg(350.0, 10.0) == pytest.approx(20.0)
    assert angle_error_deg(10.0, 350.0) == pytest.approx(20.0)
    assert angle_error_deg(0.0, 180.0) == pytest.approx(180.0)
    # lines: 179° and 1° are 2° apart; 0° and 90° are the farthest, 90°
    assert angle_error_deg(179.0, 1.0, period_deg=180.0) == pytest.approx(2.0)
    assert angle_error_deg(-45.0, 135.0, period_deg=180.0) == pytest.approx(0.0)
    assert angle_error_deg(0.0, 90.0, period_deg=180.0) == pytest.approx(90.0)
    out = angle_error_deg(np.array([0.0, 720.5, np.nan]), 0.0)
    np.testing.assert_allclose(out[:2], [0.0, 0.5])
    assert np.isnan(out[2])


def test_angle_error_bad_input():
    with pytest.raises(InputError, match="period_deg"):
        angle_error_deg(1.0, 2.0, period_deg=0.0)
    with pytest.raises(InputError, match="broadcast"):
        angle_error_deg(np.zeros(3), np.zeros(2))
    with pytest.raises(InputError, match="empty"):
        angle_error_deg([], 1.0)


# ----------------------------------------------------------------------------- disparity


def _disparity_case():
    gt = np.array([[10.0, 20.0, 0.0], [30.0, np.nan, 40.0]])
    d = np.array([[10.5, 22.0, 5.0], [np.nan, 7.0, 0.0]])
    return d, gt


def test_bad_pixel_rate_hand_computed():
    d, gt = _disparity_case()
    # known GT: (0,0)=10, (0,1)=20, (1,0)=30, (1,2)=40 -> 4 pixels; (0,2) gt 0, (1,1) NaN unknown
    # errors: 0.5 (ok at 1 px), 2.0 (bad), invalid NaN, invalid 0
    # invalid_is_bad: bad = 1 + 2 invalid = 3 of 4 -> 0.75
    assert bad_pixel_rate(d, gt, 1.0) == pytest.approx(0.75)
    # invalid excluded: 1 bad of 2 valid -> 0.5
    assert bad_pixel_rate(d, gt, 1.0, invalid_is_bad=False) == pytest.approx(0.5)
    # threshold 2.0: error 2.0 is not > 2.0 -> only the invalid two are bad: 2/4
    assert bad_pixel_rate(d, gt, 2.0) == pytest.approx(0.5)
    # mask keeps only the top row: known (0,0),(0,1): 1 bad of 2
    mask = np.array([[1, 1, 1], [0, 0, 0]], bool)
    assert bad_pixel_rate(d, gt, 1.0, mask) == pytest.approx(0.5)


def test_bad_pixel_rate_degenerate():
    gt = np.full((3, 4), 5.0)
    allnan = np.full((3, 4), np.nan)
    assert bad_pixel_rate(allnan, gt, 1.0) == 1.0
    assert np.isnan(bad_pixel_rate(allnan, gt, 1.0, invalid_is_bad=False))
    assert bad_pixel_rate(gt.copy(), gt, 0.0) == 0.0


def test_bad_pixel_rate_bad_input():
    d, gt = _disparity_case()
    with pytest.raises(InputError, match="shape"):
        bad_pixel_rate(d, gt[:, :2], 1.0)
    with pytest.raises(InputError, match="threshold_px"):
        bad_pixel_rate(d, gt, -1.0)
    with pytest.raises(InputError, match="no pixel has ground-truth"):
        bad_pixel_rate(d, np.zeros_like(gt), 1.0)
    with pytest.raises(InputError, match=r"\(H, W\)"):
        bad_pixel_rate(d.ravel(), gt.ravel(), 1.0)


def test_disparity_density():
    d, _ = _disparity_case()
    # valid (finite, > 0): 10.5, 22, 5, 7 -> 4 of 6
    assert disparity_density(d) == pytest.approx(4 / 6)
    # bottom row only: 7.0 valid, NaN and 0 not -> 1/3
    assert disparity_density(d, np.array([[0, 0, 0], [1, 1, 1]], bool)) == pytest.approx(1 / 3)
    assert disparity_density(np.full((2, 2), np.nan)) == 0.0
    with pytest.raises(InputError, match="selects no pixel"):
        disparity_density(d, np.zeros(d.shape, bool))
    with pytest.raises(InputError, match="empty"):
        disparity_density(np.zeros((0, 3)))


# ----------------------------------------------------------------------------- crop rows


def test_crbd_gt_rows_formula():
    # c = -7, d = 40, W = 320: rows at u = -7 + k*40 + 160 for k = -1, 0, 1 -> 113, 153, 193
    u = crbd_gt_rows(np.array([-7.0]), np.array([40.0]), m=3)
    np.testing.assert_allclose(u, [[113.0, 153.0, 193.0]])
    # shift 1 moves the group one row right: k = 0, 1, 2 -> 153, 193, 233
    np.testing.assert_allclose(crbd_gt_rows([-7.0], [40.0], 3, shift=1), [[153.0, 193.0, 233.0]])
    with pytest.raises(InputError, match=r"\(V,\)"):
        crbd_gt_rows([1.0, 2.0], [40.0])


def test_crda_hand_computed():
    gt = np.array([[100.0, 150.0], [100.0, 150.0]])
    d = np.array([50.0, 50.0])  # σ d = 5 px
    # offsets: 0 -> s = 1; 2.5 px -> 1 - 0.5² = 0.75; 5 px -> 0; NaN (missed) -> 0
    pred = np.array([[100.0, 152.5], [105.0, np.nan]])
    assert crda(pred, gt, d) == pytest.approx((1 + 0.75 + 0 + 0) / 4)
    assert crda(gt, gt, d) == 1.0
    # sigma 0.2 -> σ d = 10: 2.5 px -> 1 - 0.25² = 0.9375; 5 px -> 0.75
    assert crda(pred, gt, d, sigma=0.2) == pytest.approx((1 + 0.9375 + 0.75 + 0) / 4)


def test_crda_bad_input():
    gt = np.zeros((2, 3))
    with pytest.raises(InputError, match="shape"):
        crda(np.zeros((2, 2)), gt, np.ones(2))
    with pytest.raises(InputError, match="spacing_px"):
        crda(gt, gt, np.ones(3))
    with pytest.raises(InputError, match="> 0"):
        crda(gt, gt, np.zeros(2))
    with pytest.raises(InputError, match="sigma"):
        crda(gt, gt, np.ones(2), sigma=0.0)
    with pytest.raises(InputError, match="empty"):
        crda(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))


def _synthetic_gt(n_rows: int = 100) -> CrbdGroundTruth:
    v = np.arange(n_rows, dtype=float)
    return CrbdGroundTruth(
        first_row=CRBD_IMAGE_HEIGHT_PX - n_rows, c=-5.0 + 0.02 * v, d=40.0 + 0.3 * v
    )


def test_crda_crbd_best_shift_and_whole_image_rows():
    gt = _synthetic_gt()
    exact = crbd_gt_rows(gt.c, gt.d, 3)
    assert crda_crbd(exact, gt) == pytest.approx(1.0)
    # detections one whole row to the right are matched to the shifted GT group -> still 1
    assert crda_crbd(crbd_gt_rows(gt.c, gt.d, 3, shift=1), gt) == pytest.approx(1.0)
    # offset by half the tolerance everywhere: 1 - 0.5² = 0.75
    assert crda_crbd(exact + 0.05 * gt.d[:, None], gt) == pytest.approx(0.75)
    # whole-image (H, m) input: rows above first_row are ignored
    whole = np.full((CRBD_IMAGE_HEIGHT_PX, 3), np.nan)
    whole[gt.first_row :] = exact
    assert crda_crbd(whole, gt) == pytest.approx(1.0)
    # half a spacing off matches no GT row at all
    assert crda_crbd(exact + 0.5 * gt.d[:, None], gt) == 0.0


def test_crbd_u_of_a_pixel_column_is_its_centre():
    # createGTImage.m draws GT u on 0-based pixel floor(u): pixel 153 holds u in [153, 154)
    np.testing.assert_allclose(crbd_u_from_columns([153, np.nan]), [153.5, np.nan])
    gt = _synthetic_gt()
    exact = crbd_gt_rows(gt.c, gt.d, 3)
    drawn_columns = np.floor(exact)  # the pixels the authors' reader marks
    converted = crda_crbd(crbd_u_from_columns(drawn_columns), gt)
    assert converted > crda_crbd(drawn_columns, gt)
    assert converted > 0.99
    with pytest.raises(InputError, match="empty"):
        crbd_u_from_columns([])


def test_crda_crbd_shift_range_is_limited():
    gt = _synthetic_gt()
    # m = 3, 9 adjacent GT rows -> shifts -3..3; a group shifted by 4 rows scores 0
    assert crda_crbd(crbd_gt_rows(gt.c, gt.d, 3, shift=3), gt) == pytest.approx(1.0)
    assert crda_crbd(crbd_gt_rows(gt.c, gt.d, 3, shift=4), gt) == 0.0


def test_crda_crbd_bad_input():
    gt = _synthetic_gt()
    with pytest.raises(InputError, match="odd"):
        crda_crbd(crbd_gt_rows(gt.c, gt.d, 2), gt)
    with pytest.raises(InputError, match="rows; expected"):
        crda_crbd(np.zeros((7, 3)), gt)
    with pytest.raises(InputError, match="adjacent_gt_rows"):
        crda_crbd(crbd_gt_rows(gt.c, gt.d, 3), gt, adjacent_gt_rows=1)


def test_read_crbd_gt_real_file(dataset):
    root = dataset("crbd-odd")
    files = sorted((root / "gt").glob("*.crp"))
    assert len(files) > 100
    first_row, c, d = read_crbd_gt(files[0])
    lines = (files[0]).read_text().split("\n")
    n = sum(1 for line in lines if line.strip())
    assert first_row == CRBD_IMAGE_HEIGHT_PX - n
    assert c.shape == d.shape == (n,)
    first = [float(x) for x in lines[0].split()]
    assert (c[0], d[0]) == pytest.approx(first)
    # the central GT row lies within half a spacing of the image centre, rows spaced > 0
    assert np.all(d > 0) and np.all(np.abs(c) <= d / 2 + 1e-6)
    gt = read_crbd_gt(files[0])
    assert crda_crbd(crbd_gt_rows(gt.c, gt.d, 3), gt) == pytest.approx(1.0)


def test_read_crbd_gt_all_real_files_parse(dataset):
    root = dataset("crbd-odd")
    for path in sorted((root / "gt").glob("*.crp")):
        gt = read_crbd_gt(path)
        assert 0 <= gt.first_row < CRBD_IMAGE_HEIGHT_PX
        assert gt.rows[-1] == CRBD_IMAGE_HEIGHT_PX - 1


def test_read_crbd_gt_bad_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_crbd_gt(tmp_path / "missing.crp")
    bad = tmp_path / "three.crp"
    bad.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(InputError, match="two numbers"):
        read_crbd_gt(bad)
    neg = tmp_path / "neg.crp"
    neg.write_text("1.0 -3.0\n")
    with pytest.raises(InputError, match="positive spacing"):
        read_crbd_gt(neg)
    text = tmp_path / "text.crp"
    text.write_text("hello world\n")
    with pytest.raises(InputError, match="not a CRBD"):
        read_crbd_gt(text)
