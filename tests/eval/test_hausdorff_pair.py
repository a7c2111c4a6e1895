"""The Hausdorff argmax pair against brute force and against the metric itself."""

from __future__ import annotations

import numpy as np
import pytest

from server.eval import hausdorff_pair as hp
from server.eval.hausdorff import hausdorff


def brute(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Both directed distances from the full distance matrix."""
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1))
    return float(d.min(axis=1).max()), float(d.min(axis=0).max())


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("force_tree", [False, True])
def test_pair_matches_brute_force(seed: int, force_tree: bool, monkeypatch) -> None:
    if force_tree:
        monkeypatch.setattr(hp, "BRUTE_FORCE_MAX_PRODUCT", 0)
    rng = np.random.default_rng(seed)
    a = np.cumsum(rng.normal(0, 0.3, size=(rng.integers(1, 300), 2)), axis=0)
    b = np.cumsum(rng.normal(0, 0.3, size=(rng.integers(1, 300), 2)), axis=0)
    pair = hp.hausdorff_pair(a, b)
    d_ab, d_ba = brute(a, b)
    assert pair.distance_m == pytest.approx(max(d_ab, d_ba), abs=1e-12)
    assert pair.distance_m == pytest.approx(hausdorff(a, b), abs=1e-12)
    # The pair really is at that distance, and the points are rows of the inputs.
    assert np.hypot(*(np.subtract(pair.xy_a, pair.xy_b))) == pytest.approx(pair.distance_m)
    assert tuple(a[pair.index_a]) == pair.xy_a and tuple(b[pair.index_b]) == pair.xy_b
    other = b if pair.direction == "a_to_b" else a
    p = pair.xy_a if pair.direction == "a_to_b" else pair.xy_b
    q = pair.xy_b if pair.direction == "a_to_b" else pair.xy_a
    # p's nearest point on the other path is q: nothing there is closer.
    assert np.hypot(*(other - p).T).min() == pytest.approx(np.hypot(*np.subtract(p, q)))


def test_brute_force_path_is_bitwise_the_metric() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(400, 2)) * 5, rng.normal(size=(900, 2)) * 5
    assert hp.hausdorff_pair(a, b).distance_m == hausdorff(a, b)


def test_direction_names_the_far_path() -> None:
    line = np.column_stack([np.linspace(0, 10, 11), np.zeros(11)])
    corner = np.vstack([line, [[5.0, 4.0]]])  # one point of the plan 4 m off the demo
    pair = hp.hausdorff_pair(corner, line)
    assert pair.direction == "a_to_b" and pair.xy_a == (5.0, 4.0) and pair.xy_b == (5.0, 0.0)
    flipped = hp.hausdorff_pair(line, corner)
    assert flipped.direction == "b_to_a" and flipped.xy_b == (5.0, 4.0)
    assert flipped.distance_m == 4.0


@pytest.mark.parametrize(
    ("a", "match"),
    [
        (np.zeros((0, 2)), "a is empty"),
        (np.zeros((3, 3)), r"shape \(N, 2\)"),
        (np.array([[0.0, 0.0], [np.nan, 1.0]]), "non-finite values .* row 1"),
    ],
)
def test_bad_input_is_named(a: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        hp.hausdorff_pair(a, np.zeros((2, 2)))
