"""The field's metrics for the three PGS outputs (the paper, Tables I-III).

- Grasp AP (GraspNet-1Billion): the predictions of a scene are sorted by confidence; for each friction
  coefficient mu in 0.2, 0.4, ..., 1.2 and each k = 1..50, precision@k is the share of the top k that
  succeed at mu, a grasp succeeding at mu when it is collision-free and force-closure with friction mu,
  i.e. when its *minimum friction* (the smallest mu >= 0 that makes it succeed; inf, NaN or negative
  for a grasp in collision or never force-closure) is <= mu. Fewer than k predictions count as failures (the sum is
  divided by k). AP is the mean over k and mu, AP_0.8 / AP_0.4 the mean over k at mu = 0.8 / 0.4.
- Suction AP (SuctionNet-1Billion): the same precision@k over quality thresholds 0.2, 0.4, 0.6, 0.8,
  a suction succeeding at a threshold when its quality (seal score x wrench score, 0 in collision) is
  at least that threshold. AP_0.8 / AP_0.4 at those thresholds.
- Overlap P / R / F (UOIS, after Dave et al.): predicted and ground-truth object masks are matched by
  the Hungarian algorithm on their pairwise F-measure; P = matched true-positive pixels / predicted
  object pixels, R = the same / ground-truth object pixels, F = 2PR / (P + R). No prediction and no
  ground truth: 1, 1, 1; no prediction: P 1, R 0, F 0; no ground truth: P 0, R 1, F 0.

All scores here are fractions in [0, 1] (the papers print them x 100).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

GRASP_FRICTIONS = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
SUCTION_THRESHOLDS = (0.2, 0.4, 0.6, 0.8)
TOP_K = 50


def precision_at_k(success_sorted: np.ndarray, top_k: int = TOP_K) -> np.ndarray:
    """(top_k,) precision@k for k = 1..top_k of a success vector sorted by decreasing confidence."""
    s = np.asarray(success_sorted, dtype=np.float64)[:top_k]
    hits = np.cumsum(s)
    hits = np.concatenate([hits, np.full(top_k - len(s), hits[-1] if len(s) else 0.0)])
    return hits / np.arange(1, top_k + 1)


def _sorted(confidence: np.ndarray, values: np.ndarray) -> np.ndarray:
    confidence = np.asarray(confidence, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if confidence.shape != values.shape:
        raise ValueError(f"confidence {confidence.shape} and values {values.shape} differ in shape")
    return values[np.argsort(-confidence, kind="stable")]


def grasp_ap_table(confidence: np.ndarray, min_friction: np.ndarray, frictions=GRASP_FRICTIONS,
                   top_k: int = TOP_K) -> np.ndarray:
    """(top_k, len(frictions)) precision@k of one scene's predicted grasps (GraspNet's accuracy tensor)."""
    mf = _sorted(confidence, min_friction)
    ok = np.isfinite(mf) & (mf >= 0)
    return np.stack([precision_at_k(ok & (mf <= mu), top_k) for mu in frictions], axis=1)


def grasp_ap(confidence: np.ndarray, min_friction: np.ndarray, top_k: int = TOP_K) -> dict[str, float]:
    """``{"AP", "AP0.8", "AP0.4"}`` of one scene (average the tables over scenes for a data set)."""
    return summarize_grasp_tables([grasp_ap_table(confidence, min_friction, top_k=top_k)])


def summarize_grasp_tables(tables: list[np.ndarray], frictions=GRASP_FRICTIONS) -> dict[str, float]:
    t = np.mean(np.stack(tables), axis=0)
    return {"AP": float(t.mean()), "AP0.8": float(t[:, list(frictions).index(0.8)].mean()),
            "AP0.4": float(t[:, list(frictions).index(0.4)].mean())}


def suction_ap_table(confidence: np.ndarray, quality: np.ndarray, thresholds=SUCTION_THRESHOLDS,
                     top_k: int = TOP_K) -> np.ndarray:
    """(top_k, len(thresholds)) precision@k of one scene's predicted suctions (SuctionNet's accuracy tensor)."""
    q = _sorted(confidence, quality)
    return np.stack([precision_at_k(q >= thr, top_k) for thr in thresholds], axis=1)


def suction_ap(confidence: np.ndarray, quality: np.ndarray, top_k: int = TOP_K) -> dict[str, float]:
    """``{"AP", "AP0.8", "AP0.4"}`` of one scene."""
    return summarize_suction_tables([suction_ap_table(confidence, quality, top_k=top_k)])


def summarize_suction_tables(tables: list[np.ndarray], thresholds=SUCTION_THRESHOLDS) -> dict[str, float]:
    t = np.mean(np.stack(tables), axis=0)
    return {"AP": float(t.mean()), "AP0.8": float(t[:, list(thresholds).index(0.8)].mean()),
            "AP0.4": float(t[:, list(thresholds).index(0.4)].mean())}


def overlap_prf(pred: np.ndarray, gt: np.ndarray, detect_threshold: float = 0.75) -> dict[str, float]:
    """UOIS overlap ``{"P", "R", "F", "detected", "detected_075", "gt"}`` of two label images.

    ``pred``, ``gt``: integer images of the same shape, 0 = not an object (background / table), each
    other value one object instance. ``detected_075``: matched objects with F-measure above the threshold.
    """
    pred = np.asarray(pred)
    gt = np.asarray(gt)
    if pred.shape != gt.shape:
        raise ValueError(f"prediction {pred.shape} and ground truth {gt.shape} differ in shape")
    lp = np.unique(pred[pred != 0])
    lg = np.unique(gt[gt != 0])
    base = {"detected": float(len(lp)), "gt": float(len(lg))}
    if len(lp) == 0 and len(lg) == 0:
        return {"P": 1.0, "R": 1.0, "F": 1.0, "detected_075": 0.0, **base}
    if len(lp) == 0:
        return {"P": 1.0, "R": 0.0, "F": 0.0, "detected_075": 0.0, **base}
    if len(lg) == 0:
        return {"P": 0.0, "R": 1.0, "F": 0.0, "detected_075": 0.0, **base}
    # contingency table of pixel counts: tp[i, j] = |gt_i & pred_j|
    gi = np.searchsorted(lg, gt[(gt != 0) & (pred != 0)])
    pj = np.searchsorted(lp, pred[(gt != 0) & (pred != 0)])
    tp = np.zeros((len(lg), len(lp)))
    np.add.at(tp, (gi, pj), 1.0)
    n_pred = np.array([np.count_nonzero(pred == v) for v in lp], dtype=np.float64)
    n_gt = np.array([np.count_nonzero(gt == v) for v in lg], dtype=np.float64)
    prec = tp / n_pred[None, :]
    rec = tp / n_gt[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        F = np.where(prec + rec > 0, 2 * prec * rec / (prec + rec), 0.0)
    rows, cols = linear_sum_assignment(-F)
    matched_tp = tp[rows, cols].sum()
    P = matched_tp / n_pred.sum()
    R = matched_tp / n_gt.sum()
    Fm = 2 * P * R / (P + R) if P + R > 0 else 0.0
    return {"P": float(P), "R": float(R), "F": float(Fm), "detected_075": float(np.sum(F[rows, cols] > detect_threshold)), **base}


def summarize_overlap(results: list[dict[str, float]]) -> dict[str, float]:
    """Mean P, R, F over images (UOIS averages the per-image figures)."""
    if not results:
        return {"P": float("nan"), "R": float("nan"), "F": float("nan")}
    return {k: float(np.mean([r[k] for r in results])) for k in ("P", "R", "F")}
