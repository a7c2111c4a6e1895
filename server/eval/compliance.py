"""Social-compliance statistics over many scenarios (Raj, Hu et al. 2023).

Each scenario yields one Hausdorff distance d (metres) between the planned path and the
human demonstration. Conventions used throughout:

* **compliant** when ``d <= eps`` (eps = 1.0 m): a tie at exactly 1.0 m counts as compliant;
* **significant deviation** when ``d > deviation`` (3.0 m): exactly 3.0 m is not one;
* the paper's curve is the CDF: percent of scenarios whose d is at most each threshold.

A failed plan may be recorded as ``inf`` (never compliant, always a deviation); NaN is
rejected because it would silently drop out of the percentages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from server.settings import PAPER_DEVIATION_M, PAPER_EPS_M

__all__ = [
    "DEFAULT_DEVIATION_M",
    "DEFAULT_EPS_M",
    "ComplianceSummary",
    "breakdown",
    "cdf",
    "check_distances",
    "default_thresholds",
    "summarise",
    "summarise_sorted",
]

DEFAULT_EPS_M = PAPER_EPS_M
DEFAULT_DEVIATION_M = PAPER_DEVIATION_M


@dataclass(frozen=True)
class ComplianceSummary:
    """Compliance statistics of a set of scenarios.

    Attributes:
        n: number of scenarios.
        pct_compliant: percent (0-100) with d <= eps; NaN when n == 0.
        pct_deviation: percent (0-100) with d > deviation; NaN when n == 0.
        median: median d in metres; NaN when n == 0.
        p90: 90th percentile of d in metres (linear interpolation); NaN when n == 0.
        eps: compliance threshold used, metres.
        deviation: significant-deviation threshold used, metres.
    """

    n: int
    pct_compliant: float
    pct_deviation: float
    median: float
    p90: float
    eps: float = DEFAULT_EPS_M
    deviation: float = DEFAULT_DEVIATION_M


def _distances(distances: ArrayLike) -> NDArray[np.float64]:
    d = np.asarray(distances, dtype=np.float64).reshape(-1)
    if np.isnan(d).any():
        raise ValueError("distances contains NaN; record a failed plan as inf instead")
    if (d < 0).any():
        raise ValueError("distances must be non-negative (metres)")
    return d


def check_distances(distances: ArrayLike) -> NDArray[np.float64]:
    """Distances as a flat float64 array; ValueError for NaN or a negative distance."""
    return _distances(distances)


def default_thresholds(max_m: float = 10.0, step_m: float = 0.05) -> NDArray[np.float64]:
    """Thresholds 0, step, ..., max in metres for the CDF plot (201 values by default).

    Values are rounded to the nearest decimal so that 1.0 and 3.0 are hit exactly.
    """
    if step_m <= 0 or max_m < 0:
        raise ValueError("need step_m > 0 and max_m >= 0")
    count = int(round(max_m / step_m))
    return np.round(np.arange(count + 1, dtype=np.float64) * step_m, 9)


def cdf(distances: ArrayLike, thresholds: ArrayLike | None = None) -> NDArray[np.float64]:
    """Percent (0-100) of scenarios with ``d <= t`` for each threshold t.

    Args:
        distances: (K,) Hausdorff distances in metres (inf allowed for failed plans).
        thresholds: (T,) thresholds in metres; defaults to :func:`default_thresholds`.

    Returns:
        (T,) float64 array, non-decreasing in t for sorted thresholds; all NaN if K == 0.
    """
    d = np.sort(_distances(distances))
    t = default_thresholds() if thresholds is None else np.asarray(thresholds, dtype=np.float64)
    if d.size == 0:
        return np.full(t.shape, np.nan)
    # side="right" counts ties: d == t is within the threshold.
    return 100.0 * np.searchsorted(d, t, side="right") / d.size


def _quantile_sorted(d: NDArray[np.float64], q: float) -> float:
    # Linear interpolation like np.quantile, but inf-safe: numpy yields NaN when it
    # interpolates towards inf (inf * 0), we return the finite end or inf.
    h = (d.size - 1) * q
    lo = math.floor(h)
    hi = min(lo + 1, d.size - 1)
    frac = h - lo
    if frac == 0.0 or d[lo] == d[hi]:
        return float(d[lo])
    return float(d[lo] + (d[hi] - d[lo]) * frac)


def summarise(
    distances: ArrayLike,
    *,
    eps: float = DEFAULT_EPS_M,
    deviation: float = DEFAULT_DEVIATION_M,
) -> ComplianceSummary:
    """Summarise per-scenario Hausdorff distances (metres) into a :class:`ComplianceSummary`."""
    return summarise_sorted(np.sort(_distances(distances)), eps=eps, deviation=deviation)


def summarise_sorted(
    d: NDArray[np.float64],
    *,
    eps: float = DEFAULT_EPS_M,
    deviation: float = DEFAULT_DEVIATION_M,
) -> ComplianceSummary:
    """:func:`summarise` of distances already validated and sorted ascending (float64, no
    NaN): the overview sorts a planner's distances once and summarises many subsets of them."""
    if d.size == 0:
        nan = float("nan")
        return ComplianceSummary(0, nan, nan, nan, nan, eps=eps, deviation=deviation)
    return ComplianceSummary(
        n=int(d.size),
        pct_compliant=float(100.0 * np.count_nonzero(d <= eps) / d.size),
        pct_deviation=float(100.0 * np.count_nonzero(d > deviation) / d.size),
        median=_quantile_sorted(d, 0.5),
        p90=_quantile_sorted(d, 0.9),
        eps=eps,
        deviation=deviation,
    )


def breakdown(
    distances: ArrayLike,
    labels: Sequence[Sequence[str]],
    *,
    eps: float = DEFAULT_EPS_M,
    deviation: float = DEFAULT_DEVIATION_M,
) -> dict[str, ComplianceSummary]:
    """Per-tag summaries: scenario k counts towards every tag in ``labels[k]``.

    Args:
        distances: (K,) Hausdorff distances in metres.
        labels: K tag collections, e.g. ``[["crowd", "night"], ["corridor"], []]``. A bare
            string is taken as a single tag (not as its characters); a tag repeated within
            one scenario counts once.

    Returns:
        ``{tag: ComplianceSummary}`` with tags in sorted order.
    """
    d = _distances(distances)
    if len(labels) != d.size:
        raise ValueError(
            f"labels must have one entry per distance; got {len(labels)} labels "
            f"for {d.size} distances"
        )
    members: dict[str, list[int]] = {}
    for k, tags in enumerate(labels):
        for tag in {tags} if isinstance(tags, str) else set(tags):
            members.setdefault(tag, []).append(k)
    return {
        tag: summarise(d[members[tag]], eps=eps, deviation=deviation) for tag in sorted(members)
    }
