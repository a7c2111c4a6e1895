"""Compliance percentages, CDF and per-tag breakdowns on hand-made distances (metres)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.eval import ComplianceSummary, breakdown, cdf, default_thresholds, summarise


def test_default_thresholds() -> None:
    t = default_thresholds()
    assert t.shape == (201,)
    assert t[0] == 0.0
    assert t[-1] == 10.0
    np.testing.assert_allclose(np.diff(t), 0.05)
    # The paper's two thresholds are hit exactly, not as 1.0000000000000002.
    assert 1.0 in t
    assert 3.0 in t
    assert default_thresholds(2.0, 0.5).tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]


def test_cdf_counts_ties_as_within() -> None:
    d = [0.5, 1.0, 1.0, 2.0, 3.0, np.inf]
    got = cdf(d, [0.0, 0.5, 0.99, 1.0, 2.5, 3.0, 100.0])
    np.testing.assert_allclose(got, 100 * np.array([0, 1, 1, 3, 4, 5, 5]) / 6)


def test_cdf_default_thresholds_and_monotone() -> None:
    rng = np.random.default_rng(0)
    got = cdf(rng.exponential(2.0, size=500))
    assert got.shape == (201,)
    assert np.all(np.diff(got) >= 0)
    assert 0.0 <= got[0] <= got[-1] <= 100.0


def test_cdf_empty_is_nan() -> None:
    assert np.isnan(cdf([], [0.0, 1.0])).all()


def test_summarise_ties_at_eps_and_deviation() -> None:
    s = summarise([0.2, 1.0, 1.0000001, 3.0, 3.5])
    # 1.0 is compliant, 1.0000001 is not; 3.0 is not a deviation, 3.5 is.
    assert (s.n, s.pct_compliant, s.pct_deviation, s.median) == (5, 40.0, 20.0, 1.0000001)
    assert s.p90 == pytest.approx(3.3)
    assert isinstance(s, ComplianceSummary)


def test_summarise_custom_thresholds_and_percentiles() -> None:
    s = summarise([1, 2, 3, 4], eps=2.0, deviation=2.5)
    assert (s.n, s.pct_compliant, s.pct_deviation) == (4, 50.0, 50.0)
    assert s.median == pytest.approx(2.5)
    assert s.p90 == pytest.approx(np.percentile([1, 2, 3, 4], 90))
    assert (s.eps, s.deviation) == (2.0, 2.5)


def test_summarise_empty_is_nan_safe() -> None:
    s = summarise([])
    assert s.n == 0
    assert all(math.isnan(x) for x in (s.pct_compliant, s.pct_deviation, s.median, s.p90))


def test_summarise_failed_plans_as_inf() -> None:
    s = summarise([0.5, 2.0, np.inf, np.inf])
    assert (s.pct_compliant, s.pct_deviation) == (25.0, 50.0)
    assert s.median == np.inf
    assert s.p90 == np.inf
    assert summarise([1.0, 2.0, np.inf]).median == 2.0


def test_summary_is_frozen() -> None:
    s = summarise([1.0])
    with pytest.raises(AttributeError):
        s.n = 3  # type: ignore[misc]


@pytest.mark.parametrize("bad", [[1.0, np.nan], [-0.1, 1.0]])
def test_rejects_nan_and_negative(bad) -> None:
    with pytest.raises(ValueError, match="distances"):
        summarise(bad)
    with pytest.raises(ValueError, match="distances"):
        cdf(bad, [1.0])


def test_breakdown_multi_label() -> None:
    d = [0.5, 1.0, 3.0, 4.0]
    labels = [["crowd", "night"], ["crowd"], ["corridor", "night", "night"], "crowd"]
    out = breakdown(d, labels)
    assert list(out) == ["corridor", "crowd", "night"]
    assert out["crowd"] == summarise([0.5, 1.0, 4.0])
    assert out["night"] == summarise([0.5, 3.0])  # the repeated tag counts once
    assert out["corridor"].n == 1
    assert out["corridor"].pct_deviation == 0.0  # exactly 3.0 m is not a deviation
    assert out["crowd"].pct_compliant == pytest.approx(200 / 3)


def test_breakdown_passes_thresholds_and_checks_lengths() -> None:
    out = breakdown([1.5, 2.5], [["a"], ["a"]], eps=2.0, deviation=2.0)
    assert (out["a"].pct_compliant, out["a"].pct_deviation, out["a"].eps) == (50.0, 50.0, 2.0)
    assert breakdown([1.0], [[]]) == {}
    with pytest.raises(ValueError, match="one entry per distance; got 1 labels for 2"):
        breakdown([1.0, 2.0], [["a"]])
