"""GraspNet / SuctionNet AP and UOIS overlap P/R/F on hand-made cases."""

import numpy as np
import pytest

from perception.pgsnet.metrics import (
    GRASP_FRICTIONS, grasp_ap, grasp_ap_table, overlap_prf, precision_at_k, suction_ap, summarize_overlap)


def test_precision_at_k_counts_missing_predictions_as_failures():
    p = precision_at_k(np.array([1, 0, 1]), top_k=5)
    np.testing.assert_allclose(p, [1, 0.5, 2 / 3, 2 / 4, 2 / 5])
    np.testing.assert_allclose(precision_at_k(np.array([]), top_k=3), [0, 0, 0])


def test_perfect_grasps_give_ap_one():
    r = grasp_ap(np.linspace(1, 0, 60), np.full(60, 0.1))
    assert r == {"AP": 1.0, "AP0.8": 1.0, "AP0.4": 1.0}


def test_grasp_ap_by_friction_and_ranking():
    # 50 grasps: the 10 most confident need mu 0.3 (succeed from mu 0.4 on), the rest never succeed
    conf = np.linspace(1, 0, 50)
    mf = np.full(50, np.inf)
    mf[:10] = 0.3
    t = grasp_ap_table(conf, mf)
    k = np.arange(1, 51)
    expect_k = np.minimum(k, 10) / k
    np.testing.assert_allclose(t[:, 0], 0.0)  # mu 0.2
    for j in range(1, len(GRASP_FRICTIONS)):
        np.testing.assert_allclose(t[:, j], expect_k)
    r = grasp_ap(conf, mf)
    assert r["AP0.4"] == pytest.approx(expect_k.mean())
    assert r["AP0.8"] == pytest.approx(expect_k.mean())
    assert r["AP"] == pytest.approx(expect_k.mean() * 5 / 6)
    # the same grasps ranked worst-first score lower
    assert grasp_ap(-conf, mf)["AP"] < r["AP"]
    # collisions / failures flagged as negative, NaN or inf never count; needing no friction always counts
    assert grasp_ap(conf, np.full(50, -1.0))["AP"] == 0.0 and grasp_ap(conf, np.full(50, np.nan))["AP"] == 0.0
    assert grasp_ap(conf, np.zeros(50))["AP"] == 1.0


def test_suction_ap_thresholds():
    conf = np.linspace(1, 0, 50)
    q = np.full(50, 0.5)  # passes 0.2 and 0.4, fails 0.6 and 0.8
    r = suction_ap(conf, q)
    assert r["AP0.4"] == 1.0 and r["AP0.8"] == 0.0 and r["AP"] == pytest.approx(0.5)
    assert suction_ap(conf, np.ones(50))["AP"] == 1.0


def test_uois_perfect_prediction_is_one_whatever_the_ids():
    gt = np.zeros((20, 20), int)
    gt[2:8, 2:8] = 1
    gt[10:18, 5:15] = 2
    pred = np.where(gt == 1, 7, np.where(gt == 2, 3, 0))
    r = overlap_prf(pred, gt)
    assert (r["P"], r["R"], r["F"]) == (1.0, 1.0, 1.0) and r["detected_075"] == 2


def test_uois_edge_cases():
    z = np.zeros((4, 4), int)
    some = z.copy()
    some[1:3, 1:3] = 1
    both_empty = overlap_prf(z, z)
    assert (both_empty["P"], both_empty["R"], both_empty["F"]) == (1.0, 1.0, 1.0)
    no_pred = overlap_prf(z, some)
    assert (no_pred["P"], no_pred["R"], no_pred["F"]) == (1.0, 0.0, 0.0)
    no_gt = overlap_prf(some, z)
    assert (no_gt["P"], no_gt["R"], no_gt["F"]) == (0.0, 1.0, 0.0)


def test_uois_partial_overlap_by_hand():
    gt = np.zeros((1, 10), int)
    gt[0, 0:4] = 1  # 4 px
    gt[0, 6:10] = 2  # 4 px
    pred = np.zeros((1, 10), int)
    pred[0, 0:6] = 5  # covers gt 1 and two background pixels
    # one match (pred 5 <-> gt 1, tp 4); P = 4 / 6, R = 4 / 8
    r = overlap_prf(pred, gt)
    assert r["P"] == pytest.approx(4 / 6) and r["R"] == pytest.approx(0.5)
    assert r["F"] == pytest.approx(2 * (4 / 6) * 0.5 / (4 / 6 + 0.5))
    # a prediction merging both objects matches only one of them
    merged = np.where(gt > 0, 1, 0)
    m = overlap_prf(merged, gt)
    assert m["P"] == pytest.approx(0.5) and m["R"] == pytest.approx(0.5)
    # Hungarian, not greedy: pred A overlaps both, pred B only gt 1
    gt2 = np.array([[1, 1, 1, 2, 2, 2]])
    pred2 = np.array([[2, 2, 1, 1, 1, 1]])  # pred 1 = {2,3,4,5} (F with gt2: 6/7), pred 2 = {0,1}
    r2 = overlap_prf(pred2, gt2)
    assert r2["P"] == pytest.approx(5 / 6)  # pred1<->gt2 (tp 3) + pred2<->gt1 (tp 2)
    s = summarize_overlap([r, r2])
    assert s["P"] == pytest.approx((r["P"] + r2["P"]) / 2)
