"""Secondary metrics: arc-length resampling, discrete Fréchet, arc-length ADE/FDE."""

from __future__ import annotations

import numpy as np
import pytest

from server.eval import ade_fde, discrete_frechet, hausdorff, resample_by_arc_length
from server.eval.trajectory_metrics import frechet_resampled


def frechet_recursive(a: np.ndarray, b: np.ndarray) -> float:
    """Textbook Eiter-Mannila memoised recursion, as an independent reference."""
    ca = np.full((len(a), len(b)), -1.0)

    def c(i: int, j: int) -> float:
        if ca[i, j] < 0:
            d = float(np.hypot(*(a[i] - b[j])))
            if i == 0 and j == 0:
                ca[i, j] = d
            elif i == 0:
                ca[i, j] = max(c(0, j - 1), d)
            elif j == 0:
                ca[i, j] = max(c(i - 1, 0), d)
            else:
                ca[i, j] = max(min(c(i - 1, j), c(i - 1, j - 1), c(i, j - 1)), d)
        return ca[i, j]

    return c(len(a) - 1, len(b) - 1)


def arc_steps(p: np.ndarray) -> np.ndarray:
    return np.hypot(*np.diff(p, axis=0).T)


# --- resampling -----------------------------------------------------------------------


def test_resample_straight_line_is_even() -> None:
    out = resample_by_arc_length([[0, 0], [10, 0]], 11)
    np.testing.assert_allclose(out, np.column_stack((np.arange(11.0), np.zeros(11))))


def test_resample_properties_on_random_polyline() -> None:
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(size=(30, 2)), axis=0)
    out = resample_by_arc_length(path, 57)
    assert out.shape == (57, 2)
    np.testing.assert_array_equal(out[0], path[0])
    np.testing.assert_array_equal(out[-1], path[-1])
    # Chords never exceed the arc, and the even spacing never exceeds the arc step.
    step = arc_steps(path).sum() / 56
    assert np.all(arc_steps(out) <= step + 1e-9)
    assert arc_steps(out).sum() <= arc_steps(path).sum() + 1e-9


def test_resample_keeps_corners_at_matching_arc_length() -> None:
    out = resample_by_arc_length([[0, 0], [1, 0], [1, 1]], 3)
    np.testing.assert_allclose(out, [[0, 0], [1, 0], [1, 1]])


def test_resample_repeated_points() -> None:
    path = [[0, 0], [0, 0], [2, 0], [2, 0], [2, 0], [4, 0]]
    np.testing.assert_allclose(resample_by_arc_length(path, 5)[:, 0], [0, 1, 2, 3, 4])


@pytest.mark.parametrize("path", [[[1.5, -2.0]], [[1.5, -2.0]] * 4])
def test_resample_zero_length_path(path) -> None:
    out = resample_by_arc_length(path, 6)
    assert out.shape == (6, 2)
    np.testing.assert_array_equal(out, np.tile([1.5, -2.0], (6, 1)))


def test_resample_n_one_and_errors() -> None:
    np.testing.assert_array_equal(resample_by_arc_length([[1, 2], [3, 4]], 1), [[1, 2]])
    with pytest.raises(ValueError, match="n must be a positive integer"):
        resample_by_arc_length([[0, 0], [1, 1]], 0)
    with pytest.raises(ValueError, match="n must be a positive integer"):
        resample_by_arc_length([[0, 0], [1, 1]], 2.5)
    with pytest.raises(ValueError, match=r"^path must have shape \(N, 2\)"):
        resample_by_arc_length([0, 1, 2], 4)
    with pytest.raises(ValueError, match="^path contains non-finite"):
        resample_by_arc_length([[0, 0], [np.nan, 1]], 4)


# --- Fréchet --------------------------------------------------------------------------


def test_frechet_known_cases() -> None:
    assert discrete_frechet([[0, 0]], [[3, 4]]) == 5.0
    line = np.column_stack((np.arange(5.0), np.zeros(5)))
    assert discrete_frechet(line, line) == 0.0
    # Parallel offset lines: Fréchet equals Hausdorff equals the offset.
    assert discrete_frechet(line, line + [0, 2]) == pytest.approx(2.0)
    assert hausdorff(line, line + [0, 2]) == pytest.approx(2.0)
    # Same points walked backwards: Hausdorff 0, but Fréchet must pair start with end.
    assert hausdorff(line, line[::-1]) == 0.0
    assert discrete_frechet(line, line[::-1]) == pytest.approx(4.0)
    # Two waypoints against one: the single point must couple with both ends.
    assert discrete_frechet([[0, 0], [2, 0]], [[1, 0]]) == pytest.approx(1.0)


def test_frechet_matches_recursion_and_bounds_hausdorff() -> None:
    rng = np.random.default_rng(1)
    for _ in range(100):
        n, m = (int(x) for x in rng.integers(1, 25, size=2))
        a = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        b = np.cumsum(rng.normal(size=(m, 2)), axis=0)
        f = discrete_frechet(a, b)
        assert f == pytest.approx(frechet_recursive(a, b), abs=1e-12)
        assert f >= hausdorff(a, b) - 1e-12
        assert discrete_frechet(b, a) == pytest.approx(f, abs=1e-12)


def test_frechet_resampled_removes_density_dependence() -> None:
    dense = np.column_stack((np.linspace(0, 10, 101), np.zeros(101)))
    sparse = np.array([[0.0, 0.0], [10.0, 0.0]])
    assert discrete_frechet(dense, sparse) == pytest.approx(5.0)
    assert frechet_resampled(dense, sparse, n=50) == pytest.approx(0.0, abs=1e-9)


# --- ADE / FDE ------------------------------------------------------------------------


def test_ade_fde_offset_and_identity() -> None:
    line = [[0, 0], [10, 0]]
    assert ade_fde(line, line) == (0.0, 0.0)
    ade, fde = ade_fde(line, [[0, 1], [5, 1], [10, 1]], n=20)
    assert ade == pytest.approx(1.0)
    assert fde == pytest.approx(1.0)


def test_ade_fde_end_error_grows_linearly() -> None:
    # Demo ends 2 m to the side: at arc fraction t the points are (10t, 0) and (10t, 2t),
    # so the error is 2t, its mean over evenly spaced t is 1 and the final one is 2.
    ade, fde = ade_fde([[0, 0], [10, 0]], [[0, 0], [10, 2]], n=101)
    assert fde == pytest.approx(2.0, rel=1e-12)
    assert ade == pytest.approx(1.0, rel=1e-12)


def test_ade_fde_is_arc_length_not_index_based() -> None:
    # Same geometry, demo sampled 10x denser: the arc-length metric does not notice.
    demo = np.column_stack((np.linspace(0, 10, 101), np.zeros(101)))
    assert ade_fde([[0, 0], [10, 0]], demo, n=30) == pytest.approx((0.0, 0.0), abs=1e-12)
