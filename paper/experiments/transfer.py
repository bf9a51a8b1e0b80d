"""Experiment 2: transfer: one decoder per demo dataset, on tasks with and without upward
moves (``conf/experiment/paper_transfer.yaml``).

Examples:
    >>> task_header("ContinuousWorld-DownAndUp"), task_header("ContinuousWorld-DownOnly")
    ('DownAndUp (up)', 'DownOnly')
"""

from __future__ import annotations

from paper.experiments.spec import ExperimentSpec
from paper.experiments.wording import WORDS, stat, tag
from paper.runs import ResultSet, floats
from paper.stats import compare, format_ci, mean_ci
from paper.tables import budget_tails, format_budget, markdown_table

UP_TASKS = (
    "ContinuousWorld-DownAndUp",
    "ContinuousWorld-PushedDownAndUp",
    "ContinuousWorld-WallGap",
)
"""Tasks that need upward moves (start at a bottom corner in half the episodes, or WallGap)."""


def task_header(task: str) -> str:
    """A task's column header: its short name, ``(up)`` where it needs upward moves."""
    return task.replace("ContinuousWorld-", "") + (" (up)" if task in UP_TASKS else "")


def tabulate(spec: ExperimentSpec, rs: ResultSet) -> str:
    """Decoder demos (rows) x task (columns), one pair of tables per budget: final eval
    success and training-episode success."""
    groups = rs.groups()
    out = []
    for budget in budget_tails(groups, 2):
        at = f" at {format_budget(budget[0])} per run" if budget else ""
        sub = {k[:2]: v for k, v in groups.items() if k[2:] == budget}
        demos = sorted({k[0] for k in sub})
        tasks = sorted({k[1] for k in sub}, key=lambda t: (t in UP_TASKS, t))
        for key, title in (
            ("success_rate", "Final eval success"),
            ("train_success_late", "Training-episode success, last 25% of env steps"),
        ):
            rows = []
            for demo in demos:
                cells = []
                for task in tasks:
                    ci = mean_ci(floats(sub.get((demo, task), []), key))
                    cells.append(f"{format_ci(ci)} (n={ci.n})" if ci.n > 1 else format_ci(ci))
                rows.append([demo.replace("ContinuousWorld-", ""), *cells])
            out.append(
                f"{title}{at} (rows: decoder demos; columns: task, (up) = needs upward "
                "moves):\n\n"
                + markdown_table(["decoder demos", *[task_header(t) for t in tasks]], rows)
            )
    return "\n\n".join(out)


def judge(spec: ExperimentSpec, rs: ResultSet) -> list[str]:
    """Per budget, metric and task: decoders whose demos hold upward moves (pooled) against
    those whose demos do not. On a task that needs upward moves the paper expects the first
    higher; on one that does not, no difference."""
    groups = rs.groups()
    out: list[str] = []
    up_demos = sorted({k[0] for k in groups if "DownAndUp" in k[0]})
    down_demos = sorted({k[0] for k in groups if "DownOnly" in k[0]})
    for budget in budget_tails(groups, 2):
        at = f"At {format_budget(budget[0])}, " if budget else ""
        for metric, what in (
            ("success_rate", "final eval success"),
            ("train_success_late", "training-episode success (last 25%)"),
        ):
            for task in sorted({k[1] for k in groups if k[2:] == budget}):
                with_up = [r for d in up_demos for r in groups.get((d, task, *budget), [])]
                without = [r for d in down_demos for r in groups.get((d, task, *budget), [])]
                if not (with_up and without):
                    continue
                d = compare(floats(with_up, metric), floats(without, metric))
                short = task.replace("ContinuousWorld-", "")
                if task in UP_TASKS:  # the demos' patterns should matter here
                    verdict = tag(d, "higher")
                else:
                    verdict = (
                        "consistent with the paper (no upward moves needed)"
                        if d == "overlap"
                        else "the decoders differ although the task needs no upward moves"
                    )
                text = (
                    f"{at}{short} task, {what}: decoders whose demos hold upward moves "
                    f"{stat(with_up, metric)} are {WORDS[d]} decoders whose demos do "
                    f"not {stat(without, metric)} (runs pooled over "
                    f"{len(up_demos)} and {len(down_demos)} demo sets): {verdict}."
                )
                out.append(text[0].upper() + text[1:])
    return out


SPEC = ExperimentSpec(
    name="paper_transfer",
    title="2. Transfer: one decoder per demo dataset, tasks with and without upward moves",
    group_by=("env.demo_env", "env.name", "total_env_steps"),
    finding="A decoder carries only the action patterns its demos hold: decoders fitted on "
    "DownOnly / PushedDownOnly demos fail on tasks that need upward moves.",
    tabulate=tabulate,
    judge=judge,
)
