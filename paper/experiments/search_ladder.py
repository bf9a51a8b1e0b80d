"""The search ladder: sparse-reward ContinuousWorld levels from easy (a random primitive
policy finds the goal) to hard, PPO with every action space at one env-step budget
(``conf/experiment/search_ladder.yaml``, the levels in ``conf/env/ContinuousWorld-Ladder*``).

It tests the paper's search claim where search is needed: the question is whether a level
exists where EASRL succeeds while primitive-action PPO does not.

Examples:
    >>> SPEC.group_by[1:5]
    ('action_space.name', 'algo.frames_per_batch', 'algo.prior', 'algo.reward_scale')
    >>> arm_label("latent", "64"), arm_label("primitive"), arm_label("latent", prior="learned")
    ('latent (64 decisions/batch)', 'primitive', 'latent + learned prior')
    >>> arm_label("primitive", scale="0.01")
    'primitive, reward scale 0.01'
    >>> level_settings()[0]
    'goal 15% of the way, 200 steps'
"""

from __future__ import annotations

import math
import os
import statistics
from collections.abc import Mapping, Sequence
from functools import cache
from pathlib import Path

import yaml

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat
from paper.runs import ResultSet, floats, sort_key
from paper.stats import compare, first_reach, format_ci, mean_ci
from paper.tables import format_budget, markdown_table

__all__ = [
    "SPEC",
    "REACH",
    "arm_label",
    "level_settings",
    "reach_steps",
    "ladder_table",
    "plot_ladder",
]

REACH = 0.9
"""The eval success rate whose first crossing counts as "solved" (env steps to it)."""

GOAL_LEVEL = (0.8, 0.2)
"""The level sought: EASRL at or above the first success rate while primitive-action PPO
stays at or below the second, their 95% CIs apart."""

DEFAULT_BATCH = "512"
"""PPO's policy steps per batch in ``conf/algo/ppo.yaml`` (an arm that sets another is named)."""

CONF_ENV = Path(__file__).resolve().parents[2] / "conf" / "env"


@cache
def level_settings(conf_env: str | os.PathLike = CONF_ENV) -> dict[int, str]:
    """Each ladder level's setting in words, read from ``conf/env/ContinuousWorld-Ladder*``."""
    out: dict[int, str] = {}
    for path in sorted(Path(conf_env).glob("ContinuousWorld-Ladder*.yaml")):
        cfg = yaml.safe_load(path.read_text())
        fraction = float((cfg.get("physics") or {}).get("goal_fraction", 1.0))
        where = "goal at the corner" if fraction == 1.0 else f"goal {fraction:.0%} of the way"
        out[int(cfg["level"])] = f"{where}, {cfg['max_episode_steps']} steps"
    return out


def arm_label(
    space: str, frames_per_batch: str = DEFAULT_BATCH, prior: str = "none", scale: str = "1.0"
) -> str:
    """An arm's name: its action space, with PPO's batch where it is not the default, its
    KL-to-prior penalty where it has one and its reward scale where it is not 1."""
    label = space
    if prior not in ("none", "-", ""):
        label += f" + {prior} prior"
    if frames_per_batch not in (DEFAULT_BATCH, "-", ""):
        label += f" ({frames_per_batch} decisions/batch)"
    if scale not in ("1.0", "1", "-", ""):
        label += f", reward scale {scale}"
    return label


def reach_steps(rs: ResultSet, runs: Sequence[Mapping[str, str]]) -> list[float | None]:
    """Per run, the env steps of its first evaluation at or above :data:`REACH` (``None``:
    never reached)."""
    return [first_reach(rs.curve(r["run"], "eval", "success_rate"), REACH) for r in runs]


def _reach_cell(steps: Sequence[float | None]) -> tuple[str, str]:
    reached = [s for s in steps if s is not None]
    median = f"{statistics.median(reached):,.0f}" if reached else "never"
    return f"{len(reached)}/{len(steps)}", median


def ladder_table(spec: ExperimentSpec, rs: ResultSet) -> str:
    """One row per level and action space: seeds, final eval success, training-episode
    success (last 25%), how many runs reached :data:`REACH` eval success and the median env
    steps they took, eval chunk length and train wall time (mean ± 95% CI over seeds)."""
    settings = level_settings()
    header = [
        "level",
        "setting",
        "action space",
        "budget",
        "seeds",
        "final eval success",
        "train-episode success, last 25%",
        f"reached {REACH}",
        f"median env steps to {REACH}",
        "eval chunk length",
        "train wall s per run",
    ]
    rows = []
    for (level, space, batch, prior, scale, budget), runs in rs.groups().items():
        reached, median = _reach_cell(reach_steps(rs, runs))
        level_int = int(level) if level.lstrip("-").isdigit() else None
        rows.append(
            [
                level,
                settings.get(level_int, "?") if level_int is not None else "-",
                arm_label(space, batch, prior, scale),
                format_budget(budget),
                str(len(runs)),
                format_ci(mean_ci(floats(runs, "success_rate"))),
                format_ci(mean_ci(floats(runs, "train_success_late"))),
                reached,
                median,
                format_ci(mean_ci(floats(runs, "macro_length_mean")), 1),
                format_ci(mean_ci(floats(runs, "train_wall_time_s")), 0),
            ]
        )
    return markdown_table(header, rows)


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """Per level, EASRL (``latent``) against every primitive-action PPO arm of its budget
    (each reward scale tried: the baseline gets the same tuning), on final eval success; and
    whether any level is the one sought (:data:`GOAL_LEVEL`, against the best of them)."""
    groups = rs.groups()
    out: list[str] = []
    found = []
    high, low = GOAL_LEVEL
    latent = sorted((k for k in groups if k[1] == "latent"), key=lambda k: [sort_key(v) for v in k])
    for level, _, batch, prior, scale, budget in latent:
        mine = groups[(level, "latent", batch, prior, scale, budget)]
        others = {
            k[4]: runs
            for k, runs in groups.items()
            if k[0] == level and k[1:4] == ("primitive", DEFAULT_BATCH, "none") and k[5] == budget
        }
        if not others:
            continue
        name = "EASRL-PPO" + arm_label("latent", batch, prior, scale).removeprefix("latent")
        beats_all = True
        for other_scale, other in sorted(others.items()):
            d = compare(floats(mine, "success_rate"), floats(other, "success_rate"))
            baseline = "primitive PPO" + arm_label("primitive", scale=other_scale).removeprefix(
                "primitive"
            )
            out.append(
                f"Level {level} at {format_budget(budget)}: {name} final eval success "
                f"{stat(mine)} is {WORDS[d]} {baseline} {stat(other)}."
            )
            beats_all &= d == "higher" and mean_ci(floats(other, "success_rate")).mean <= low
        if beats_all and mean_ci(floats(mine, "success_rate")).mean >= high:
            arm = arm_label("latent", batch, prior, scale).removeprefix("latent")
            found.append(f"{level}{f' ({arm.strip()})' if arm else ''}")
    if out:
        out.append(
            f"Levels where EASRL reaches >= {high} while every primitive PPO arm stays <= {low} "
            "(CIs apart): "
            + (
                ", ".join(found) + " (**agrees** with the paper)"
                if found
                else "none (**not confirmed**)"
            )
            + "."
        )
    return out


def plot_ladder(spec: ExperimentSpec, rs: ResultSet, path: str | os.PathLike) -> Path | None:
    """Two panels against the level, one line per action space: final eval success (mean ±
    95% CI) and env steps to :data:`REACH` eval success (median; a run that never gets there
    counts as its budget, so the points at the budget line are lower bounds)."""
    groups = rs.groups()
    if not groups:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    from paper.plots import save_figure, steps_label

    arms = sorted({k[1:5] for k in groups})
    fig, (ax_s, ax_r) = plt.subplots(1, 2, figsize=(8.4, 3.6))
    palette = plt.get_cmap("tab10").colors
    budget_max = 0.0
    for si, arm in enumerate(arms):
        keys = sorted((k for k in groups if k[1:5] == arm), key=lambda k: sort_key(k[0]))
        keys = [k for k in keys if k[0].lstrip("-").isdigit()]
        if not keys:
            continue
        levels = [int(k[0]) for k in keys]
        cis = [mean_ci(floats(groups[k], "success_rate")) for k in keys]
        half = [0.0 if math.isnan(c.half_width) else c.half_width for c in cis]
        color = palette[si % len(palette)]
        style = dict(color=color, marker="o", lw=2.2 if arm[0] == "latent" else 1.2)
        label = arm_label(*arm)
        ax_s.errorbar(levels, [c.mean for c in cis], yerr=half, capsize=2, label=label, **style)
        medians = []
        for k in keys:
            budget = float(k[5])
            budget_max = max(budget_max, budget)
            steps = [budget if s is None else s for s in reach_steps(rs, groups[k])]
            medians.append(statistics.median(steps))
        ax_r.plot(levels, medians, **style)
    ax_s.set_ylabel("final eval success")
    ax_s.set_ylim(-0.05, 1.05)
    ax_r.set_ylabel(f"env steps to {REACH} eval success (median)")
    if budget_max:
        ax_r.axhline(budget_max, color="grey", ls="--", lw=0.8)
        ax_r.text(0, budget_max, " budget (never reached)", va="bottom", fontsize=7)
    ax_r.yaxis.set_major_formatter(FuncFormatter(steps_label))
    for ax in (ax_s, ax_r):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("ladder level (0 = easiest)")
        ax.grid(alpha=0.3)
    ax_s.legend(fontsize=7)
    fig.suptitle(spec.title, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


SPEC = ExperimentSpec(
    name="search_ladder",
    title="7. Search ladder (sparse ContinuousWorld levels): EASRL vs baselines",
    group_by=(
        "level",
        "action_space.name",
        "algo.frames_per_batch",
        "algo.prior",
        "algo.reward_scale",
        "total_env_steps",
    ),
    finding="EASRL outperforms primitive-action RL on tasks that need much search (long "
    "action sequences before any reward).",
    tabulate=ladder_table,
    judge=judge,
    pinned=("algo.reward_scale",),
    plot=plot_ladder,
    threshold=REACH,
)
