"""The words the experiments' verdicts share: how two arms compare, and whether that agrees
with the paper.

Examples:
    >>> WORDS[compare([0.9, 1.0, 0.95], [0.1, 0.0, 0.05])]
    'higher than'
    >>> tag("higher", expected="higher"), tag("overlap", expected="higher")
    ('**agrees** with the paper', '**inconclusive** (95% CIs overlap)')
    >>> stat([{"success_rate": "0.5"}, {"success_rate": "0.7"}])
    '0.60 ± 1.27 (n=2)'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from paper.runs import floats
from paper.stats import compare, format_ci, mean_ci

__all__ = ["WORDS", "tag", "stat", "compare"]

WORDS = {"higher": "higher than", "lower": "lower than", "overlap": "not distinguishable from"}
""":func:`~paper.stats.compare`'s answers in a sentence: ``a is WORDS[d] b``."""


def tag(direction: str, expected: str) -> str:
    """The verdict on a comparison whose paper's finding is ``expected`` (``"higher"`` or
    ``"lower"``): agrees, disagrees, or inconclusive where the 95% CIs overlap."""
    if direction == "overlap":
        return "**inconclusive** (95% CIs overlap)"
    return "**agrees** with the paper" if direction == expected else "**disagrees** with the paper"


def stat(runs: Sequence[Mapping[str, str]], key: str = "success_rate") -> str:
    """``mean ± half width (n=...)`` of column ``key`` over ``runs``."""
    ci = mean_ci(floats(runs, key))
    return format_ci(ci) if ci.n < 2 else f"{format_ci(ci)} (n={ci.n})"
