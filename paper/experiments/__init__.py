"""The paper's experiments, one module each: its spec (preset, compared settings, the
paper's finding) with its own table and verdicts.

:data:`EXPERIMENTS` lists them in the order of ``docs/results.md``. The prose the page shows
around an experiment's numbers (its setup, why it has not been run, notes on its runs) is
data, kept beside its results in ``paper/results/<experiment>/`` (:mod:`paper.notes`).

Examples:
    >>> list(EXPERIMENTS)[:2]
    ['paper_search', 'paper_transfer']
    >>> EXPERIMENTS["paper_fetch"].command
    'python scripts/train.py -m experiment=paper_fetch'
"""

from __future__ import annotations

from paper.experiments import (
    beta,
    fetch,
    fetch_pick_and_place,
    search,
    search_ladder,
    smdp,
    smdp_horizon,
    time_penalty,
    transfer,
)
from paper.experiments.spec import ExperimentSpec

__all__ = ["EXPERIMENTS", "PAPER_SEEDS", "README_EXPERIMENTS", "ExperimentSpec", "spec_of"]

PAPER_SEEDS = (894492, 101745, 828267, 782861, 412907, 219180, 489237, 584400, 716014, 734948)
"""The ten seeds of every experiment in the paper (METHOD.md)."""

EXPERIMENTS: dict[str, ExperimentSpec] = {
    module.SPEC.name: module.SPEC
    for module in (
        search,
        transfer,
        beta,
        time_penalty,
        smdp,
        fetch,
        search_ladder,
        smdp_horizon,
        fetch_pick_and_place,
    )
}
"""Every experiment by name, in the page's order."""

README_EXPERIMENTS = ("paper_search", "paper_smdp")
"""The experiment whose table the README shows: the first of these that has results (else
the first experiment that has any)."""


def spec_of(name: str) -> ExperimentSpec:
    """The experiment called ``name``; a one-line error naming the others otherwise.

    Examples:
        >>> spec_of("paper_beta").title
        '3. Beta sweep (FAVAE information bottleneck)'
    """
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; pick one of {', '.join(EXPERIMENTS)}")
    return EXPERIMENTS[name]
