"""Experiment 9: a skill prior for EASRL-SAC on FetchPickAndPlace. Latent SAC on the
pick-and-place decoder with no prior, the standard ``N(0, I)`` prior or a learned
``p(z | s)`` (the policy kept near it by a KL term, SPiRL's regulariser), against SAC + HER
on primitive actions; FetchPush on the same decoder tests transfer
(``conf/experiment/fetch_pick_and_place.yaml``; ``fetch_pick_and_place_prior.yaml`` runs the
priors with the closed-form pre-tanh KL, ``algo.kl_space=pre_tanh``).

How the KL is measured (``algo.kl_space``), a policy started at the prior
(``algo.prior_init_steps``, SPiRL's start), a TD target without the KL
(``algo.kl_in_target=false``: the KL regularises the policy alone, BRAC's form), a floor on
the executed macro length (``action_space.min_macro_length``; SAC+HER has no macros), demo
replay (``algo.demo_fraction``: that share of every SAC gradient batch drawn from transitions
cut out of the base-task demos, for EASRL-SAC and SAC+HER alike), Q-filtered behaviour cloning
on those demo rows (``algo.bc_weight``, toward ``algo.bc_target``) and each SAC update schedule
(``algo.utd_basis``, ``algo.utd_ratio``, ``algo.actor_every``) make arms of their own; arms
are compared at equal task and budget, and SAC+HER without demo replay is the baseline
wherever it was run.

Examples:
    >>> arm_label("latent", "learned"), arm_label("primitive", "none")
    ('EASRL-SAC + learned prior', 'SAC+HER')
    >>> arm_label("latent", "learned", "pre_tanh", "decisions", "2.0", "2")
    'EASRL-SAC + learned prior (pre-tanh KL) (2 updates per decision, actor every 2nd update)'
    >>> arm_label("latent", "learned", prior_init="1000")
    'EASRL-SAC + learned prior, policy started at the prior (1,000 steps)'
    >>> arm_label("latent", "learned", kl_in_target="False")
    'EASRL-SAC + learned prior, TD target without the KL'
    >>> arm_label("latent", "learned", min_macro_length="3")
    'EASRL-SAC + learned prior, macros >= 3 env steps'
    >>> arm_label("latent", "learned", min_macro_length="3", demo_fraction="0.5")
    'EASRL-SAC + learned prior, macros >= 3 env steps, demo replay (0.5 of each batch)'
    >>> arm_label("primitive", "none", demo_fraction="0.5")
    'SAC+HER, demo replay (0.5 of each batch)'
    >>> arm_label("primitive", "none", demo_fraction="0.5", bc_weight="1.0", bc_target="steps")
    "SAC+HER, demo replay (0.5 of each batch), Q-filtered BC on the demo's steps (weight 1)"
    >>> schedule_label("env_steps", "1.0", "1")
    '1 update per env step'

Each group is also split by the ``arm`` column (:mod:`paper.arms`: the preset and overrides a
run was launched with and its config hash), so runs that differ in any training key are never
pooled; arms that share every named setting are told apart by their ``arm`` where shown. The
equal-information write-up (:func:`equal_information`) gives, per task and arm, the final
policy's success, the median env steps to 0.8 eval success, the mean eval success over the run
and the train wall time, and each arm's paired per-seed differences from the primitive demos
arm (SAC+HER with the pick-and-place demos in replay and Q-filtered BC, :data:`DEMOS_PRESETS`).
"""

from __future__ import annotations

import itertools
import math
import os
import statistics
import textwrap
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from paper.arms import ARM_COLUMN, arm_overrides, arm_preset
from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat, tag
from paper.runs import ResultSet, floats, sort_key
from paper.stats import CI, auc, compare, first_reach, format_ci, mean_ci
from paper.tables import format_budget, markdown_table

__all__ = [
    "SPEC",
    "GOAL",
    "Setting",
    "arm_label",
    "prior_init_label",
    "kl_in_target_label",
    "min_macro_length_label",
    "demo_fraction_label",
    "bc_weight_label",
    "schedule_label",
    "arm_names",
    "baseline",
    "demos_reference",
    "equal_information",
    "paired_differences",
    "tabulate",
    "judge",
    "plot_arms",
]

GOAL = ("FetchPickAndPlace", 0.8, 200_000, 3.0)
"""The project's goal: on this task, within this many env steps, EASRL-SAC's mean final eval
success is at least this, above SAC+HER's (95% CIs apart), and its executed macros are at
least this many env steps long on average (training episodes, last 25% of env steps)."""

DEFAULT_SCHEDULE = ("env_steps", 1.0, 1)
"""``(algo.utd_basis, algo.utd_ratio, algo.actor_every)`` of the preset: one update per env
step, the actor on every update."""

DEFAULT_KL_SPACE = "box"
"""``algo.kl_space`` of ``fetch_pick_and_place.yaml`` (a one-draw estimate of the squashed
latent's KL): an arm that measures the KL otherwise is named."""

DEFAULT_PRIOR_INIT = 0
"""``algo.prior_init_steps`` of the presets: the policy starts where its initialisation puts
it, not at the prior; an arm whose policy was first fitted to the prior is named."""

DEFAULT_KL_IN_TARGET = "True"
"""``algo.kl_in_target`` of the presets, as the group key reads it: the TD target carries
``-alpha * KL`` (SAC's, SPiRL's; runs made before the key existed read it so, through
:data:`paper.runs.GROUP_DEFAULTS`); an arm that bootstraps from ``min Q'`` alone is named."""

DEFAULT_MIN_MACRO_LENGTH = 1
"""``action_space.min_macro_length`` of the presets: each decision executes the decoder's own
length (runs made before the key existed read it so, through
:data:`paper.runs.GROUP_DEFAULTS`; SAC+HER's runs read ``"-"``, through
:data:`paper.runs.NOT_APPLICABLE`); an arm whose macros were floored longer is named."""

DEFAULT_DEMO_FRACTION = 0.0
"""``algo.demo_fraction`` of the presets: every SAC gradient batch is drawn from the replay
buffer alone (runs made before the key existed read it so, through
:data:`paper.runs.GROUP_DEFAULTS`); an arm that drew a share of each batch from the base-task
demos is named, SAC+HER's as well as EASRL-SAC's."""

DEFAULT_BC_WEIGHT = 0.0
"""``algo.bc_weight`` of the presets: no behaviour cloning (runs made before the key existed
read it so, through :data:`paper.runs.GROUP_DEFAULTS`); an arm whose actor also cloned the
demo rows of each batch is named."""

PRIOR_ORDER = ("none", "standard", "learned")
"""The priors in the order the table and verdicts list their arms."""

_BASIS_WORDS = {"env_steps": "env step", "decisions": "decision", "transitions": "transition"}


class Setting(NamedTuple):
    """A group key of this experiment (the values of ``SPEC.group_by``), by name.

    Examples:
        >>> key = Setting(
        ...     "FetchPush", "latent", "learned", "box", "env_steps", "1.0", "1", "0", "True", "1",
        ...     "0.0", "0.0", "window", "2e5", "fetch_push_prior #0123abcd",
        ... )
        >>> key.recipe[-3:]
        ('0.0', '0.0', 'window')
        >>> key.label
        'EASRL-SAC + learned prior'
        >>> key._replace(prior_init="1000").label
        'EASRL-SAC + learned prior, policy started at the prior (1,000 steps)'
        >>> key._replace(kl_in_target="False").label
        'EASRL-SAC + learned prior, TD target without the KL'
        >>> key._replace(min_macro_length="3").label
        'EASRL-SAC + learned prior, macros >= 3 env steps'
        >>> key._replace(demo_fraction="0.5").label
        'EASRL-SAC + learned prior, demo replay (0.5 of each batch)'
    """

    env: str
    space: str
    prior: str
    kl_space: str
    basis: str
    ratio: str
    actor_every: str
    prior_init: str
    kl_in_target: str
    min_macro_length: str
    demo_fraction: str
    bc_weight: str
    bc_target: str
    budget: str
    arm: str
    """The ``arm`` column (:mod:`paper.arms`): the launch preset, overrides and config hash."""

    @property
    def recipe(self) -> tuple[str, ...]:
        """What the arm does in the named settings, whatever the task and budget (the
        values :func:`arm_label` names)."""
        return tuple(self)[1:13]

    @property
    def prior_init_steps(self) -> int:
        """The Adam steps that fitted the policy to the prior before SAC (:func:`_init_steps`)."""
        return _init_steps(self.prior_init)

    @property
    def min_macro_steps(self) -> int:
        """The floor on the executed macro length in env steps (:func:`_min_macro_steps`)."""
        return _min_macro_steps(self.min_macro_length)

    @property
    def demo_share(self) -> float:
        """The share of each SAC gradient batch drawn from the demos (:func:`_demo_share`)."""
        return _demo_share(self.demo_fraction)

    @property
    def demo_replay(self) -> bool:
        """Whether a share of each SAC gradient batch came from the demos."""
        return self.demo_share != DEFAULT_DEMO_FRACTION

    @property
    def bc_share(self) -> float:
        """The behaviour-cloning weight of the actor's loss (:func:`_bc_weight`)."""
        return _bc_weight(self.bc_weight)

    @property
    def schedule(self) -> tuple[str, float, int]:
        """The update schedule, comparable by value with :data:`DEFAULT_SCHEDULE`."""
        return _schedule(self.basis, self.ratio, self.actor_every)

    @property
    def label(self) -> str:
        """The arm's name (:func:`arm_label`)."""
        return arm_label(*self.recipe)

    @property
    def primitive(self) -> bool:
        return self.space == "primitive"

    @property
    def budget_steps(self) -> float:
        return sort_key(self.budget)[1]


Groups = Mapping[Setting, list[dict[str, str]]]


def _schedule(basis: str, ratio: str, actor_every: str) -> tuple[str, float, int]:
    try:
        rate = float(ratio)
    except ValueError:
        rate = math.nan
    try:
        every = int(float(actor_every))
    except ValueError:
        every = 0
    return basis, rate, every


def _whole_number(value: str, default: int) -> int:
    """A group key's value as a whole number: ``default`` where not given or not applicable
    (``"-"``, empty), ``-1`` where not a number (named as it was written)."""
    if value in ("-", ""):
        return default
    try:
        return int(float(value))
    except ValueError:
        return -1


def _init_steps(prior_init: str) -> int:
    """``algo.prior_init_steps`` as a number (0 where not given)."""
    return _whole_number(prior_init, DEFAULT_PRIOR_INIT)


def _min_macro_steps(min_macro_length: str) -> int:
    """``action_space.min_macro_length`` as a number (1 where not given or, for SAC+HER,
    not applicable)."""
    return _whole_number(min_macro_length, DEFAULT_MIN_MACRO_LENGTH)


def _number(value: str, default: float) -> float:
    """A group key's value as a number: ``default`` where not given (``"-"``, empty), ``-1``
    where not a number (named as it was written)."""
    if value in ("-", ""):
        return default
    try:
        number = float(value)
    except ValueError:
        return -1.0
    return -1.0 if math.isnan(number) else number


def _demo_share(demo_fraction: str) -> float:
    """``algo.demo_fraction`` as a number (:func:`_number`; 0 where not given)."""
    return _number(demo_fraction, DEFAULT_DEMO_FRACTION)


def _bc_weight(bc_weight: str) -> float:
    """``algo.bc_weight`` as a number (:func:`_number`; 0 where not given)."""
    return _number(bc_weight, DEFAULT_BC_WEIGHT)


BC_TARGET_WORDS = {"window": "demo windows", "steps": "the demo's steps"}
"""``algo.bc_target`` in words: the demo window's macro features, or the demo's own actions
over the steps the policy's macro runs."""


def bc_weight_label(bc_weight: str, bc_target: str = "window") -> str:
    """Words for Q-filtered behaviour cloning on the demo rows of each batch, toward
    ``bc_target`` (empty where there was none).

    Examples:
        >>> bc_weight_label("1.0"), bc_weight_label("0.0"), bc_weight_label("-")
        ('Q-filtered BC on demo windows (weight 1)', '', '')
        >>> bc_weight_label("1.0", "steps")
        "Q-filtered BC on the demo's steps (weight 1)"
    """
    weight = _bc_weight(bc_weight)
    if weight == DEFAULT_BC_WEIGHT:
        return ""
    amount = bc_weight if weight < 0 else f"{weight:g}"
    target = BC_TARGET_WORDS.get(bc_target, bc_target)
    return f"Q-filtered BC on {target} (weight {amount})"


def demo_fraction_label(demo_fraction: str) -> str:
    """Words for demo replay: the share of each SAC gradient batch drawn from transitions cut
    out of the base-task demos (empty where there was none).

    Examples:
        >>> demo_fraction_label("0.5"), demo_fraction_label("0.0"), demo_fraction_label("-")
        ('demo replay (0.5 of each batch)', '', '')
        >>> demo_fraction_label("half")
        'demo replay (half of each batch)'
    """
    share = _demo_share(demo_fraction)
    if share == DEFAULT_DEMO_FRACTION:
        return ""
    amount = demo_fraction if share < 0 else f"{share:g}"
    return f"demo replay ({amount} of each batch)"


def min_macro_length_label(min_macro_length: str) -> str:
    """Words for a floor on the executed macro length (empty where there is none: each
    decision executes the decoder's own length, or SAC+HER's single step).

    Examples:
        >>> min_macro_length_label("3"), min_macro_length_label("1"), min_macro_length_label("-")
        ('macros >= 3 env steps', '', '')
    """
    steps = _min_macro_steps(min_macro_length)
    if steps == DEFAULT_MIN_MACRO_LENGTH:
        return ""
    count = min_macro_length if steps < 0 else f"{steps:,}"
    return f"macros >= {count} env steps"


def prior_init_label(prior_init: str) -> str:
    """Words for a policy started at the prior (empty where it was not).

    Examples:
        >>> prior_init_label("1000"), prior_init_label("0")
        ('policy started at the prior (1,000 steps)', '')
    """
    steps = _init_steps(prior_init)
    if steps == DEFAULT_PRIOR_INIT:
        return ""
    count = prior_init if steps < 0 else f"{steps:,}"
    return f"policy started at the prior ({count} step{'' if steps == 1 else 's'})"


def kl_in_target_label(kl_in_target: str, prior: str = "learned") -> str:
    """Words for a TD target without the KL (without a prior: the entropy term); empty where
    the target has it, as SAC's does.

    Examples:
        >>> kl_in_target_label("False"), kl_in_target_label("False", "none")
        ('TD target without the KL', 'TD target without the entropy term')
        >>> kl_in_target_label("True")
        ''
    """
    if kl_in_target != "False":
        return ""
    term = "entropy term" if prior in ("none", "-", "") else "KL"
    return f"TD target without the {term}"


def schedule_label(basis: str, ratio: str, actor_every: str) -> str:
    """An update schedule in words: updates per unit of ``basis``, and the policy delay
    where the actor does not step on every update."""
    _, rate, every = _schedule(basis, ratio, actor_every)
    count = ratio if math.isnan(rate) else f"{rate:g}"
    label = f"{count} update{'' if rate == 1.0 else 's'} per {_BASIS_WORDS.get(basis, basis)}"
    if every > 1:
        nth = {2: "2nd", 3: "3rd"}.get(every, f"{every}th")
        label += f", actor every {nth} update"
    return label


def _prior_label(
    prior: str, kl_space: str, prior_init: str = "0", kl_in_target: str = DEFAULT_KL_IN_TARGET
) -> str:
    """The prior column: the prior, how its KL is measured where not the preset's way, the
    policy's start at the prior where it had one, and a TD target without the KL."""
    label = prior
    if prior not in ("none", "-", "") and kl_space not in (DEFAULT_KL_SPACE, "-", ""):
        label += f" ({kl_space.replace('_', '-')} KL)"
    if start := prior_init_label(prior_init):
        label += f", {start}"
    if target := kl_in_target_label(kl_in_target, prior):
        label += f", {target}"
    return label


def arm_label(
    space: str,
    prior: str,
    kl_space: str = DEFAULT_KL_SPACE,
    basis: str = "env_steps",
    ratio: str = "1.0",
    actor_every: str = "1",
    prior_init: str = "0",
    kl_in_target: str = DEFAULT_KL_IN_TARGET,
    min_macro_length: str = str(DEFAULT_MIN_MACRO_LENGTH),
    demo_fraction: str = str(DEFAULT_DEMO_FRACTION),
    bc_weight: str = str(DEFAULT_BC_WEIGHT),
    bc_target: str = "window",
) -> str:
    """An arm's name: EASRL-SAC (latent) with its prior, or SAC+HER (primitive), with the
    policy's start at the prior, its TD target, its floor on the macro length, its demo
    replay, its behaviour cloning and its update schedule where they are not the preset's."""
    label = "SAC+HER" if space == "primitive" else "EASRL-SAC"
    if space not in ("primitive", "latent"):
        label += f" ({space})"
    if prior not in ("none", "-", ""):
        label += f" + {prior} prior"
        if kl_space not in (DEFAULT_KL_SPACE, "-", ""):
            label += f" ({kl_space.replace('_', '-')} KL)"
    if start := prior_init_label(prior_init):
        label += f", {start}"
    if target := kl_in_target_label(kl_in_target, prior):
        label += f", {target}"
    if floor := min_macro_length_label(min_macro_length):
        label += f", {floor}"
    if replay := demo_fraction_label(demo_fraction):
        label += f", {replay}"
    if clone := bc_weight_label(bc_weight, bc_target):
        label += f", {clone}"
    if _schedule(basis, ratio, actor_every) != DEFAULT_SCHEDULE:
        label += f" ({schedule_label(basis, ratio, actor_every)})"
    return label


def _settings(rs: ResultSet) -> dict[Setting, list[dict[str, str]]]:
    return {Setting(*key): runs for key, runs in rs.groups().items()}


def arm_names(keys: Sequence[Setting]) -> dict[Setting, str]:
    """Each group's name in sentences and legends: its :attr:`Setting.label`, with its
    ``arm`` in brackets where another group of the same task and budget has the same label
    (arms that differ only in settings the label does not name).

    Examples:
        >>> a = Setting("FetchPush", "primitive", "none", "box", "env_steps", "1.0", "1", "0",
        ...             "True", "-", "0.0", "0.0", "window", "200000", "fetch_push_her #0a")
        >>> names = arm_names([a, a._replace(arm="fetch_push_her eval_every=1000 #1b")])
        >>> names[a]
        'SAC+HER [fetch_push_her #0a]'
        >>> arm_names([a])[a]
        'SAC+HER'
    """
    twins = Counter((k.env, k.budget, k.recipe) for k in set(keys))
    return {
        k: k.label + (f" [{k.arm}]" if twins[(k.env, k.budget, k.recipe)] > 1 else "") for k in keys
    }


def arm_order(key: Setting) -> tuple:
    """Where a group goes: the goal's task first, then by budget, the EASRL-SAC arms (no
    prior, standard, learned; the preset's KL, policy start, TD target, macro length, demo
    replay, behaviour cloning and update schedule first), SAC+HER last."""
    return (
        key.env != GOAL[0],
        key.env,
        key.budget_steps,
        key.primitive,
        key.space,
        PRIOR_ORDER.index(key.prior) if key.prior in PRIOR_ORDER else len(PRIOR_ORDER),
        key.prior,
        key.kl_space != DEFAULT_KL_SPACE,
        key.kl_space,
        key.prior_init_steps != DEFAULT_PRIOR_INIT,
        key.prior_init_steps,
        key.prior_init,
        key.kl_in_target != DEFAULT_KL_IN_TARGET,
        key.kl_in_target,
        key.min_macro_steps != DEFAULT_MIN_MACRO_LENGTH,
        key.min_macro_steps,
        key.min_macro_length,
        key.demo_replay,
        key.demo_share,
        key.demo_fraction,
        key.bc_share != DEFAULT_BC_WEIGHT,
        key.bc_share,
        key.bc_weight,
        key.bc_target,
        key.schedule != DEFAULT_SCHEDULE,
        key.schedule,
        key.arm,
    )


def reach_steps(rs: ResultSet, runs: Sequence[Mapping[str, str]], threshold: float) -> list:
    """Per run, the env steps of its first evaluation at or above ``threshold`` (``None``:
    never reached)."""
    return [first_reach(rs.curve(r["run"], "eval", "success_rate"), threshold) for r in runs]


def _macro_late(runs: Sequence[Mapping[str, str]]) -> tuple[CI, str]:
    """The executed macro length of the runs' training episodes over the last 25% of env
    steps (the final evaluation's where no training curve was logged), and which it is."""
    late = mean_ci(floats(runs, "train_macro_late"))
    if late.n:
        return late, "training episodes, last 25%"
    return mean_ci(floats(runs, "macro_length_mean")), "final evaluation"


def tabulate(spec: ExperimentSpec, rs: ResultSet) -> str:
    """One row per task and arm: seeds, final and best eval success, how many runs reached
    ``spec.threshold`` eval success and the median env steps they took, the executed macro
    length of training episodes over the last 25% of env steps, env steps per run."""
    t = spec.threshold
    header = [
        "task",
        "arm",
        "prior",
        "update schedule",
        "budget (env steps)",
        "seeds",
        "final eval success",
        "best eval success",
        f"reached {t:g}",
        f"median env steps to {t:g}",
        "executed macro length, last 25%",
        "env steps per run",
    ]
    rows = []
    groups = _settings(rs)
    names = arm_names(list(groups))
    for key in sorted(groups, key=arm_order):
        runs = groups[key]
        reached = [s for s in reach_steps(rs, runs, t) if s is not None]
        curves = [rs.curve(r["run"], "eval", "success_rate") for r in runs]
        best = [max(v for _, v in curve) for curve in curves if curve]
        twin = f" [{key.arm}]" if names[key] != key.label else ""
        rows.append(
            [
                key.env,
                arm_label(
                    key.space,
                    "none",
                    min_macro_length=key.min_macro_length,
                    demo_fraction=key.demo_fraction,
                    bc_weight=key.bc_weight,
                    bc_target=key.bc_target,
                )
                + twin,
                _prior_label(key.prior, key.kl_space, key.prior_init, key.kl_in_target),
                schedule_label(key.basis, key.ratio, key.actor_every),
                key.budget,
                str(len(runs)),
                format_ci(mean_ci(floats(runs, "success_rate"))),
                format_ci(mean_ci(best)),
                f"{len(reached)}/{len(runs)}",
                f"{statistics.median(reached):,.0f}" if reached else "never",
                format_ci(_macro_late(runs)[0], 1),
                format_ci(mean_ci(floats(runs, "env_steps")), 0),
            ]
        )
    return markdown_table(header, rows) + "\n\n" + equal_information(spec, rs)


def baseline(groups: Groups, key: Setting) -> tuple[Setting, list[dict[str, str]]] | None:
    """SAC+HER of the arm's task and budget: without demo replay wherever that was run (the
    goal's baseline, whether or not the arm replays demos), SAC+HER with demo replay only
    where it was not; of those, the runs with the arm's update schedule, else with the
    preset's; of those, the runs with the arm's TD target, else with SAC's (``None`` where
    none was run). The arm's floor on the macro length plays no part: SAC+HER executes no
    macros, and a floored arm meets the SAC+HER of its unfloored twin."""
    primitive = [
        k
        for k in groups
        if k.primitive and (k.env, k.budget) == (key.env, key.budget) and k.prior in ("none", "-")
    ]
    preferences = itertools.product(
        (False, True), (key.schedule, DEFAULT_SCHEDULE), (key.kl_in_target, DEFAULT_KL_IN_TARGET)
    )
    for wanted in preferences:
        for k in sorted(primitive, key=arm_order):
            if (k.demo_replay, k.schedule, k.kl_in_target) == wanted:
                return k, groups[k]
    return None


def _latent_keys(groups: Groups) -> list[Setting]:
    return sorted((k for k in groups if not k.primitive), key=arm_order)


def goal_verdict(groups: Groups, key: Setting, names: Mapping[Setting, str] | None = None) -> str:
    """Whether the arm ``key`` met :data:`GOAL`, each of its three parts with its numbers
    (arms named by ``names``, default :func:`arm_names` of ``groups``)."""
    names = arm_names(list(groups)) if names is None else names
    task, success_at, budget, macro_at = GOAL
    runs = groups[key]
    success = mean_ci(floats(runs, "success_rate"))
    met = success.mean >= success_at
    parts = [f"mean final eval success {stat(runs)}, >= {success_at:g}: {'yes' if met else 'no'}"]
    base = baseline(groups, key)
    if base is None:
        parts.append(f"above SAC+HER: no SAC+HER run at {format_budget(key.budget)} to compare")
        met = False
    else:
        d = compare(floats(runs, "success_rate"), floats(base[1], "success_rate"))
        answer = {"higher": "yes", "lower": "no (lower)", "overlap": "no (95% CIs overlap)"}[d]
        parts.append(f"above {names[base[0]]} {stat(base[1])}: {answer}")
        met = met and d == "higher"
    macro, which = _macro_late(runs)
    long_enough = macro.n > 0 and macro.mean >= macro_at
    floored = key.min_macro_steps != DEFAULT_MIN_MACRO_LENGTH
    parts.append(
        f"executed macro length {format_ci(macro, 1)} env steps ({which}), >= {macro_at:g}: "
        + ("yes" if long_enough else "no")
        + (f" (floored at {key.min_macro_length})" if floored else "")
    )
    met = met and long_enough
    shorter = "" if key.budget_steps == budget else f" at {format_budget(key.budget)}"
    return (
        f"Goal on {task} within {budget:,} env steps, {names[key]}{shorter}: "
        f"{'**met**' if met else '**not met**'}: " + "; ".join(parts) + "."
    )


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """Each EASRL-SAC arm against SAC+HER of its task and budget (final eval success; the
    paper expects EASRL higher), each EASRL-SAC arm against the primitive demos arm of its
    task and budget paired over their shared seeds (:func:`paired_differences`, where both
    were run), then, per EASRL-SAC arm on the :data:`GOAL`'s task within its budget,
    whether the goal was met."""
    groups = _settings(rs)
    names = arm_names(list(groups))
    out: list[str] = []
    for key in _latent_keys(groups):
        base = baseline(groups, key)
        if base is None:
            continue
        mine = groups[key]
        d = compare(floats(mine, "success_rate"), floats(base[1], "success_rate"))
        out.append(
            f"{key.env} at {format_budget(key.budget)}: {names[key]} final eval success "
            f"{stat(mine)} is {WORDS[d]} {names[base[0]]} {stat(base[1])}: {tag(d, 'higher')}."
        )
    out += _paired_verdicts(rs, groups, names, spec.threshold)
    task, _, budget, _ = GOAL
    goal_keys = [k for k in _latent_keys(groups) if k.env == task and k.budget_steps <= budget]
    out += [goal_verdict(groups, k, names) for k in goal_keys]
    if not goal_keys:
        out.append(
            f"Goal on {task} within {budget:,} env steps: not tested (no EASRL-SAC run on "
            f"{task} with a budget of at most {budget:,} env steps)."
        )
    return out


DEMOS_PRESETS = {"FetchPickAndPlace": "fetch_pick_and_place_demos", "FetchPush": "fetch_push_demos"}
"""The primitive demos arm's preset per task (SAC+HER, the 100 pick-and-place demos as half of
every batch, their rewards recomputed with the task's, and Q-filtered BC toward their actions);
on another task, ``fetch_pick_and_place_demos env=<task>``."""


def _demos_command(task: str) -> str:
    preset = DEMOS_PRESETS.get(task, f"fetch_pick_and_place_demos env={task}")
    return f"python scripts/train.py -m experiment={preset}"


def _is_primitive_demos(key: Setting) -> bool:
    """Whether the group is a primitive demos arm: SAC+HER (no prior, SAC's TD target, the
    preset's schedule) with demo replay and Q-filtered BC."""
    return (
        key.primitive
        and key.prior in ("none", "-", "")
        and key.demo_replay
        and key.demo_share > 0
        and key.bc_share > 0
        and key.schedule == DEFAULT_SCHEDULE
        and key.kl_in_target == DEFAULT_KL_IN_TARGET
    )


def _is_plain_preset(key: Setting) -> bool:
    """Whether the arm was launched as a demos preset with no other override than its task."""
    preset = arm_preset(key.arm)
    if preset == DEMOS_PRESETS.get(key.env):
        return not arm_overrides(key.arm)
    return preset == DEMOS_PRESETS["FetchPickAndPlace"] and arm_overrides(key.arm) == [
        f"env={key.env}"
    ]


def demos_reference(groups: Groups, env: str, budget: str) -> Setting | None:
    """The primitive demos arm of task ``env`` at ``budget`` (:func:`_is_primitive_demos`;
    ``None`` where none was run): of several, the one launched as its plain preset
    (:data:`DEMOS_PRESETS`), then the one with the most seeds, then the first in the
    table's order."""
    found = [k for k in groups if (k.env, k.budget) == (env, budget) and _is_primitive_demos(k)]
    if not found:
        return None
    return min(found, key=lambda k: (not _is_plain_preset(k), -len(groups[k]), arm_order(k)))


class RunNumbers(NamedTuple):
    """The write-up's four numbers of one run (:func:`run_numbers`).

    Examples:
        >>> rs = ResultSet("x", {}, [], [{"run": "0", "source": "eval", "metric": "success_rate",
        ...                               "env_steps": "5000", "value": "0.9"}])
        >>> run_numbers(rs, {"run": "0", "success_rate": "0.85", "train_wall_time_s": "1800"}, 0.8)
        RunNumbers(final=0.85, reach=5000.0, mean_eval=0.9, wall_h=0.5)
    """

    final: float
    """Success of the final policy over the final evaluation's episodes."""
    reach: float | None
    """Env steps of the first evaluation at or above the threshold (``None``: never)."""
    mean_eval: float
    """Mean eval success over the run's evaluations."""
    wall_h: float
    """Train wall time, hours."""


def _number_of(row: Mapping[str, str], key: str) -> float:
    try:
        return float(row.get(key, ""))
    except ValueError:
        return math.nan


def run_numbers(rs: ResultSet, row: Mapping[str, str], threshold: float) -> RunNumbers:
    """The write-up's numbers of the run ``row`` of ``rs``."""
    curve = rs.curve(row["run"], "eval", "success_rate")
    return RunNumbers(
        final=_number_of(row, "success_rate"),
        reach=first_reach(curve, threshold),
        mean_eval=auc(curve),
        wall_h=_number_of(row, "train_wall_time_s") / 3600.0,
    )


def _per_seed(
    rs: ResultSet, runs: Sequence[Mapping[str, str]], threshold: float
) -> dict[str, list[RunNumbers]]:
    out: dict[str, list[RunNumbers]] = {}
    for row in runs:
        out.setdefault(row.get("seed", ""), []).append(run_numbers(rs, row, threshold))
    return out


def _seed_value(numbers: Sequence[RunNumbers], field: str) -> float | None:
    """A seed's value of ``field`` (the mean over its runs; ``None`` where one never reached)."""
    values = [getattr(n, field) for n in numbers]
    if any(v is None for v in values):
        return None
    return float(statistics.fmean(values))


def _median_reach(reach: Sequence[float | None], budget: float) -> str:
    """The median env steps to the threshold, runs that never reached it counted as never:
    ``"> budget"`` where the median is one of those."""
    got = sum(r is not None for r in reach)
    tail = f" ({got}/{len(reach)} reached)"
    if not got:
        return "never" + tail
    median = statistics.median([math.inf if r is None else r for r in reach])
    return (f"{median:,.0f}" if math.isfinite(median) else f"> {budget:,.0f}") + tail


class Paired(NamedTuple):
    """An arm's paired per-seed differences from a reference arm (:func:`paired_differences`):
    each a mean ± 95% CI over the seeds both arms ran.

    Examples:
        >>> d = Paired(("1", "2"), *[mean_ci([0.1, 0.3])] * 4)
        >>> d.seeds, round(d.final.mean, 2), d.reach.n
        (('1', '2'), 0.2, 2)
    """

    seeds: tuple[str, ...]
    """The seeds both arms ran."""
    final: CI
    reach: CI
    """Over the shared seeds at which both reached the threshold."""
    mean_eval: CI
    wall_h: CI


def paired_differences(
    rs: ResultSet,
    runs: Sequence[Mapping[str, str]],
    reference: Sequence[Mapping[str, str]],
    threshold: float,
) -> Paired:
    """Per seed both ``runs`` and ``reference`` ran, this arm's number minus the reference's
    (a seed run twice in an arm: the mean of its runs), mean ± 95% CI over those seeds.

    Examples:
        >>> rs = ResultSet("x", {}, [], [])
        >>> mine = [{"run": "0", "seed": "1", "success_rate": "0.9", "train_wall_time_s": "7200"},
        ...         {"run": "1", "seed": "2", "success_rate": "0.7", "train_wall_time_s": "3600"}]
        >>> ref = [{"run": "2", "seed": "1", "success_rate": "0.5", "train_wall_time_s": "3600"},
        ...        {"run": "3", "seed": "3", "success_rate": "0.1", "train_wall_time_s": "3600"}]
        >>> d = paired_differences(rs, mine, ref, 0.8)
        >>> d.seeds, round(d.final.mean, 2), d.final.n, d.wall_h.mean, d.reach.n
        (('1',), 0.4, 1, 1.0, 0)
    """
    mine, theirs = _per_seed(rs, runs, threshold), _per_seed(rs, reference, threshold)
    seeds = tuple(sorted(set(mine) & set(theirs), key=sort_key))

    def diffs(field: str) -> CI:
        values = []
        for seed in seeds:
            a, b = _seed_value(mine[seed], field), _seed_value(theirs[seed], field)
            if a is not None and b is not None:
                values.append(a - b)
        return mean_ci(values)

    return Paired(seeds, diffs("final"), diffs("reach"), diffs("mean_eval"), diffs("wall_h"))


def _signed(ci: CI, digits: int = 2) -> str:
    """A difference as ``+mean ± half (n=...)`` (``"–"`` without values)."""
    if ci.n == 0:
        return "–"
    text = format_ci(ci, digits)
    if ci.mean >= 0:
        text = "+" + text
    return text if ci.n < 2 else f"{text} (n={ci.n})"


def _direction(ci: CI) -> str:
    """``"higher"`` or ``"lower"`` where the paired 95% CI excludes 0, else ``"overlap"``."""
    if ci.n < 2 or math.isnan(ci.half_width):
        return "overlap"
    if ci.low > 0:
        return "higher"
    return "lower" if ci.high < 0 else "overlap"


def equal_information(spec: ExperimentSpec, rs: ResultSet) -> str:
    """The equal-information write-up, per task and budget: one row per arm (the ``arm``
    column) with the final policy's success over the final evaluation's episodes, the median
    env steps to ``spec.threshold`` eval success, the mean eval success over the run and the
    train wall time (mean ± 95% CI over seeds); then each arm's paired per-seed differences
    from the primitive demos arm of that task and budget (:func:`demos_reference`), or where
    that arm was not run, its command."""
    t = spec.threshold
    groups = _settings(rs)
    keys = sorted(groups, key=arm_order)
    header = [
        "arm",
        "setting",
        "seeds",
        "final-policy success",
        f"median env steps to {t:g}",
        "mean eval success over the run",
        "train wall time (h)",
    ]
    paired_header = [
        "arm",
        "setting",
        "shared seeds",
        "Δ final-policy success",
        f"Δ env steps to {t:g}",
        "Δ mean eval success over the run",
        "Δ train wall time (h)",
    ]
    lines = [
        "**Per task and arm**, at equal information. An arm is the preset and overrides its "
        "runs were launched with and a hash of their training config (`legacy`: collected "
        "before arms were recorded, a hash of the settings recorded). Final-policy success over "
        f"the final evaluation's episodes; median env steps to {t:g} eval success, a seed that "
        f"never reached {t:g} counted as never; mean eval success over the run's evaluations; "
        "train wall time; mean ± 95% CI over seeds. Paired: against the primitive demos arm "
        "(SAC+HER with the pick-and-place demos in replay, their rewards the task's, and "
        "Q-filtered BC), per seed both arms ran, the arm's number minus the primitive demos "
        f"arm's, mean ± 95% CI over those seeds (env steps to {t:g}: the seeds at which both "
        "reached it).",
        "",
    ]
    for env, budget in dict.fromkeys((k.env, k.budget) for k in keys):
        here = [k for k in keys if (k.env, k.budget) == (env, budget)]
        rows = []
        for key in here:
            numbers = [run_numbers(rs, r, t) for r in groups[key]]
            rows.append(
                [
                    f"`{key.arm}`",
                    key.label,
                    str(len(numbers)),
                    format_ci(mean_ci([n.final for n in numbers])),
                    _median_reach([n.reach for n in numbers], key.budget_steps),
                    format_ci(mean_ci([n.mean_eval for n in numbers])),
                    format_ci(mean_ci([n.wall_h for n in numbers])),
                ]
            )
        lines += [f"*{env} at {format_budget(budget)}:*", "", markdown_table(header, rows), ""]
        ref = demos_reference(groups, env, budget)
        if ref is None:
            lines += [
                f"No primitive demos arm on {env} at {format_budget(budget)} yet "
                f"(`{_demos_command(env)}`): no paired differences.",
                "",
            ]
            continue
        paired = []
        for key in (k for k in here if k != ref):
            d = paired_differences(rs, groups[key], groups[ref], t)
            paired.append(
                [
                    f"`{key.arm}`",
                    key.label,
                    ", ".join(d.seeds) if d.seeds else "none",
                    _signed(d.final),
                    _signed(d.reach, 0),
                    _signed(d.mean_eval),
                    _signed(d.wall_h),
                ]
            )
        if not paired:
            lines += [f"The primitive demos arm `{ref.arm}` is the only arm here: no pairs.", ""]
            continue
        lines.append(f"Paired with the primitive demos arm `{ref.arm}` ({len(groups[ref])} seeds):")
        lines += ["", markdown_table(paired_header, paired), ""]
    return "\n".join(lines).rstrip()


def _paired_verdicts(
    rs: ResultSet, groups: Groups, names: Mapping[Setting, str], threshold: float
) -> list[str]:
    """Each EASRL-SAC arm's final-policy success against the primitive demos arm of its task
    and budget, paired over their shared seeds (the paper expects EASRL higher)."""
    out = []
    for key in _latent_keys(groups):
        ref = demos_reference(groups, key.env, key.budget)
        if ref is None:
            continue
        d = paired_differences(rs, groups[key], groups[ref], threshold)
        if not d.seeds:
            continue
        direction = _direction(d.final)
        verdict = (
            tag(direction, "higher")
            if direction != "overlap"
            else "**inconclusive** (the paired 95% CI includes 0)"
        )
        out.append(
            f"{key.env} at {format_budget(key.budget)}: {names[key]} final-policy success "
            f"minus that of the primitive demos arm ({names[ref]}), paired over seeds "
            f"{', '.join(d.seeds)}: {_signed(d.final)}: {verdict}."
        )
    return out


PLOT_PANELS = (
    ("eval", "success_rate", "eval success rate", GOAL[1]),
    ("train", "macro_length", "executed macro length (env steps)", GOAL[3]),
)
"""The figure's two panels per task: ``(source, metric, y-axis label, the goal's line)``."""


BAND_LIMITS = {"success_rate": (0.0, 1.0), "macro_length": (1.0, None)}
"""The range a plotted CI band is clipped to: a rate lies in [0, 1], a macro runs >= 1 step."""

LEGEND_CHARS = 110
"""Characters per legend line (fontsize 7 on the 8.4-inch-wide figure): longer arm names wrap."""

LINE_STYLES = ("-", "-.", ":")
"""One style per round of the colour cycle, so arms past the palette's 10 colours stay apart."""


def plot_arms(spec: ExperimentSpec, rs: ResultSet, path: str | os.PathLike) -> Path | None:
    """Two panels per task, one line per arm (each at its longest budget; mean and 95% CI
    band over seeds): eval success and the executed macro length of training episodes,
    against env steps, the goal's levels dashed. ``None`` (and no file) where there is
    nothing to draw."""
    from paper.plots import longest_budget_groups, mean_curve, save_figure, steps_label

    groups = {Setting(*k): v for k, v in longest_budget_groups(spec, rs.groups()).items()}
    if not groups:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    envs = sorted({k.env for k in groups}, key=lambda env: (env != GOAL[0], env))
    names = arm_names(list(groups))

    def colour_of(key: Setting) -> tuple:  # arms of one recipe share it; twins do not
        return key.recipe if names[key] == key.label else (key.recipe, key.arm)

    arms = list(dict.fromkeys(colour_of(k) for k in sorted(groups, key=arm_order)))
    palette = plt.get_cmap("tab10").colors
    panels_in = 3.2 * len(envs)
    fig, axes = plt.subplots(len(envs), 2, figsize=(8.4, panels_in), squeeze=False)
    labels: dict[str, Any] = {}
    for row, env in enumerate(envs):
        for key in sorted((k for k in groups if k.env == env), key=arm_order):
            runs = groups[key]
            round_, rank = divmod(arms.index(colour_of(key)), len(palette))
            color, style = palette[rank], LINE_STYLES[round_ % len(LINE_STYLES)]
            for ax, (source, metric, _, _) in zip(axes[row], PLOT_PANELS):
                res = mean_curve([rs.curve(r["run"], source, metric) for r in runs])
                if res is None:
                    continue
                grid, mean, half = res
                lw = 1.2 if key.primitive else 2.0
                label = textwrap.fill(
                    f"{env}: {names[key]} (n={len(runs)})", LEGEND_CHARS, subsequent_indent="    "
                )
                (line,) = ax.plot(grid, mean, color=color, lw=lw, ls=style)
                labels.setdefault(label, line)
                low, high = BAND_LIMITS.get(metric, (None, None))  # a t band of few seeds
                band_low = (mean - half).clip(min=low) if low is not None else mean - half
                band_high = (mean + half).clip(max=high) if high is not None else mean + half
                ax.fill_between(grid, band_low, band_high, color=color, alpha=0.15)
        for ax, (_, metric, ylabel, goal) in zip(axes[row], PLOT_PANELS):
            ax.set_title(env, fontsize=8)
            ax.set_ylabel(ylabel)
            ax.set_xlabel("env steps (primitive)")
            ax.xaxis.set_major_formatter(FuncFormatter(steps_label))
            ax.axhline(goal, color="grey", ls="--", lw=0.8)
            ax.grid(alpha=0.3)
            if metric == "success_rate":
                ax.set_ylim(-0.05, 1.05)
    fig.suptitle(spec.title, fontsize=9)
    legend_lines = sum(label.count("\n") + 1 for label in labels)
    legend_in = 0.14 * (legend_lines + 2) if labels else 0.0  # below the panels
    fig.set_figheight(panels_in + legend_in)
    if labels:  # one legend for all panels, below them, so long arm names stay readable
        fig.legend(labels.values(), labels.keys(), loc="lower center", fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, legend_in / fig.get_figheight(), 1, 1))
    return save_figure(fig, path)


SPEC = ExperimentSpec(
    name="fetch_pick_and_place",
    title="9. Skill prior on FetchPickAndPlace (KL to a prior)",
    group_by=(
        "env.name",
        "action_space.name",
        "algo.prior",
        "algo.kl_space",
        "algo.utd_basis",
        "algo.utd_ratio",
        "algo.actor_every",
        "algo.prior_init_steps",
        "algo.kl_in_target",
        "action_space.min_macro_length",
        "algo.demo_fraction",
        "algo.bc_weight",
        "algo.bc_target",
        "total_env_steps",
        ARM_COLUMN,
    ),
    finding="EASRL (RobotHand in the paper) learns the target tasks better than "
    "primitive-action RL; the paper's EASRL has no skill prior (the KL-to-prior term is "
    "SPiRL's). The project's goal: EASRL-SAC at >= 0.8 mean final eval success on "
    "FetchPickAndPlace within 200,000 env steps, above SAC+HER, with executed macros of at "
    "least 3 env steps on average.",
    tabulate=tabulate,
    judge=judge,
    plot=plot_arms,
    threshold=0.8,
    # preset defaults that changed over the runs (the Fetch preset now replays and clones demos)
    pinned=("algo.demo_fraction", "algo.bc_weight", "algo.bc_target", "algo.utd_ratio"),
)
