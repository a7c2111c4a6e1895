"""Exact Hausdorff distance between 2-D paths: the paper's social-compliance metric.

Raj, Hu et al. (2023) score a planned path against the human demonstration with the
*undirected* Hausdorff distance

    d(A, B) = max( sup_{a in A} inf_{b in B} |a - b|,  sup_{b in B} inf_{a in A} |a - b| )

computed on the waypoints as given (no resampling), in metres. A plan is socially compliant
when d <= 1.0 m (see :mod:`server.eval.compliance`).

Implementation: an early-break kernel in the spirit of Taha & Hanbury (2015), the algorithm
behind :func:`scipy.spatial.distance.directed_hausdorff`, compiled with numba. It is exact:
an inner scan stops early only once the current point provably cannot raise the running
maximum. What makes it fast on paths:

* the running maximum is seeded with a cheap exact lower bound (distance of each point to
  the other path's bounding box), so scans can stop early from the first point on;
* the outer points are visited in a deterministic golden-ratio stride order which, like
  scipy's random shuffle, makes the running maximum grow quickly (few full scans);
* each inner scan first probes the point that ended the previous scan, then walks the other
  path in stride order from the proportionally matching index;
* both directions run in one kernel, the second one seeded with the first one's maximum,
  since only the larger of the two matters.

Early break is typically near-linear on paths (about 1 ms for two 20,000-point paths,
15x faster than :class:`scipy.spatial.cKDTree`), but its worst case is O(N*M), e.g. many
equidistant points where no scan can stop early. So for large inputs (N * M above
``KDTREE_MIN_PRODUCT``) :func:`hausdorff` runs it on a budget of ``EVALS_PER_POINT * (N + M)``
distance evaluations and, when that runs out, switches to exact KDTree nearest-neighbour
queries. :func:`hausdorff_many` never switches.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import KDTree  # cKDTree underneath; the compiled cKDTree has no types

__all__ = [
    "EVALS_PER_POINT",
    "KDTREE_MIN_PRODUCT",
    "directed_hausdorff",
    "hausdorff",
    "hausdorff_many",
]

#: Above this N * M the early-break kernel runs on a budget and may hand over to KDTree.
KDTREE_MIN_PRODUCT = 5_000 * 5_000
#: Budget, in point-distance evaluations per input point, before handing over to KDTree.
#: Building and querying the trees costs about this much (measured on 5k-20k point paths).
EVALS_PER_POINT = 200
_NO_BUDGET = 2**62

_GOLDEN = 0.6180339887498949


# ---------------------------------------------------------------------------------------
# numba kernels (squared distances throughout; the square root is taken once at the end)
# ---------------------------------------------------------------------------------------


@nb.njit(cache=True, nogil=True)
def _gcd(x: int, y: int) -> int:
    while y:
        x, y = y, x % y
    return x


@nb.njit(cache=True, nogil=True)
def _golden_stride(n: int) -> int:
    # A stride coprime with n visits every index exactly once; the golden ratio keeps the
    # visited positions evenly spread, so a monotone trend along the path sets only
    # O(log n) new records (each record costs a full inner scan).
    s = max(1, int(n * _GOLDEN))
    while _gcd(s, n) != 1:
        s += 1
    return s


@nb.njit(cache=True, nogil=True)
def _first_nonfinite_row(p: NDArray[np.float64]) -> int:
    """Index of the first row of an (N, 2) array holding NaN or inf, or -1 if none."""
    for i in range(p.shape[0]):
        if not (np.isfinite(p[i, 0]) and np.isfinite(p[i, 1])):
            return i
    return -1


@nb.njit(cache=True, nogil=True)
def _bbox_lower_bound_sq(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """Squared lower bound of h(a, b): the largest distance from a point of a to b's bbox.

    Nothing in b is closer to a point than b's bounding box, so this never exceeds the
    true directed distance (also in floating point: rounding is monotone), and seeding the
    running maximum with it lets scans stop early from the very first point.
    """
    xmin = b[0, 0]
    xmax = b[0, 0]
    ymin = b[0, 1]
    ymax = b[0, 1]
    for j in range(1, b.shape[0]):
        xmin = min(xmin, b[j, 0])
        xmax = max(xmax, b[j, 0])
        ymin = min(ymin, b[j, 1])
        ymax = max(ymax, b[j, 1])
    best = 0.0
    for i in range(a.shape[0]):
        dx = max(xmin - a[i, 0], 0.0, a[i, 0] - xmax)
        dy = max(ymin - a[i, 1], 0.0, a[i, 1] - ymax)
        best = max(best, dx * dx + dy * dy)
    return best


@nb.njit(cache=True, nogil=True)
def _directed_sq(a: NDArray[np.float64], b: NDArray[np.float64], cmax: float, budget: int) -> float:
    """Return max(cmax, h(a, b)**2) for (N, 2) and (M, 2) arrays, h being directed Hausdorff.

    ``cmax`` must be a lower bound of the final answer (the bbox bound, or the other
    direction's result), so that the result is exactly h(a, b)**2 or the undirected value.
    Returns -1.0 once more than ``budget`` point distances have been evaluated.
    """
    n = a.shape[0]
    m = b.shape[0]
    stride_a = _golden_stride(n)
    stride_b = _golden_stride(m)
    last = 0  # index in b that ended the previous scan early
    evals = 0
    i = 0
    for _ in range(n):
        ax = a[i, 0]
        ay = a[i, 1]
        # The b point that was within cmax of the previous a point often is of this one too.
        dx = ax - b[last, 0]
        dy = ay - b[last, 1]
        cmin = dx * dx + dy * dy
        if cmin >= cmax:
            # Full scan in stride order from the proportionally matching index: along two
            # similar paths point i of a lies near point i * (m - 1) / (n - 1) of b.
            j = (i * (m - 1)) // (n - 1) if n > 1 else m // 2
            broke = False
            scanned = m
            for t in range(m):
                dx = ax - b[j, 0]
                dy = ay - b[j, 1]
                d = dx * dx + dy * dy
                if d < cmax:
                    broke = True
                    scanned = t + 1
                    break
                cmin = min(cmin, d)
                j += stride_b
                if j >= m:
                    j -= m
            if broke:
                last = j
            else:
                cmax = max(cmax, cmin)
            evals += scanned
            if evals > budget:
                return -1.0
        i += stride_a
        if i >= n:
            i -= n
    return cmax


@nb.njit(cache=True, nogil=True)
def _hausdorff_sq(a: NDArray[np.float64], b: NDArray[np.float64], budget: int) -> float:
    """Squared undirected Hausdorff distance, or -1.0 if a direction exceeds ``budget``."""
    seed = max(_bbox_lower_bound_sq(a, b), _bbox_lower_bound_sq(b, a))
    # Longer path as the outer loop first: measured faster, its records seed the other pass.
    if a.shape[0] < b.shape[0]:
        a, b = b, a
    first = _directed_sq(a, b, seed, budget)
    if first < 0.0:
        return -1.0
    return _directed_sq(b, a, first, budget)


@nb.njit(cache=True, nogil=True)
def _hausdorff_checked(a: NDArray[np.float64], b: NDArray[np.float64], budget: int) -> float:
    """Distance, NaN for non-finite input, or -1.0 when over ``budget``."""
    # Finite check inside the kernel: cheaper than two np.isfinite(...).all() calls.
    if _first_nonfinite_row(a) >= 0 or _first_nonfinite_row(b) >= 0:
        return np.nan
    d = _hausdorff_sq(a, b, budget)
    return d if d < 0.0 else np.sqrt(d)


@nb.njit(cache=True, nogil=True)
def _directed_checked(a: NDArray[np.float64], b: NDArray[np.float64], budget: int) -> float:
    if _first_nonfinite_row(a) >= 0 or _first_nonfinite_row(b) >= 0:
        return np.nan
    d = _directed_sq(a, b, _bbox_lower_bound_sq(a, b), budget)
    return d if d < 0.0 else np.sqrt(d)


@nb.njit(cache=True, parallel=True)
def _hausdorff_batch(
    pts_a: NDArray[np.float64],
    off_a: NDArray[np.int64],
    pts_b: NDArray[np.float64],
    off_b: NDArray[np.int64],
) -> NDArray[np.float64]:
    k = off_a.shape[0] - 1
    out = np.empty(k, dtype=np.float64)
    for p in nb.prange(k):
        a = pts_a[off_a[p] : off_a[p + 1]]
        b = pts_b[off_b[p] : off_b[p + 1]]
        out[p] = np.sqrt(_hausdorff_sq(a, b, _NO_BUDGET))
    return out


# ---------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------


def _as_path(p: ArrayLike, name: str) -> NDArray[np.float64]:
    """Return ``p`` as a C-contiguous float64 (N, 2) array or raise ValueError naming it."""
    try:
        arr = np.ascontiguousarray(p, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (N, 2) array of floats (metres): {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) (x, y in metres); got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} is empty: a path needs at least one point")
    return arr


def _raise_nonfinite(a: NDArray[np.float64], b: NDArray[np.float64]) -> None:
    for name, arr in (("a", a), ("b", b)):
        row = _first_nonfinite_row(arr)
        if row >= 0:
            raise ValueError(f"{name} contains non-finite values (NaN or inf), first at row {row}")


def _budget(a: NDArray[np.float64], b: NDArray[np.float64]) -> int:
    """Evaluation budget of the early-break kernel before falling back to KDTree."""
    n, m = a.shape[0], b.shape[0]
    if n * m <= KDTREE_MIN_PRODUCT:
        return _NO_BUDGET  # worst case O(N*M) is cheap: never worth building trees
    return EVALS_PER_POINT * (n + m)


def _directed_kdtree(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    dist, _ = KDTree(b).query(a, k=1)
    return float(dist.max())


# ---------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------


def hausdorff(a: ArrayLike, b: ArrayLike) -> float:
    """Undirected Hausdorff distance between two point sequences, in metres.

    Args:
        a: (N, 2) waypoints (x, y) in metres, e.g. the planned path. Lists and any float
            dtype are accepted.
        b: (M, 2) waypoints in metres, e.g. the human demonstration.

    Returns:
        ``max(directed_hausdorff(a, b), directed_hausdorff(b, a))``, exact on the given
        points (no resampling or interpolation between waypoints).

    Raises:
        ValueError: if either input is not (N, 2), is empty, or holds NaN / inf.
    """
    a_arr = _as_path(a, "a")
    b_arr = _as_path(b, "b")
    d = _hausdorff_checked(a_arr, b_arr, _budget(a_arr, b_arr))
    if d != d:  # NaN is the kernel's "non-finite input" signal
        _raise_nonfinite(a_arr, b_arr)
    if d < 0.0:  # over budget: a worst case for early break, bounded by the trees
        return max(_directed_kdtree(a_arr, b_arr), _directed_kdtree(b_arr, a_arr))
    return float(d)


def directed_hausdorff(a: ArrayLike, b: ArrayLike) -> float:
    """Directed Hausdorff distance ``max_{p in a} min_{q in b} |p - q|`` in metres.

    Not symmetric: it measures how far ``a`` strays from ``b``. Same input rules as
    :func:`hausdorff`. Unlike :func:`scipy.spatial.distance.directed_hausdorff` it returns
    only the distance, not the index pair.
    """
    a_arr = _as_path(a, "a")
    b_arr = _as_path(b, "b")
    d = _directed_checked(a_arr, b_arr, _budget(a_arr, b_arr))
    if d != d:
        _raise_nonfinite(a_arr, b_arr)
    if d < 0.0:
        return _directed_kdtree(a_arr, b_arr)
    return float(d)


def _as_batch_path(p: ArrayLike, i: int, name: str) -> NDArray[np.float64]:
    # Fast path for well-formed float64 arrays: the generic check costs more than the kernel
    # for short paths. np.concatenate later makes the data contiguous anyway.
    if (
        type(p) is np.ndarray
        and p.dtype == np.float64
        and p.ndim == 2
        and p.shape[1] == 2
        and p.shape[0] > 0
    ):
        return p
    return _as_path(p, f"{name}[{i}]")


class _Flattener:
    """Stacks chunks of paths into one contiguous (sum N_k, 2) array plus row offsets.

    The stacking buffer is reused across chunks: a fresh multi-megabyte array per call
    costs more in page faults than the Hausdorff kernel itself.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.buf = np.empty((0, 2), dtype=np.float64)

    def __call__(
        self, paths: Sequence[ArrayLike] | np.ndarray, first: int
    ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        if isinstance(paths, np.ndarray) and paths.ndim == 3:
            return self._block(paths, first)
        arrs = [_as_batch_path(p, first + i, self.name) for i, p in enumerate(paths)]
        offsets = np.zeros(len(arrs) + 1, dtype=np.int64)
        np.cumsum([x.shape[0] for x in arrs], out=offsets[1:])
        rows = int(offsets[-1])
        if rows > self.buf.shape[0]:
            self.buf = np.empty((rows, 2), dtype=np.float64)
        pts = self.buf[:rows]
        np.concatenate(arrs, out=pts)
        self._check_finite(pts, offsets, first)
        return pts, offsets

    def _block(
        self, paths: NDArray[np.generic], first: int
    ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        # (K, N, 2) block of equal-length paths: a reshape, no per-path work.
        k, n = paths.shape[0], paths.shape[1]
        if paths.shape[2] != 2:
            raise ValueError(
                f"{self.name} must hold (N, 2) paths; got array of shape {paths.shape}"
            )
        if n == 0:
            raise ValueError(f"{self.name}[{first}] is empty: a path needs at least one point")
        pts = np.ascontiguousarray(paths.reshape(k * n, 2), dtype=np.float64)
        offsets = np.arange(k + 1, dtype=np.int64) * n
        self._check_finite(pts, offsets, first)
        return pts, offsets

    def _check_finite(
        self, pts: NDArray[np.float64], offsets: NDArray[np.int64], first: int
    ) -> None:
        row = _first_nonfinite_row(pts)
        if row >= 0:
            k = int(np.searchsorted(offsets, row, side="right")) - 1
            raise ValueError(
                f"{self.name}[{first + k}] contains non-finite values (NaN or inf), "
                f"first at row {row - offsets[k]}"
            )


#: Pairs stacked per kernel call in hausdorff_many (keeps the buffers cache-sized).
_CHUNK_PAIRS = 2048


def hausdorff_many(
    paths_a: Sequence[ArrayLike] | np.ndarray, paths_b: Sequence[ArrayLike] | np.ndarray
) -> NDArray[np.float64]:
    """Undirected Hausdorff distance for each pair ``(paths_a[k], paths_b[k])``, in metres.

    Args:
        paths_a: K paths, each (N_k, 2) in metres (a list of arrays, or a (K, N, 2) array).
        paths_b: K paths, each (M_k, 2) in metres.

    Returns:
        (K,) float64 array; element k equals ``hausdorff(paths_a[k], paths_b[k])``.

    Chunks of pairs are flattened into contiguous arrays with row offsets and processed
    in parallel (numba ``prange``). Every pair uses the early-break kernel, also for very
    large paths (no KDTree switch here).

    Raises:
        ValueError: if the batches differ in length or any path is malformed; the message
            names the offending index, e.g. ``paths_b[17]``.
    """
    if len(paths_a) != len(paths_b):
        raise ValueError(
            f"paths_a and paths_b must have the same length; got {len(paths_a)} and {len(paths_b)}"
        )
    seq_a = paths_a if isinstance(paths_a, np.ndarray) else list(paths_a)
    seq_b = paths_b if isinstance(paths_b, np.ndarray) else list(paths_b)
    flat_a, flat_b = _Flattener("paths_a"), _Flattener("paths_b")
    out = np.empty(len(seq_a), dtype=np.float64)
    for first in range(0, len(seq_a), _CHUNK_PAIRS):
        last = min(first + _CHUNK_PAIRS, len(seq_a))
        pts_a, off_a = flat_a(seq_a[first:last], first)
        pts_b, off_b = flat_b(seq_b[first:last], first)
        out[first:last] = _hausdorff_batch(pts_a, off_a, pts_b, off_b)
    return out
