"""Experiment 5: the semi-MDP discount (bootstrap with gamma^k) on against off
(``conf/experiment/paper_smdp.yaml``). The paper leaves this open, so the verdicts report
the comparison without judging it.

Examples:
    >>> SPEC.group_by
    ('action_space.smdp', 'action_space.reward_mode', 'total_env_steps')
"""

from __future__ import annotations

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat
from paper.runs import ResultSet, floats
from paper.stats import compare
from paper.tables import budget_tails, final_table, format_budget

OFF_ARMS = (
    (("False", "discounted"), "SMDP off (bootstrap only)"),
    (("False", "sum"), "SMDP off (bootstrap and summed rewards)"),
)
"""The arms without the semi-MDP treatment: ``(smdp, reward_mode)`` group values, name."""


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """At each budget, SMDP on against each arm of :data:`OFF_ARMS`: final eval success and
    training-episode success (last 25%), with no verdict (the paper has no result)."""
    groups = rs.groups()
    out: list[str] = []
    for budget in budget_tails(groups, 2):
        on = groups.get(("True", "discounted", *budget))
        at = f"at {format_budget(budget[0])}, " if budget else ""
        for off_key, name in OFF_ARMS:
            off = groups.get((*off_key, *budget))
            if not (on and off):
                continue
            for k, what in (
                ("success_rate", "final eval success"),
                ("train_success_late", "training-episode success (last 25%)"),
            ):
                d = compare(floats(on, k), floats(off, k))
                text = (
                    f"{at}{what}: SMDP on {stat(on, k)} is {WORDS[d]} {name} "
                    f"{stat(off, k)} (the paper has no result to compare with)."
                )
                out.append(text[0].upper() + text[1:])
    return out


SPEC = ExperimentSpec(
    name="paper_smdp",
    title="5. Semi-MDP discount (gamma^k bootstrap) on vs off",
    group_by=("action_space.smdp", "action_space.reward_mode", "total_env_steps"),
    finding="Not tested in the paper (it leaves the discount inside a macro action open); "
    "the semi-MDP treatment is the principled choice.",
    tabulate=final_table,
    judge=judge,
)
