"""Learning curves of an experiment: mean and 95% CI band over seeds, per compared setting,
against env steps, one panel per curve of the experiment's spec.

Examples:
    >>> steps_label(1_500_000), steps_label(250_000), steps_label(800)
    ('1.5M', '250k', '800')
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from paper.arms import ARM_COLUMN
from paper.experiments.spec import ExperimentSpec
from paper.runs import ResultSet, sort_key

__all__ = ["plot_experiment", "longest_budget_groups", "mean_curve", "save_figure", "steps_label"]


def mean_curve(
    curves: Sequence[Sequence[tuple[float, float]]], points: int = 25
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The curves interpolated onto ``points`` env steps where all of them are defined, and
    their mean and 95% CI half width there (``None`` without curves).

    Examples:
        >>> grid, mean, half = mean_curve([[(0, 0.0), (10, 1.0)], [(0, 0.0), (10, 0.0)]], 3)
        >>> grid.tolist(), mean.tolist()
        ([0.0, 5.0, 10.0], [0.0, 0.25, 0.5])
    """
    curves = [c for c in curves if len(c) >= 1]
    if not curves:
        return None
    lo = max(c[0][0] for c in curves)
    hi = min(c[-1][0] for c in curves)
    if hi <= lo:
        grid = np.array([hi])
    else:
        grid = np.linspace(lo, hi, points)
    ys = np.stack([np.interp(grid, [p[0] for p in c], [p[1] for p in c]) for c in curves])
    mean = ys.mean(0)
    if len(curves) > 1:
        from scipy import stats

        half = stats.t.ppf(0.975, len(curves) - 1) * ys.std(0, ddof=1) / math.sqrt(len(curves))
    else:
        half = np.zeros_like(mean)
    return grid, mean, half


def save_figure(fig: Any, path: str | os.PathLike) -> Path:
    """Write a matplotlib figure to the PNG ``path`` (its folder created) at the page's
    resolution, close it, and return the path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=70)
    plt.close(fig)
    return path


def steps_label(x: float, _pos: Any = None) -> str:
    """``1.5M``, ``250k``, ``800`` (tick labels for env steps)."""
    if abs(x) >= 1e6:
        return f"{x / 1e6:g}M"
    return f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"


def longest_budget_groups(
    spec: ExperimentSpec, groups: Mapping[tuple[str, ...], list[dict[str, str]]]
) -> dict[tuple[str, ...], list[dict[str, str]]]:
    """The groups to plot: of a setting run at several budgets, only its longest runs.

    A shorter run's curve is, in expectation, the start of the longer one's, so drawing
    both only doubles the lines; the tables keep every budget. The ``arm`` column, where
    grouped by, plays no part in what a setting is here (an arm's name holds its budget):
    every arm of the setting at its longest budget is kept.
    """
    if "total_env_steps" not in spec.group_by:
        return dict(groups)
    at = spec.group_by.index("total_env_steps")
    skip = {at, *(i for i, k in enumerate(spec.group_by) if k == ARM_COLUMN)}

    def setting(key: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(v for i, v in enumerate(key) if i not in skip)

    longest: dict[tuple[str, ...], float] = {}
    for key in groups:
        budget = sort_key(key[at])[1]
        longest[setting(key)] = max(longest.get(setting(key), budget), budget)
    return {k: v for k, v in groups.items() if sort_key(k[at])[1] == longest[setting(k)]}


def plot_experiment(spec: ExperimentSpec, rs: ResultSet, path: str | os.PathLike) -> Path | None:
    """Write the curves of ``rs`` (``spec.panels``, each setting at its longest budget) to
    the PNG ``path``; ``None`` (and no file) where there is nothing to draw."""
    panels = spec.panels
    groups = longest_budget_groups(spec, rs.groups())
    if not groups:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    labels = {key: f"{spec.setting_label(key)} (n={len(runs)})" for key, runs in groups.items()}
    # many settings: one legend under the panels, as many columns as fit the figure's
    # width (about 150 characters at this size), and the figure grows by its rows
    shared_legend = len(groups) > 4
    ncol = max(1, min(4, len(labels), 150 // max(len(t) for t in labels.values())))
    legend_h = 0.17 * math.ceil(len(labels) / ncol) + 0.15 if shared_legend else 0.0
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4 + legend_h))
    drawn = False
    palette = plt.get_cmap("tab10" if len(groups) <= 10 else "tab20").colors
    for gi, (key, runs) in enumerate(groups.items()):
        color = palette[gi % len(palette)]  # no two settings share a colour up to 20
        for ax, (source, metric, ylabel) in zip(axes, panels):
            res = mean_curve([rs.curve(r["run"], source, metric) for r in runs])
            if res is None:
                continue
            grid, mean, half = res
            ax.plot(grid, mean, color=color, label=labels[key])
            ax.fill_between(grid, mean - half, mean + half, color=color, alpha=0.15)
            ax.set_ylabel(ylabel)
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    for ax, (_, metric, _) in zip(axes, panels):
        ax.set_xlabel("env steps (primitive)")
        ax.xaxis.set_major_formatter(FuncFormatter(steps_label))
        ax.grid(alpha=0.3)
        if metric == "success_rate":
            ax.set_ylim(-0.05, 1.05)
    dropped = len(groups) < len(rs.groups())
    fig.suptitle(
        spec.title + (" (each setting at its longest budget)" if dropped else ""), fontsize=9
    )
    if shared_legend:
        handles, drawn_labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, drawn_labels, loc="lower center", ncol=ncol, fontsize=7)
        fig.tight_layout(rect=(0, legend_h / (3.4 + legend_h), 1, 1))
    else:
        axes[0].legend(fontsize=7)
        fig.tight_layout()
    return save_figure(fig, path)
