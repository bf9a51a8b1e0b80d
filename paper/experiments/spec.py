"""What one of the paper's experiments is: its preset, its compared settings, the finding
it tests, and how its results are tabulated and judged.

Examples:
    >>> from paper.tables import final_table
    >>> spec = ExperimentSpec(
    ...     name="paper_demo",
    ...     title="0. A demo",
    ...     group_by=("algo.name",),
    ...     finding="PPO learns.",
    ...     tabulate=final_table,
    ... )
    >>> spec.command
    'python scripts/train.py -m experiment=paper_demo'
    >>> spec.setting_label(("ppo",))
    'algo ppo'
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from paper.runs import ResultSet
from paper.tables import setting_label

__all__ = ["ExperimentSpec", "Panel", "CURVE_PANELS", "no_verdicts"]

Panel = tuple[str, str, str]
"""A plot panel: ``(source, metric, y-axis label)``, ``source`` ``"eval"`` or ``"train"``."""

CURVE_PANELS: tuple[Panel, ...] = (
    ("eval", "success_rate", "eval success rate"),
    ("train", "success_rate", "train-episode success rate"),
    ("eval", "return_mean", "eval return"),
)
"""The panels most experiments plot: eval success, training-episode success, eval return."""


def no_verdicts(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """The judge of an experiment with no finding to test: no sentences."""
    return []


@dataclass(frozen=True)
class ExperimentSpec:
    """One of the paper's experiments.

    Attributes:
        name: the preset's name (``conf/experiment/<name>.yaml``) and results folder.
        title: the section title in ``docs/results.md``.
        group_by: dotted config keys whose values tell the compared settings apart.
        finding: the paper's finding, in words.
        tabulate: ``(spec, results) -> markdown``: the experiment's table(s).
        judge: ``(spec, results) -> sentences`` that set our numbers against the finding;
            each holds ``**agrees**``, ``**disagrees**``, ``**inconclusive**`` or ``**not
            confirmed**`` where it tests the finding (the page's summary counts them).
        name_setting: ``(spec, group key) -> label`` of a compared setting in plot legends.
        panels: the curves plotted, one panel each.
        threshold: the success rate an experiment that counts env steps to success uses.
        plot: ``(spec, results, png path) -> path or None``: the experiment's own figure;
            ``None``: the learning curves of :func:`paper.plots.plot_experiment`.
        pinned: config keys whose preset default changed during the experiment's life:
            each run's recorded command carries its own value of each (see
            :func:`paper.runs.run_command`), so the command still reproduces the run.

    Examples:
        >>> from paper.experiments import EXPERIMENTS
        >>> EXPERIMENTS["paper_smdp"].group_by
        ('action_space.smdp', 'action_space.reward_mode', 'total_env_steps')
    """

    name: str
    title: str
    group_by: tuple[str, ...]
    finding: str
    tabulate: Callable[[ExperimentSpec, ResultSet], str]
    judge: Callable[[ExperimentSpec, ResultSet], list[str]] = no_verdicts
    name_setting: Callable[[ExperimentSpec, tuple[str, ...]], str] = setting_label
    panels: tuple[Panel, ...] = CURVE_PANELS
    threshold: float = 0.8
    plot: Callable[[ExperimentSpec, ResultSet, Path], Path | None] | None = None
    pinned: tuple[str, ...] = ()

    @property
    def command(self) -> str:
        """The full multirun command (the preset holds the paper's 10 seeds and budget)."""
        return f"python scripts/train.py -m experiment={self.name}"

    def table(self, rs: ResultSet) -> str:
        """The experiment's markdown table(s) of ``rs``."""
        return self.tabulate(self, rs)

    def verdicts(self, rs: ResultSet) -> list[str]:
        """Sentences that set the numbers of ``rs`` against the paper's finding."""
        return self.judge(self, rs)

    def setting_label(self, key: tuple[str, ...]) -> str:
        """A compared setting (a group key of ``rs.groups()``) in words."""
        return self.name_setting(self, key)
