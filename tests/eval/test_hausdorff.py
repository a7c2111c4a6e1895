"""Exactness and input checks of the numba Hausdorff kernels against scipy."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from scipy.spatial.distance import directed_hausdorff as scipy_directed

import server.eval
from server.eval import directed_hausdorff, hausdorff, hausdorff_many

# `server.eval.hausdorff` is the function (the public API); the module is reached this way.
hmod = importlib.import_module("server.eval.hausdorff")


def reference(a: np.ndarray, b: np.ndarray) -> float:
    return max(scipy_directed(a, b)[0], scipy_directed(b, a)[0])


def random_walk(rng: np.random.Generator, n: int, step: float = 0.1) -> np.ndarray:
    return np.cumsum(rng.normal(0.0, step, size=(n, 2)), axis=0)


def random_shapes(seed: int, count: int):
    """Pairs of many kinds: clouds, walks, N=1, very different sizes, duplicates, grids."""
    rng = np.random.default_rng(seed)
    for k in range(count):
        kind = k % 6
        n, m = (int(x) for x in rng.integers(1, 80, size=2))
        if kind == 0:
            a, b = rng.normal(size=(n, 2)), rng.normal(size=(m, 2)) * 3 + 1
        elif kind == 1:
            a, b = random_walk(rng, n), random_walk(rng, m)
        elif kind == 2:  # N = 1 on one or both sides
            a, b = rng.normal(size=(1, 2)), rng.normal(size=(int(rng.integers(1, 3)) * m, 2))
        elif kind == 3:  # very different sizes
            a, b = random_walk(rng, 2), random_walk(rng, 500)
        elif kind == 4:  # duplicate points and exact ties on a coarse grid
            a = np.round(rng.normal(size=(n, 2)))
            b = np.repeat(np.round(rng.normal(size=(m, 2))), 3, axis=0)
        else:  # b is a perturbed copy of a, as a planner hugging the demonstration
            a = random_walk(rng, n)
            b = a + rng.normal(0, 0.05, size=a.shape)
        if rng.random() < 0.5:
            a, b = b, a
        yield a, b


@pytest.mark.parametrize("seed", range(4))
def test_matches_scipy_on_random_shapes(seed: int) -> None:
    for a, b in random_shapes(seed, 300):
        assert hausdorff(a, b) == pytest.approx(reference(a, b), abs=1e-12)
        assert directed_hausdorff(a, b) == pytest.approx(scipy_directed(a, b)[0], abs=1e-12)
        assert directed_hausdorff(b, a) == pytest.approx(scipy_directed(b, a)[0], abs=1e-12)


def test_symmetric() -> None:
    for a, b in random_shapes(7, 200):
        assert hausdorff(a, b) == hausdorff(b, a)


def test_public_api_is_the_function() -> None:
    assert server.eval.hausdorff is hausdorff
    assert isinstance(server.eval.hausdorff([[0, 0]], [[3, 4]]), float)


def test_hand_computed_cases() -> None:
    assert hausdorff([[0, 0]], [[3, 4]]) == 5.0
    # Every point of a is on b, but b reaches 4 m further: directed 0 one way, 4 the other.
    a = [[0, 0], [1, 0]]
    b = [[0, 0], [1, 0], [5, 0]]
    assert directed_hausdorff(a, b) == 0.0
    assert directed_hausdorff(b, a) == 4.0
    assert hausdorff(a, b) == 4.0
    # Parallel lines 2 m apart.
    x = np.linspace(0, 10, 11)
    line = np.column_stack((x, np.zeros_like(x)))
    assert hausdorff(line, line + [0.0, 2.0]) == pytest.approx(2.0)
    assert hausdorff(line, line) == 0.0
    # Same point set in another order and with repeats: distance 0 (it ignores order).
    assert hausdorff(line[::-1], np.repeat(line, 2, axis=0)) == 0.0
    # Equidistant points (no early break possible): unit circle against its centre.
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    circle = np.column_stack((np.cos(t), np.sin(t)))
    assert hausdorff(circle, [[0.0, 0.0]]) == pytest.approx(1.0)


def test_no_resampling_between_waypoints() -> None:
    # A segment's midpoint is not a waypoint: the distance is to the endpoints, 5 m.
    assert hausdorff([[0.0, 0.0], [10.0, 0.0]], [[5.0, 0.0]]) == 5.0


def test_accepts_lists_and_float_dtypes() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(20, 2)), rng.normal(size=(30, 2))
    expected = hausdorff(a, b)
    assert hausdorff(a.tolist(), b.tolist()) == expected
    a32, b32 = a.astype(np.float32), b.astype(np.float32)
    assert hausdorff(a32, b32) == pytest.approx(
        reference(a32.astype(np.float64), b32.astype(np.float64)), abs=1e-12
    )
    assert hausdorff(np.asfortranarray(a), b[::-1]) == pytest.approx(expected, abs=1e-12)
    assert hausdorff(np.array([[0, 0]], dtype=np.int32), [[3, 4]]) == 5.0


@pytest.mark.parametrize(
    ("a", "b", "message"),
    [
        (np.zeros((3, 3)), np.zeros((2, 2)), r"^a must have shape \(N, 2\).*\(3, 3\)"),
        (np.zeros((2, 2)), np.zeros(4), r"^b must have shape \(N, 2\).*\(4,\)"),
        (np.zeros((0, 2)), np.zeros((2, 2)), r"^a is empty"),
        (np.zeros((2, 2)), np.zeros((0, 2)), r"^b is empty"),
        (np.zeros((2, 2)), [[0.0, 0.0], [np.nan, 1.0]], r"^b contains non-finite.*row 1"),
        ([[np.inf, 0.0]], np.zeros((2, 2)), r"^a contains non-finite.*row 0"),
        ([["x", "y"]], np.zeros((2, 2)), r"^a must be an \(N, 2\) array"),
    ],
)
def test_errors(a, b, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        hausdorff(a, b)
    with pytest.raises(ValueError, match=message):
        directed_hausdorff(a, b)


def test_kdtree_route_is_exact(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(5)
    pairs = list(random_shapes(11, 60))
    expected = [hausdorff(a, b) for a, b in pairs]
    # Zero budget: every pair starts on the kernel and hands over to the trees at once.
    monkeypatch.setattr(hmod, "KDTREE_MIN_PRODUCT", 0)
    monkeypatch.setattr(hmod, "EVALS_PER_POINT", 0)
    calls = []
    real = hmod._directed_kdtree
    monkeypatch.setattr(hmod, "_directed_kdtree", lambda a, b: calls.append(1) or real(a, b))
    for (a, b), e in zip(pairs, expected, strict=True):
        assert hausdorff(a, b) == pytest.approx(e, abs=1e-12)
        assert directed_hausdorff(a, b) == pytest.approx(scipy_directed(a, b)[0], abs=1e-12)
    assert len(calls) == 3 * len(pairs)
    with pytest.raises(ValueError, match="^a contains non-finite"):
        hausdorff([[np.nan, 0.0]], rng.normal(size=(3, 2)))


def test_budget_only_for_large_inputs() -> None:
    small = np.zeros((10, 2))
    assert hmod._budget(small, small) == hmod._NO_BUDGET
    big = np.zeros((6000, 2))
    assert hmod._budget(big, big) == hmod.EVALS_PER_POINT * 12000


def test_large_inputs_agree_with_scipy() -> None:
    rng = np.random.default_rng(6)
    n = 6000
    a = random_walk(rng, n, 0.01)
    b = a + random_walk(rng, n + 100, 0.002)[:n]
    assert hausdorff(a, b) == pytest.approx(reference(a, b), abs=1e-12)
    # Worst case for early break: a circle against points at its centre (all equidistant
    # but for 1e-3 m jitter), where the budget runs out and cKDTree takes over.
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    circle = np.column_stack((np.cos(t), np.sin(t)))
    centre = rng.normal(0, 1e-3, size=(n, 2))
    assert hmod._hausdorff_checked(circle, centre, hmod._budget(circle, centre)) == -1.0
    assert hausdorff(circle, centre) == pytest.approx(reference(circle, centre), abs=1e-12)


def test_many_matches_single() -> None:
    pairs = list(random_shapes(8, 240))
    got = hausdorff_many([a for a, _ in pairs], [b for _, b in pairs])
    assert got.shape == (240,)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, [reference(a, b) for a, b in pairs], rtol=0, atol=1e-12)


def test_many_accepts_3d_arrays_and_lists() -> None:
    rng = np.random.default_rng(9)
    a = np.cumsum(rng.normal(size=(10, 25, 2)), axis=1)
    b = np.cumsum(rng.normal(size=(10, 40, 2)), axis=1).astype(np.float32)
    expected = [hausdorff(x, y) for x, y in zip(a, b, strict=True)]
    np.testing.assert_allclose(hausdorff_many(a, b), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        hausdorff_many([x.tolist() for x in a], list(b)), expected, rtol=0, atol=1e-12
    )


def test_many_empty_batch() -> None:
    assert hausdorff_many([], []).shape == (0,)


def test_many_errors_name_the_path() -> None:
    good = [np.zeros((3, 2)), np.ones((2, 2))]
    with pytest.raises(ValueError, match="same length; got 2 and 1"):
        hausdorff_many(good, good[:1])
    with pytest.raises(ValueError, match=r"^paths_b\[1\] is empty"):
        hausdorff_many(good, [np.zeros((1, 2)), np.zeros((0, 2))])
    with pytest.raises(ValueError, match=r"^paths_a\[0\] must have shape"):
        hausdorff_many([np.zeros((3, 3)), good[1]], good)
    bad = [np.zeros((3, 2)), np.array([[0.0, 0.0], [1.0, np.nan]])]
    with pytest.raises(ValueError, match=r"^paths_a\[1\] contains non-finite.*row 1"):
        hausdorff_many(bad, good)
    with pytest.raises(ValueError, match=r"^paths_b must hold \(N, 2\) paths"):
        hausdorff_many(np.zeros((2, 3, 2)), np.zeros((2, 3, 3)))


def test_many_chunking_keeps_order_and_global_indices(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(hmod, "_CHUNK_PAIRS", 3)
    pairs = list(random_shapes(12, 20))
    pa, pb = [a for a, _ in pairs], [b for _, b in pairs]
    np.testing.assert_allclose(
        hausdorff_many(pa, pb), [reference(a, b) for a, b in pairs], rtol=0, atol=1e-12
    )
    pb[13] = np.array([[0.0, np.inf]])
    with pytest.raises(ValueError, match=r"^paths_b\[13\] contains non-finite.*row 0"):
        hausdorff_many(pa, pb)
    block = np.zeros((9, 4, 2))
    block[7, 2, 1] = np.nan
    with pytest.raises(ValueError, match=r"^paths_a\[7\] contains non-finite.*row 2"):
        hausdorff_many(block, np.zeros((9, 4, 2)))
