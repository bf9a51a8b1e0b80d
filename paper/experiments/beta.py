"""Experiment 3: the FAVAE's information bottleneck, beta, swept
(``conf/experiment/paper_beta.yaml``).

Examples:
    >>> SPEC.group_by
    ('env.name', 'decoder.model.beta', 'total_env_steps')
"""

from __future__ import annotations

import math

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat
from paper.runs import ResultSet, floats, sort_key
from paper.stats import compare, mean_ci
from paper.tables import final_table_with_decoders, format_budget

PAPER_BEST = "0.1"
"""The beta that scored best in the paper (a group value of ``decoder.model.beta``)."""


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """Per task and budget, final eval success and training-episode success (last 25%): the
    best beta, and whether :data:`PAPER_BEST` beats the runner-up beyond the 95% CIs (agrees),
    another beta beats it (disagrees), or the CIs overlap (inconclusive)."""
    groups = rs.groups()
    out: list[str] = []
    for task, *budget in sorted(
        {(k[0], *k[2:]) for k in groups},
        key=lambda tb: (tb[0], sort_key(tb[1]) if len(tb) > 1 else 0),
    ):
        at = f" at {format_budget(budget[0])}" if budget else ""
        for metric, what in (
            ("success_rate", "final eval success"),
            ("train_success_late", "training-episode success (last 25%)"),
        ):
            sub = {k[1]: v for k, v in groups.items() if (k[0], *k[2:]) == (task, *budget)}
            means = {b: mean_ci(floats(v, metric)).mean for b, v in sub.items()}
            means = {b: m for b, m in means.items() if not math.isnan(m)}
            if not means:
                continue
            best = max(means, key=lambda b: (means[b], b == PAPER_BEST))
            line = f"{task}{at}, {what}: best beta {best} ({means[best]:.2f})"
            ref = sub.get(PAPER_BEST)
            if len(set(means.values())) == 1:
                line += "; all betas score the same: **inconclusive**."
            elif best == PAPER_BEST:  # best only if it beats the runner-up beyond the CIs
                runner = max((b for b in means if b != best), key=lambda b: means[b])
                d = compare(floats(sub[best], metric), floats(sub[runner], metric))
                line += (
                    "; **agrees** with the paper: it is higher than the runner-up, "
                    f"beta={runner} {stat(sub[runner], metric)}."
                    if d == "higher"
                    else f"; beta={runner} {stat(sub[runner], metric)} is level with it "
                    "(95% CIs overlap): **inconclusive**."
                )
            elif ref:
                d = compare(floats(sub[best], metric), floats(ref, metric))
                line += (
                    f"; beta={PAPER_BEST} scored {stat(ref, metric)}, beta={best} "
                    f"{stat(sub[best], metric)} is {WORDS[d]} it: "
                    + (
                        "**disagrees** with the paper"
                        if d == "higher"
                        else "**inconclusive** (95% CIs overlap)"
                    )
                    + "."
                )
            out.append(line)
    return out


SPEC = ExperimentSpec(
    name="paper_beta",
    title="3. Beta sweep (FAVAE information bottleneck)",
    group_by=("env.name", "decoder.model.beta", "total_env_steps"),
    finding="beta = 0.1 scored best (RobotHand).",
    tabulate=final_table_with_decoders,
    judge=judge,
)
