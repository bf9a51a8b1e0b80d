"""The semi-MDP discount at a matched horizon: ``gamma**k`` against a constant gamma per
decision, each at gamma 0.99 and 0.999 per env step (``conf/experiment/smdp_horizon.yaml``).

At gamma 0.99 the two forms differ in horizon as much as in form (``0.99**10 = 0.90`` per
10-step decision against 0.99); ``gamma**k`` at 0.999 has the constant arm's horizon at 0.99.

Examples:
    >>> SPEC.group_by
    ('env.name', 'level', 'action_space.smdp', 'algo.gamma', 'total_env_steps')
"""

from __future__ import annotations

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat
from paper.runs import ResultSet, floats
from paper.stats import compare
from paper.tables import final_table

__all__ = ["SPEC", "PAIRS"]

PAIRS = (
    (("True", "0.999"), ("False", "0.99"), "gamma**k at 0.999 (matched horizon)"),
    (("True", "0.99"), ("False", "0.99"), "gamma**k at 0.99 (today's default)"),
    (("True", "0.999"), ("True", "0.99"), "gamma**k at 0.999 against 0.99"),
)
"""The comparisons reported: ``(smdp, gamma)`` of the first arm, of the second, and a name."""


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """Per task (and level) and budget, each pair of :data:`PAIRS`: final eval success and
    training-episode success (last 25%); no verdict (the paper has no result)."""
    groups = rs.groups()
    out: list[str] = []
    settings = sorted({(k[0], k[1], k[4]) for k in groups})
    for env, level, budget in settings:
        where = env.replace("ContinuousWorld-", "") + (f" level {level}" if level != "-" else "")
        for first, second, name in PAIRS:
            a = groups.get((env, level, *first, budget))
            b = groups.get((env, level, *second, budget))
            if not (a and b):
                continue
            for k, what in (
                ("success_rate", "final eval success"),
                ("train_success_late", "training-episode success (last 25%)"),
            ):
                d = compare(floats(a, k), floats(b, k))
                other = f"{'gamma**k' if second[0] == 'True' else 'constant gamma'} at {second[1]}"
                out.append(
                    f"{where}: {name}, {what} {stat(a, k)}, is {WORDS[d]} {other} {stat(b, k)}."
                )
    return out


SPEC = ExperimentSpec(
    name="smdp_horizon",
    title="8. Semi-MDP discount at a matched horizon",
    group_by=("env.name", "level", "action_space.smdp", "algo.gamma", "total_env_steps"),
    finding="Not tested in the paper; a fair test of the semi-MDP discount compares the two "
    "forms at the same effective horizon.",
    tabulate=final_table,
    judge=judge,
)
