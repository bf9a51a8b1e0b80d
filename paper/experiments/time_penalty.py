"""Experiment 4: the executed macro-action length over training, with and without a
per-step penalty (``conf/experiment/paper_time_penalty.yaml``).

Examples:
    >>> penalty_arm(("False", "0.0", "300000"))
    (True, 'distance penalty -|p - g|')
    >>> SPEC.setting_label(("True", "1.0", "300000"))
    'constant penalty -1, 300,000 env steps'
"""

from __future__ import annotations

import numpy as np

from paper.experiments.spec import ExperimentSpec, Panel
from paper.experiments.wording import WORDS
from paper.runs import ResultSet, floats
from paper.stats import compare, format_ci, mean_ci
from paper.tables import format_budget, group_columns, markdown_table

PANELS: tuple[Panel, ...] = (
    ("train", "macro_length", "train chunk length (env steps)"),
    ("eval", "success_rate", "eval success rate"),
)


def penalty_arm(key: tuple[str, ...]) -> tuple[bool, str]:
    """Whether the arm ``(env.sparse, env.time_penalty[, budget])`` has a per-step penalty,
    and its name."""
    sparse, penalty = key[0] == "True", float(key[1] or 0.0) if len(key) > 1 else 0.0
    if not sparse:
        return True, "distance penalty -|p - g|" + (f" and -{penalty:g}" if penalty else "")
    if penalty:
        return True, f"constant penalty -{penalty:g}"
    return False, "no per-step penalty"


def name_setting(spec: ExperimentSpec, key: tuple[str, ...]) -> str:
    """An arm by its per-step term, and its budget."""
    arm = penalty_arm(key)[1]
    return f"{arm}, {format_budget(key[2])}" if len(key) > 2 else arm


def tabulate(spec: ExperimentSpec, rs: ResultSet) -> str:
    """One row per arm: the training chunk length over the first and the last 25% of env
    steps and its change, final eval success and return."""
    header = [
        *group_columns(spec),
        "seeds",
        "train chunk length, first 25%",
        "last 25%",
        "change (last - first)",
        "final eval success",
        "final eval return",
    ]
    rows = []
    for key, runs in rs.groups().items():
        first = floats(runs, "train_macro_early")
        last = floats(runs, "train_macro_late")
        rows.append(
            [
                *key,
                str(len(runs)),
                format_ci(mean_ci(first)),
                format_ci(mean_ci(last)),
                format_ci(mean_ci(np.subtract(last, first))),
                format_ci(mean_ci(floats(runs, "success_rate"))),
                format_ci(mean_ci(floats(runs, "return_mean")), 1),
            ]
        )
    return markdown_table(header, rows)


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """Per arm, whether the training chunk length shrinks (the paper's finding for arms with
    a per-step penalty), grows or stays; then each penalty arm's change against the change
    of the arm without one at the same budget."""
    groups = rs.groups()
    out: list[str] = []
    changes = {}
    for key, runs in groups.items():
        changes[key] = np.subtract(
            floats(runs, "train_macro_late"), floats(runs, "train_macro_early")
        )
        diff = mean_ci(changes[key])
        penalty, arm = penalty_arm(key)
        if diff.n < 2:
            word, verdict = "cannot be judged", "(fewer than 2 seeds)"
        elif diff.high < 0:
            word = "shrinks"
            verdict = "**agrees** with the paper" if penalty else "**disagrees** with the paper"
        elif diff.low > 0:
            word = "grows"
            verdict = "**disagrees** with the paper" if penalty else "**agrees** with the paper"
        else:
            word = "does not change measurably (95% CI covers 0)"
            verdict = "**not confirmed**" if penalty else "**agrees** with the paper"
        at = f" ({format_budget(key[2])} per run)" if len(key) > 2 else ""
        out.append(
            f"{arm[0].upper()}{arm[1:]}{at}: the training chunk length {word}: change "
            f"{format_ci(diff)} env steps (n={diff.n}), {verdict}."
        )
    for key in changes:
        # the arm without a per-step term, at the same budget
        free = [k for k in changes if not penalty_arm(k)[0] and k[2:] == key[2:]]
        if free and penalty_arm(key)[0]:
            d = compare(changes[key], changes[free[0]])
            at = f"At {format_budget(key[2])}, b" if len(key) > 2 else "B"
            out.append(
                f"{at}etween the arms, the change with the {penalty_arm(key)[1]} is "
                f"{WORDS[d]} the change without a per-step penalty"
                + (" (the arms are not told apart at this n)." if d == "overlap" else ".")
            )
    return out


SPEC = ExperimentSpec(
    name="paper_time_penalty",
    title="4. Macro-action length with and without a per-step penalty",
    group_by=("env.sparse", "env.time_penalty", "total_env_steps"),
    finding="With a per-step time penalty the executed macro actions get shorter over "
    "training; without it they do not.",
    tabulate=tabulate,
    judge=judge,
    name_setting=name_setting,
    panels=PANELS,
)
