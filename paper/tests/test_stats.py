"""Tests for paper.stats: mean ± 95% t CI over seeds, comparisons, curve numbers."""

from __future__ import annotations

import math

import pytest
from scipy import stats

from paper.stats import auc, compare, early_late, first_reach, format_ci, mean_ci


def test_mean_ci_matches_the_t_distribution():
    values = [0.2, 0.4, 0.9]
    ci = mean_ci(values)
    s = stats.tstd(values)
    assert ci.mean == pytest.approx(0.5)
    assert ci.n == 3
    assert ci.half_width == pytest.approx(stats.t.ppf(0.975, 2) * s / math.sqrt(3))
    assert ci.half_width == pytest.approx(4.302653 * s / math.sqrt(3), rel=1e-6)
    assert mean_ci(values, 0.9).half_width < ci.half_width
    assert math.isnan(mean_ci([1.0]).half_width) and mean_ci([]).n == 0
    assert mean_ci([1.0, float("nan"), 3.0]).n == 2
    assert format_ci(mean_ci([1.0])) == "1.00 (n=1)"
    assert format_ci(mean_ci([])) == "–"
    with pytest.raises(ValueError, match="confidence"):
        mean_ci(values, 1.5)


def test_compare_and_curve_helpers():
    assert compare([0.9, 1.0, 0.95], [0.0, 0.1, 0.05]) == "higher"
    assert compare([0.0, 0.1, 0.05], [0.9, 1.0, 0.95]) == "lower"
    assert compare([0.0, 1.0, 0.5], [0.4, 0.6, 0.5]) == "overlap"
    assert compare([1.0], [0.0]) == "overlap"  # no interval with one seed
    assert first_reach([(2000, 0.9), (1000, 0.5)], 0.8) == 2000.0
    assert first_reach([], 0.8) is None
    assert early_late([(0, 8.0), (50, 6.0), (100, 2.0)], 0.25) == (8.0, 2.0)
    assert all(math.isnan(v) for v in early_late([]))
    assert auc([(1000, 0.2), (2000, 0.6)]) == pytest.approx(0.4) and math.isnan(auc([]))
