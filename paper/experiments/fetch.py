"""Experiment 6: Fetch: EASRL-SAC on a pick-and-place decoder against SAC + HER on
primitive actions, on FetchReach / FetchPush / FetchPickAndPlace
(``conf/experiment/paper_fetch.yaml``).

Group keys: task, action space, budget, decoder units, decoder epochs, and the critic
ablation (``algo.clip_targets``, ``algo.q_init``). Arms are compared at equal budget.

Examples:
    >>> describe(("FetchReach", "latent", "4000", "[12, 8, 4]", "1000", "True", "-20.0"))
    'decoder [12, 8, 4] x 1000 epochs, TD targets clipped, critic init -20.0'
"""

from __future__ import annotations

from collections.abc import Mapping

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat, tag
from paper.runs import ResultSet, floats, sort_key
from paper.stats import compare, first_reach, format_ci, mean_ci
from paper.tables import format_budget, group_columns, markdown_table, without_default_columns

GOAL = ("FetchPickAndPlace", 0.8, 200_000)
"""The project's headline goal: EASRL-SAC reaches this eval success on this task within
this many env steps."""

DEFAULT_CRITIC = ("False", "default")
"""``(algo.clip_targets, algo.q_init)`` of the preset: the critic ablation's off values."""


def describe(key: tuple[str, ...]) -> str:
    """An EASRL Fetch row's decoder and, where it is not the preset's, its critic."""
    units, epochs, clip, q_init = key[3:7]
    parts = [f"decoder {units} x {epochs} epochs"]
    if clip != DEFAULT_CRITIC[0]:
        parts.append("TD targets clipped")
    if q_init != DEFAULT_CRITIC[1]:
        parts.append(f"critic init {q_init}")
    return ", ".join(parts)


def tabulate(spec: ExperimentSpec, rs: ResultSet) -> str:
    """One row per setting: how many runs reached ``spec.threshold`` eval success and after
    how many env steps, final and best eval success, the training chunk length over the
    last 25% of env steps, env steps per run (critic-ablation columns only once set)."""
    header = [
        *group_columns(spec),
        "seeds",
        f"reached {spec.threshold:g} success",
        f"env steps to {spec.threshold:g} (reached runs)",
        "final eval success",
        "best eval success",
        "train chunk length, last 25%",
        "env steps per run",
    ]
    rows = []
    for key, runs in rs.groups().items():
        evals = [rs.curve(r["run"], "eval", "success_rate") for r in runs]
        reach = [first_reach(curve, spec.threshold) for curve in evals]
        hit = [s for s in reach if s is not None]
        best = [max(v for _, v in curve) for curve in evals if curve]
        rows.append(
            [
                *key,
                str(len(runs)),
                f"{len(hit)}/{len(runs)}",
                format_ci(mean_ci(hit), 0) if hit else "never",
                format_ci(mean_ci(floats(runs, "success_rate"))),
                format_ci(mean_ci(best)),
                format_ci(mean_ci(floats(runs, "train_macro_late")), 1),
                format_ci(mean_ci(floats(runs, "env_steps")), 0),
            ]
        )
    return markdown_table(*without_default_columns(spec, header, rows))


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """Each EASRL setting against the preset's SAC+HER at equal budget: final success
    (the paper expects EASRL higher) and, where both arms always reach ``spec.threshold``,
    env steps to it (expected lower); then whether the :data:`GOAL` was met."""
    groups = rs.groups()
    out: list[str] = []
    settings = {k[3:] for k in groups if k[1] == "latent"}
    for key in sorted(
        (k for k in groups if k[1] == "latent"),
        key=lambda k: (k[0], sort_key(k[2]), k[3], sort_key(k[4]), k[5:]),
    ):
        task, _, budget = key[:3]
        mine = groups[key]
        base = groups.get((task, "primitive", budget, "-", "-", *DEFAULT_CRITIC))
        at = f" at {format_budget(budget)}" if budget else ""
        name = f"EASRL-SAC ({describe(key)})" if len(settings) > 1 else "EASRL-SAC"
        if base:
            d = compare(floats(mine, "success_rate"), floats(base, "success_rate"))
            out.append(
                f"{task}{at}: {name} final success {stat(mine)} is "
                f"{WORDS[d]} SAC+HER {stat(base)}: {tag(d, 'higher')}."
            )
            speed = [
                [
                    first_reach(rs.curve(r["run"], "eval", "success_rate"), spec.threshold)
                    for r in runs
                ]
                for runs in (mine, base)
            ]
            if all(s is not None for arm in speed for s in arm):  # both always reach it
                d = compare(*speed)
                out.append(
                    f"{task}{at}: env steps to {spec.threshold:g} success, {name} "
                    f"{format_ci(mean_ci(speed[0]), 0)} are {WORDS[d]} SAC+HER "
                    f"{format_ci(mean_ci(speed[1]), 0)}: {tag(d, 'lower')}."
                )
    return out + goal_verdicts(rs, groups)


def goal_verdicts(
    rs: ResultSet, groups: Mapping[tuple[str, ...], list[dict[str, str]]]
) -> list[str]:
    """Whether EASRL-SAC met :data:`GOAL` in the runs that had the full budget, per setting."""
    task, threshold, budget = GOAL
    by_setting: dict[tuple[str, ...], list[dict[str, str]]] = {}
    for key, runs in groups.items():
        if key[:2] == (task, "latent") and float(key[2] or 0) >= budget:
            by_setting.setdefault(key, []).extend(runs)
    out = []
    for key, full in sorted(by_setting.items(), key=lambda kv: (kv[0][3], sort_key(kv[0][4]))):
        reached = [first_reach(rs.curve(r["run"], "eval", "success_rate"), threshold) for r in full]
        hit = [s for s in reached if s is not None and s <= budget]
        best = max(
            max((v for _, v in rs.curve(r["run"], "eval", "success_rate")), default=0.0)
            for r in full
        )
        status = (
            f"**met** in {len(hit)} of {len(full)} runs"
            if hit
            else f"**not met** in any of {len(full)} run(s) (best eval success {best:.2f})"
        )
        out.append(
            f"Goal (EASRL-SAC reaches {threshold:g} eval success on {task} within "
            f"{budget:,} env steps), {describe(key)}: {status}."
        )
    return out


SPEC = ExperimentSpec(
    name="paper_fetch",
    title="6. Fetch: pick-and-place decoder on FetchReach / FetchPush / FetchPickAndPlace",
    group_by=(
        "env.name",
        "action_space.name",
        "total_env_steps",
        "decoder.model.units",
        "decoder.model.epochs",
        "algo.clip_targets",
        "algo.q_init",
    ),
    finding="EASRL (RobotHand in the paper) learns the target tasks faster than "
    "primitive-action RL.",
    tabulate=tabulate,
    judge=judge,
    threshold=0.8,
)
