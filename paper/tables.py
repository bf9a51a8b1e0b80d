"""Markdown tables of an experiment's results, and the labels of its compared settings.

The building blocks every experiment's table shares (:func:`markdown_table`, column labels,
budgets in words) and the table most experiments use, :func:`final_table`: one row per
compared setting with final eval success and return, AUC, training-episode success and
costs, each as mean ± 95% CI over seeds. Experiments with a table of their own define it in
their module under :mod:`paper.experiments`.

Examples:
    >>> print(markdown_table(["a", "b"], [["1", "2"]]))
    | a | b |
    |---|---|
    | 1 | 2 |
    >>> format_budget("300000")
    '300,000 env steps'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from paper.runs import DECODER_FIELDS, GROUP_DEFAULTS, ResultSet, floats, sort_key
from paper.stats import auc, format_ci, mean_ci


class GroupedSpec(Protocol):
    """What the tables read of an experiment spec: the config keys its runs are grouped by
    (:class:`paper.experiments.spec.ExperimentSpec` has them).

    Examples:
        >>> from types import SimpleNamespace
        >>> group_columns(SimpleNamespace(group_by=["seed"]))
        ['seed']
    """

    group_by: Sequence[str]


__all__ = [
    "LABELS",
    "SHOWN_WHEN_SET",
    "markdown_table",
    "format_budget",
    "budget_tails",
    "group_columns",
    "without_default_columns",
    "setting_label",
    "final_table",
    "final_table_with_decoders",
]

LABELS = {
    "env.name": "task",
    "env.demo_env": "decoder demos",
    "env.sparse": "sparse reward",
    "env.time_penalty": "time penalty",
    "algo.name": "algo",
    "action_space.name": "action space",
    "action_space.smdp": "SMDP discount",
    "decoder.model.beta": "beta",
    "total_env_steps": "budget (env steps)",
    "decoder.model.epochs": "decoder epochs",
    "decoder.model.units": "decoder units",
    "algo.clip_targets": "TD targets clipped",
    "algo.q_init": "critic init",
    "algo.gamma": "gamma",
    "algo.reward_scale": "reward scale",
    "algo.prior": "prior",
    "algo.prior_coef": "prior weight",
}
"""Column headers of group keys (a key without one is its own header)."""

SHOWN_WHEN_SET = ("algo.clip_targets", "algo.q_init")
"""Group keys of ablations: their columns (and plot labels) appear only once a run sets
them (to a value other than :data:`~paper.runs.GROUP_DEFAULTS`')."""


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub markdown table.

    Examples:
        >>> print(markdown_table(["a"], [["x"], ["y"]]))
        | a |
        |---|
        | x |
        | y |
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def format_budget(value: str) -> str:
    """``"300000"`` -> ``"300,000 env steps"`` (a budget group value).

    Examples:
        >>> format_budget("1e6"), format_budget("?")
        ('1,000,000 env steps', '? env steps')
    """
    try:
        return f"{int(float(value)):,} env steps"
    except ValueError:
        return f"{value} env steps"


def budget_tails(groups: Mapping[tuple[str, ...], Any], start: int) -> list[tuple[str, ...]]:
    """The distinct ``key[start:]`` of the groups, shortest budget first: ``(budget,)`` where
    the experiment groups by budget last, ``()`` where it does not.

    Examples:
        >>> budget_tails({("a", "x", "1000000"): [], ("b", "x", "300000"): []}, 2)
        [('300000',), ('1000000',)]
    """
    return sorted({k[start:] for k in groups}, key=lambda b: sort_key(b[0]) if b else (0, 0.0, ""))


def group_columns(spec: GroupedSpec) -> list[str]:
    """The column headers of the experiment's group keys."""
    return [LABELS.get(k, k) for k in spec.group_by]


def _is_unset(key: str, value: str) -> bool:
    return key in SHOWN_WHEN_SET and value == str(GROUP_DEFAULTS[key])


def without_default_columns(
    spec: GroupedSpec, header: list[str], rows: list[list[str]]
) -> tuple[list[str], list[list[str]]]:
    """``header`` and ``rows`` without the :data:`SHOWN_WHEN_SET` columns no run sets."""
    drop = {
        i
        for i, key in enumerate(spec.group_by)
        if key in SHOWN_WHEN_SET and all(_is_unset(key, row[i]) for row in rows)
    }
    keep = [i for i in range(len(header)) if i not in drop]
    return [header[i] for i in keep], [[row[i] for i in keep] for row in rows]


def setting_label(spec: GroupedSpec, key: tuple[str, ...]) -> str:
    """A compared setting in words, for plot legends: its group values joined by ``/``
    (ablation keys named, and only where set; task names without ``ContinuousWorld-``)."""
    if len(key) == 1:
        return f"{LABELS.get(spec.group_by[0], spec.group_by[0])} {key[0]}"
    parts = [
        f"{LABELS.get(name, name)} {value}" if name in SHOWN_WHEN_SET else value
        for name, value in zip(spec.group_by, key)
        if value != "-" and not _is_unset(name, value)
    ]
    return " / ".join(k.replace("ContinuousWorld-", "") for k in parts)


def final_table(spec: GroupedSpec, rs: ResultSet, decoder_columns: bool = False) -> str:
    """One row per compared setting: seeds, final eval success and return, eval success AUC,
    training-episode success over the last 25% of env steps, eval chunk length, env steps
    and train wall time per run; with ``decoder_columns``, the setting's decoder too (its
    build report's capacity, held-out KL, MSE and exact-length rate)."""
    header = [
        *group_columns(spec),
        "seeds",
        "final eval success",
        "final eval return",
        "eval success AUC",
        "train-episode success, last 25%",
        "eval chunk length",
        "env steps per run",
        "train wall s per run",
    ]
    if decoder_columns:
        header += [
            "decoder C per ladder",
            "decoder val KL per ladder",
            "decoder val MSE",
            "decoder val exact length",
        ]
    rows = []
    for key, runs in rs.groups().items():
        aucs = [auc(rs.curve(r["run"], "eval", "success_rate")) for r in runs]
        rows.append(
            [
                *key,
                str(len(runs)),
                format_ci(mean_ci(floats(runs, "success_rate"))),
                format_ci(mean_ci(floats(runs, "return_mean")), 1),
                format_ci(mean_ci(aucs)),
                format_ci(mean_ci(floats(runs, "train_success_late"))),
                format_ci(mean_ci(floats(runs, "macro_length_mean")), 1),
                format_ci(mean_ci(floats(runs, "env_steps")), 0),
                format_ci(mean_ci(floats(runs, "train_wall_time_s")), 0),
            ]
        )
        if decoder_columns:  # one decoder per setting, shared by its seeds
            rows[-1] += [runs[0].get(k) or "?" for k in DECODER_FIELDS]
    return markdown_table(header, rows)


def final_table_with_decoders(spec: GroupedSpec, rs: ResultSet) -> str:
    """:func:`final_table` with each setting's decoder (experiments that vary the decoder)."""
    return final_table(spec, rs, decoder_columns=True)
