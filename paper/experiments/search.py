"""Experiment 1: on a search-heavy task, EASRL against primitive-action RL and the other
baselines (``conf/experiment/paper_search.yaml``).

Examples:
    >>> SPEC.group_by
    ('algo.name', 'action_space.name', 'total_env_steps')
"""

from __future__ import annotations

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat, tag
from paper.runs import ResultSet, floats, sort_key
from paper.stats import compare
from paper.tables import final_table, format_budget


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """EASRL (``latent``) against each baseline of its algo at its own budget: final eval
    success and training-episode success (last 25%); the paper expects EASRL higher."""
    groups = rs.groups()
    out: list[str] = []
    for algo, budget in sorted(
        {(k[0], k[2]) for k in groups}, key=lambda ab: (ab[0], sort_key(ab[1]))
    ):
        mine = groups.get((algo, "latent", budget))
        if not mine:
            continue
        at = f"At {format_budget(budget)}, EASRL-{algo.upper()}"
        for key, runs in groups.items():
            if (key[0], key[2]) != (algo, budget) or key[1] == "latent":
                continue
            other = f"{algo}/{key[1]}"
            d = compare(floats(mine, "success_rate"), floats(runs, "success_rate"))
            out.append(
                f"{at} final eval success {stat(mine)} is {WORDS[d]} {other} "
                f"{stat(runs)}: {tag(d, 'higher')}."
            )
            k = "train_success_late"
            d = compare(floats(mine, k), floats(runs, k))
            out.append(
                f"{at} training-episode success (last 25%) {stat(mine, k)} is "
                f"{WORDS[d]} {other} {stat(runs, k)}: {tag(d, 'higher')}."
            )
    return out


SPEC = ExperimentSpec(
    name="paper_search",
    title="1. Search-heavy task (ContinuousWorld-WallGap): EASRL vs baselines",
    group_by=("algo.name", "action_space.name", "total_env_steps"),
    finding="EASRL outperforms primitive-action RL and the other baselines on tasks that "
    "need much search.",
    tabulate=final_table,
    judge=judge,
)
