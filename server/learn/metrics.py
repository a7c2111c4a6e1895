"""Classifier and planner metrics for trained models (numpy only; sklearn is not a dependency)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from server.eval.hausdorff import hausdorff_many


def roc_auc(labels: np.ndarray, scores: np.ndarray) -> float | None:
    """Area under the ROC curve by the rank-sum (Mann-Whitney U) identity, ties averaged.

    Returns None when one class is absent (the AUC is undefined there).
    """
    y = np.asarray(labels).astype(bool).ravel()
    s = np.asarray(scores, dtype=np.float64).ravel()
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        return None
    order = np.argsort(s, kind="mergesort")
    ranks = np.empty(s.size, dtype=np.float64)
    ranks[order] = np.arange(1, s.size + 1)
    # Tied scores share the mean of their ranks, so ties count one half.
    uniq, inverse = np.unique(s, return_inverse=True)
    if uniq.size < s.size:
        ranks = (np.bincount(inverse, weights=ranks) / np.bincount(inverse))[inverse]
    u = ranks[y].sum() - n_pos * (n_pos + 1) / 2.0
    return float(u / (n_pos * n_neg))


def binary_metrics(labels: np.ndarray, p_positive: np.ndarray, threshold: float = 0.5) -> dict:
    """Accuracy, precision, recall (of class 1) and ROC-AUC; undefined ratios are None."""
    y = np.asarray(labels).astype(bool).ravel()
    pred = np.asarray(p_positive, dtype=np.float64).ravel() >= threshold
    tp = int((pred & y).sum())
    fp = int((pred & ~y).sum())
    fn = int((~pred & y).sum())
    n = int(y.size)
    return {
        "n": n,
        "n_positive": int(y.sum()),
        "accuracy": float((pred == y).mean()) if n else None,
        "precision": tp / (tp + fp) if tp + fp else None,
        "recall": tp / (tp + fn) if tp + fn else None,
        "roc_auc": roc_auc(y, p_positive),
    }


def with_origin(waypoints: np.ndarray) -> np.ndarray:
    """(B, K, 2) waypoints -> (B, K + 1, 2) paths starting at the robot (0, 0)."""
    w = np.asarray(waypoints, dtype=np.float64)
    return np.concatenate([np.zeros((w.shape[0], 1, 2)), w], axis=1)


def waypoint_hausdorff(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(B,) Hausdorff (m) between predicted and demonstrated waypoints, both with (0, 0).

    Against the arc-length-resampled demonstration, not the raw one: at K = 16 over 10 m the
    resampling moves the demonstration by a few centimetres at most on smooth paths.
    """
    if len(pred) == 0:
        return np.zeros(0)
    return hausdorff_many(with_origin(pred), with_origin(target))


def hausdorff_summary(h: np.ndarray, epsilon_m: float) -> dict[str, Any]:
    """Mean / median Hausdorff and % compliant (h <= epsilon) of a set of scenarios."""
    h = np.asarray(h, dtype=np.float64)
    if h.size == 0:
        return {"n": 0, "mean_m": None, "median_m": None, "pct_compliant": None}
    finite = h[np.isfinite(h)]
    return {
        "n": int(h.size),
        "mean_m": float(finite.mean()) if finite.size else math.inf,
        "median_m": float(np.median(h)),
        "pct_compliant": float(100.0 * (h <= epsilon_m).mean()),
    }
