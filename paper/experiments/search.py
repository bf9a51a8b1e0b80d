"""Experiment 1: on a search-heavy task, EASRL against primitive-action RL and the other
baselines (``conf/experiment/paper_search.yaml``).

Examples:
    >>> SPEC.group_by[2:]
    ('algo.gamma', 'algo.reward_scale', 'algo.prior', 'algo.prior_coef', 'total_env_steps')
"""

from __future__ import annotations

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat, tag
from paper.runs import ResultSet, floats
from paper.stats import compare
from paper.tables import LABELS, final_table, format_budget

SETTING = ("algo.name", "algo.gamma", "algo.reward_scale", "total_env_steps")
"""The group keys a baseline shares with the EASRL arm it is compared with."""
PRIOR = ("algo.prior", "algo.prior_coef")
"""EASRL's own variants: each is compared with the baselines of its setting."""


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """EASRL (``latent``, each prior arm) against each baseline of its algo, discount and
    reward scale at its own budget: final eval success and training-episode success (last
    25%); the paper expects EASRL higher."""
    groups = rs.groups()
    index = {k: i for i, k in enumerate(spec.group_by)}
    space = index["action_space.name"]

    def setting(key: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(key[index[k]] for k in SETTING)

    out: list[str] = []
    for key, mine in groups.items():
        if key[space] != "latent":
            continue
        algo, budget = key[index["algo.name"]], key[index["total_env_steps"]]
        extra = ", ".join(
            f"{LABELS.get(k, k)} {key[index[k]]}"
            for k in (*SETTING[1:-1], *PRIOR)
            if key[index[k]] not in ("-", "none")
        )
        at = f"At {format_budget(budget)} ({extra}), EASRL-{algo.upper()}"
        for other_key, runs in groups.items():
            if setting(other_key) != setting(key) or other_key[space] == "latent":
                continue
            other = f"{algo}/{other_key[space]}"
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
    group_by=(
        "algo.name",
        "action_space.name",
        "algo.gamma",
        "algo.reward_scale",
        "algo.prior",
        "algo.prior_coef",
        "total_env_steps",
    ),
    finding="EASRL outperforms primitive-action RL and the other baselines on tasks that "
    "need much search.",
    tabulate=final_table,
    judge=judge,
    pinned=("algo.gamma", "algo.reward_scale", "algo.prior_coef"),
)
