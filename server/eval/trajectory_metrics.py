"""Secondary trajectory-similarity metrics (NOT the paper's social-compliance metric).

The paper scores compliance with the undirected Hausdorff distance on the raw waypoints
(:func:`server.eval.hausdorff.hausdorff`). The metrics here are extras that peer benchmarks
report, useful for diagnosis:

* :func:`discrete_frechet` (Eiter & Mannila 1994) respects the order of the waypoints, so a
  path that doubles back is penalised where Hausdorff is not. It depends on sampling density,
  hence :func:`frechet_resampled`, which first resamples both paths by arc length.
* :func:`ade_fde`: average / final displacement error. Planned paths here carry no timing,
  so both paths are parameterised by *arc length* (n evenly spaced points each), not by
  time as in trajectory-prediction benchmarks (Argoverse, TrajNet++). Numbers are therefore
  not comparable with time-based ADE/FDE tables.

All coordinates and results are in metres.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from server.eval.hausdorff import _as_path

__all__ = ["ade_fde", "discrete_frechet", "frechet_resampled", "resample_by_arc_length"]


def _finite_path(p: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = _as_path(p, name)
    if not np.isfinite(arr).all():
        row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise ValueError(f"{name} contains non-finite values (NaN or inf), first at row {row}")
    return arr


def _check_n(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be a positive integer number of points; got {n!r}")
    return int(n)


def resample_by_arc_length(path: ArrayLike, n: int) -> NDArray[np.float64]:
    """Resample a polyline to ``n`` points evenly spaced along its arc length.

    Args:
        path: (N, 2) waypoints in metres. Repeated consecutive points are allowed.
        n: number of output points (>= 1). With n == 1 the start point is returned.

    Returns:
        (n, 2) float64 array. The first and last points equal the input's first and last
        points exactly. A zero-length path (one point, or all points identical) yields n
        copies of that point.
    """
    arr = _finite_path(path, "path")
    n = _check_n(n)
    seg = np.hypot(*np.diff(arr, axis=0).T)
    # Zero-length segments would make the arc-length abscissa non-increasing, which
    # np.interp does not allow; dropping them does not change the curve.
    keep = np.concatenate(([True], seg > 0.0))
    pts = arr[keep]
    s = np.concatenate(([0.0], np.cumsum(seg[seg > 0.0])))
    if s[-1] == 0.0:
        return np.repeat(arr[:1], n, axis=0)
    if n == 1:
        return arr[:1].copy()
    targets = np.linspace(0.0, s[-1], n)
    out = np.column_stack((np.interp(targets, s, pts[:, 0]), np.interp(targets, s, pts[:, 1])))
    out[-1] = arr[-1]  # guard against rounding in the cumulative sum
    return out


@nb.njit(cache=True, nogil=True)
def _frechet_sq(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    # Eiter-Mannila DP on squared distances (the min/max recursion commutes with the
    # monotone square root), keeping only one row: O(N*M) time, O(M) memory.
    m = b.shape[0]
    row = np.empty(m, dtype=np.float64)
    for i in range(a.shape[0]):
        diag = 0.0  # ca[i-1, j-1]
        for j in range(m):
            dx = a[i, 0] - b[j, 0]
            dy = a[i, 1] - b[j, 1]
            d = dx * dx + dy * dy
            up = row[j]  # ca[i-1, j]
            if i == 0 and j == 0:
                best = d
            elif i == 0:
                best = max(row[j - 1], d)
            elif j == 0:
                best = max(up, d)
            else:
                best = max(min(up, diag, row[j - 1]), d)
            diag = up
            row[j] = best
    return float(row[m - 1])


def discrete_frechet(a: ArrayLike, b: ArrayLike) -> float:
    """Discrete Fréchet distance between two waypoint sequences, in metres.

    Args:
        a: (N, 2) waypoints in metres.
        b: (M, 2) waypoints in metres.

    Returns:
        The smallest, over all monotone couplings of the two sequences, of the largest
        coupled point distance. Always >= the undirected Hausdorff distance. Computed on the
        points as given: resample first (:func:`frechet_resampled`) to compare paths
        sampled at different densities.
    """
    a_arr = _finite_path(a, "a")
    b_arr = _finite_path(b, "b")
    return float(np.sqrt(_frechet_sq(a_arr, b_arr)))


def frechet_resampled(a: ArrayLike, b: ArrayLike, n: int = 100) -> float:
    """Discrete Fréchet distance after resampling both paths to ``n`` points by arc length."""
    return discrete_frechet(resample_by_arc_length(a, n), resample_by_arc_length(b, n))


def ade_fde(path: ArrayLike, demo: ArrayLike, n: int = 100) -> tuple[float, float]:
    """Arc-length ADE and FDE of a planned path against the demonstration, in metres.

    Both paths are resampled to ``n`` points evenly spaced by arc length, then
    ADE = mean distance between corresponding points and FDE = distance between the final
    points (which equals the distance between the original end points).

    Args:
        path: (N, 2) planned waypoints in metres.
        demo: (M, 2) demonstrated waypoints in metres.
        n: number of resampled points (>= 1).

    Returns:
        ``(ade, fde)``.
    """
    p = resample_by_arc_length(path, n)
    d = resample_by_arc_length(demo, n)
    err = np.hypot(*(p - d).T)
    return float(err.mean()), float(err[-1])
