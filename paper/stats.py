"""Statistics over seeds: means with t-distribution confidence intervals, comparisons, and
numbers read off learning curves.

Examples:
    >>> ci = mean_ci([0.2, 0.4, 0.6])
    >>> round(ci.mean, 3), ci.n, round(ci.half_width, 3)
    (0.4, 3, 0.497)
    >>> format_ci(ci)
    '0.40 ± 0.50'
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["CI", "mean_ci", "format_ci", "compare", "first_reach", "early_late", "auc"]


@dataclass(frozen=True)
class CI:
    """A mean with the half width of its confidence interval (t-distribution).

    ``half_width`` is ``nan`` for fewer than 2 values (no interval can be given).

    Examples:
        >>> CI(1.0, 0.5, 4, 0.3).low
        0.5
    """

    mean: float
    half_width: float
    n: int
    std: float

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width


def mean_ci(values: Iterable[float], confidence: float = 0.95) -> CI:
    """Mean ± ``t_{n-1, (1+confidence)/2} * s / sqrt(n)`` of ``values`` (NaNs dropped).

    Examples:
        >>> mean_ci([1.0, 1.0]).half_width
        0.0
        >>> math.isnan(mean_ci([3.0]).half_width)
        True
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    arr = np.asarray([float(v) for v in values], dtype=float)
    arr = arr[~np.isnan(arr)]
    n = int(arr.size)
    if n == 0:
        return CI(math.nan, math.nan, 0, math.nan)
    mean = float(arr.mean())
    if n < 2:
        return CI(mean, math.nan, 1, math.nan)
    from scipy import stats

    std = float(arr.std(ddof=1))
    half = float(stats.t.ppf(0.5 + confidence / 2.0, n - 1) * std / math.sqrt(n))
    return CI(mean, half, n, std)


def format_ci(ci: CI, digits: int = 2) -> str:
    """``"mean ± half"`` (``"mean (n=1)"`` without an interval, ``"–"`` without values).

    Examples:
        >>> format_ci(mean_ci([1.0])), format_ci(mean_ci([]))
        ('1.00 (n=1)', '–')
    """
    if ci.n == 0:
        return "–"
    if math.isnan(ci.half_width):
        return f"{ci.mean:.{digits}f} (n=1)"
    return f"{ci.mean:.{digits}f} ± {ci.half_width:.{digits}f}"


def compare(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> str:
    """``"higher"``, ``"lower"`` (``a`` vs ``b``; the CIs do not overlap) or ``"overlap"``.

    Examples:
        >>> compare([0.9, 0.95, 1.0], [0.1, 0.0, 0.05])
        'higher'
        >>> compare([0.5, 0.1], [0.3, 0.4])
        'overlap'
    """
    ca, cb = mean_ci(a, confidence), mean_ci(b, confidence)
    if ca.n < 2 or cb.n < 2:
        return "overlap"
    if ca.low > cb.high:
        return "higher"
    if ca.high < cb.low:
        return "lower"
    return "overlap"


def first_reach(curve: Sequence[tuple[float, float]], threshold: float) -> float | None:
    """The first evaluation's env steps at which the value reached ``threshold``.

    Examples:
        >>> first_reach([(1000, 0.2), (2000, 0.85), (3000, 0.9)], 0.8)
        2000.0
        >>> first_reach([(1000, 0.2)], 0.8) is None
        True
    """
    for step, value in sorted(curve):
        if value >= threshold:
            return float(step)
    return None


def early_late(curve: Sequence[tuple[float, float]], fraction: float = 0.25) -> tuple[float, float]:
    """Mean value over the first and over the last ``fraction`` of a curve's env steps.

    Examples:
        >>> early_late([(0, 10.0), (1, 10.0), (2, 6.0), (3, 4.0)], 0.25)
        (10.0, 4.0)
    """
    if not curve:
        return math.nan, math.nan
    pts = np.asarray(sorted(curve), dtype=float)
    lo, hi = pts[0, 0], pts[-1, 0]
    span = hi - lo
    early = pts[pts[:, 0] <= lo + fraction * span, 1]
    late = pts[pts[:, 0] >= hi - fraction * span, 1]
    return float(early.mean()), float(late.mean())


def auc(curve: Sequence[tuple[float, float]]) -> float:
    """Mean of a curve over its evaluations (the normalised area under it).

    Examples:
        >>> auc([(1000, 0.0), (2000, 0.5), (3000, 1.0)])
        0.5
        >>> math.isnan(auc([]))
        True
    """
    if not curve:
        return math.nan
    return float(np.mean([v for _, v in curve]))
