"""The pair of points that realises a Hausdorff distance: what the review dashboard draws.

:func:`server.eval.hausdorff.hausdorff` returns only the distance. To show *where* a plan
deviates most from the human, the dashboard needs the argmax: the point ``a[i]`` of one path
farthest from the other path, and its nearest point ``b[j]`` there, over the given waypoints
like the metric itself. Small inputs (the dashboard's: a few hundred points a path) take one
brute-force numba pass that finds both directions at once, computing each squared distance
as :mod:`server.eval.hausdorff` does, so the distance is bitwise the stored one; large inputs
take exact k-d tree nearest-neighbour queries.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import KDTree

__all__ = ["BRUTE_FORCE_MAX_PRODUCT", "HausdorffPair", "hausdorff_pair"]

#: Up to this N * M one brute-force pass (about 1 ns a pair); above, k-d tree queries.
BRUTE_FORCE_MAX_PRODUCT = 4_000_000


@dataclass(frozen=True)
class HausdorffPair:
    """Where the undirected Hausdorff distance between paths ``a`` and ``b`` is attained."""

    distance_m: float  # |a[index_a] - b[index_b]|, equal to hausdorff(a, b)
    index_a: int  # row of the pair's point on a
    index_b: int  # row of the pair's point on b
    xy_a: tuple[float, float]  # m, that point of a
    xy_b: tuple[float, float]  # m, that point of b
    # Which directed distance is the larger: "a_to_b" (a point of a far from all of b, e.g.
    # the plan cutting a corner) or "b_to_a" (a point of b far from all of a).
    direction: Literal["a_to_b", "b_to_a"]


def _as_path(p: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(p, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        msg = f"{name} must have shape (N, 2) (x, y in metres); got shape {arr.shape}"
        raise ValueError(msg)
    if arr.shape[0] == 0:
        msg = f"{name} is empty: a path needs at least one point (a failed plan has no pair)"
        raise ValueError(msg)
    if not np.isfinite(arr).all():
        row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        msg = f"{name} contains non-finite values (NaN or inf), first at row {row}"
        raise ValueError(msg)
    return arr


@nb.njit(cache=True, nogil=True)
def _pair_brute(
    a: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[float, int, int, float, int, int]:
    """Squared directed maxima both ways with their (i, j): (d_ab, i, j, d_ba, i, j)."""
    n, m = a.shape[0], b.shape[0]
    min_b = np.full(m, np.inf)  # for each b[j]: squared distance to the nearest a
    arg_b = np.zeros(m, dtype=np.int64)
    best_ab, ia, ja = -1.0, 0, 0
    for i in range(n):
        ax, ay = a[i, 0], a[i, 1]
        row_min, row_arg = np.inf, 0
        for j in range(m):
            dx = ax - b[j, 0]
            dy = ay - b[j, 1]
            d = dx * dx + dy * dy
            if d < row_min:
                row_min, row_arg = d, j
            if d < min_b[j]:
                min_b[j], arg_b[j] = d, i
        if row_min > best_ab:
            best_ab, ia, ja = row_min, i, row_arg
    best_ba, ib, jb = -1.0, 0, 0
    for j in range(m):
        if min_b[j] > best_ba:
            best_ba, ib, jb = min_b[j], arg_b[j], j
    return best_ab, ia, ja, best_ba, ib, jb


def _directed_kdtree(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[float, int, int]:
    """Squared max_i min_j |a_i - b_j| and its (i, j); the first i on ties."""
    dist, nearest = KDTree(b).query(a, k=1)
    i = int(np.argmax(dist))
    j = int(np.asarray(nearest)[i])
    dx, dy = a[i, 0] - b[j, 0], a[i, 1] - b[j, 1]
    return float(dx * dx + dy * dy), i, j


def hausdorff_pair(a: ArrayLike, b: ArrayLike) -> HausdorffPair:
    """The pair of waypoints realising the undirected Hausdorff distance between ``a`` and ``b``.

    Args:
        a: (N, 2) waypoints in metres, e.g. the planned path.
        b: (M, 2) waypoints in metres, e.g. the human demonstration.

    Returns:
        The pair; ``distance_m`` equals :func:`server.eval.hausdorff.hausdorff` (a, b) (the
        square root of the same sum of squares; bitwise on the brute-force path). On a tie
        between the directions, ``a_to_b`` wins.

    Raises:
        ValueError: if either input is not (N, 2), is empty, or holds NaN / inf.
    """
    a_arr = _as_path(a, "a")
    b_arr = _as_path(b, "b")
    if a_arr.shape[0] * b_arr.shape[0] <= BRUTE_FORCE_MAX_PRODUCT:
        d_ab, i_ab, j_ab, d_ba, i_ba, j_ba = _pair_brute(a_arr, b_arr)
    else:
        d_ab, i_ab, j_ab = _directed_kdtree(a_arr, b_arr)
        d_ba, j_ba, i_ba = _directed_kdtree(b_arr, a_arr)
    direction: Literal["a_to_b", "b_to_a"]
    if d_ab >= d_ba:
        d2, i, j, direction = d_ab, i_ab, j_ab, "a_to_b"
    else:
        d2, i, j, direction = d_ba, i_ba, j_ba, "b_to_a"
    return HausdorffPair(
        distance_m=float(np.sqrt(d2)),
        index_a=i,
        index_b=j,
        xy_a=(float(a_arr[i, 0]), float(a_arr[i, 1])),
        xy_b=(float(b_arr[j, 0]), float(b_arr[j, 1])),
        direction=direction,
    )
