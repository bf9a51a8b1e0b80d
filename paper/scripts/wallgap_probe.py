"""The WallGap collapse probes (paper.probes.wallgap, docs/wallgap.md).

python paper/scripts/wallgap_probe.py discount
python paper/scripts/wallgap_probe.py rounds RUN [RUN ...]
python paper/scripts/wallgap_probe.py plot RUN [RUN ...] labels=[a,b] out=docs/x.png
python paper/scripts/wallgap_probe.py --help
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`

from omegaconf import DictConfig  # noqa: E402

from paper.cli import UsageError, run_script  # noqa: E402


def _discount(cfg: DictConfig) -> None:
    from paper.probes.wallgap import discounted_values

    gammas = [float(g) for g in cfg.gammas]
    rows = discounted_values([int(w) for w in cfg.waits], gammas)
    print("| behaviour | success | return | " + " | ".join(f"value at {g}" for g in gammas) + " |")
    print("|---|---|---|" + "---|" * len(gammas))
    for r in rows:
        values = " | ".join(f"{r[f'value at {g}']:.1f}" for g in gammas)
        print(f"| {r['behaviour']} | {r['success']:.2f} | {r['return']:.1f} | {values} |")


def _final_eval(run: Path) -> str:
    path = run / "metrics.json"
    if not path.is_file():
        return "-"
    return f"{float(json.loads(path.read_text())['success_rate']):.2f}"


def _rounds(cfg: DictConfig) -> None:
    from paper.probes.wallgap import collapse, episode_rounds

    print(
        "| run | rounds | first round >= 0.9 (env steps) | min after | collapsed | "
        "last quarter | final eval |"
    )
    print("|---|---|---|---|---|---|---|")
    for run in map(Path, cfg.runs):
        rounds = episode_rounds(run)
        if not rounds:
            print(f"| {run.name} | 0 | - | - | - | - | {_final_eval(run)} |")
            continue
        c = collapse([r for _, r in rounds])
        first = (
            "-" if c["first_round_at_0.9"] is None else f"{rounds[c['first_round_at_0.9']][0]:,.0f}"
        )
        low = "-" if c["min_after"] is None else f"{c['min_after']:.2f}"
        late = [r for s, r in rounds if s >= 0.75 * rounds[-1][0]]
        print(
            f"| {run.name} | {len(rounds)} | {first} | {low} | {c['collapsed']} | "
            f"{sum(late) / len(late):.2f} | {_final_eval(run)} |"
        )


def _plot(cfg: DictConfig) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from paper.probes.wallgap import episode_rounds

    runs = [Path(r) for r in cfg.runs]
    labels = list(cfg.labels) or [r.name for r in runs]
    if len(labels) != len(runs):
        raise UsageError(f"{len(labels)} labels for {len(runs)} runs; give one label per run")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for run, label in zip(runs, labels):
        pts = episode_rounds(run)
        style = "--" if "before" in label else "-"
        ax.plot([s for s, _ in pts], [r for _, r in pts], style, label=label, lw=1.4)
    ax.set_xlabel("env steps")
    ax.set_ylabel("training-episode success (rounds of 32 episodes)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("WallGap, PPO: before (dashed) and after (solid) the discount fix")
    ax.text(0.99, 0.02, "curves at 0 overlap", transform=ax.transAxes, ha="right", fontsize=7)
    fig.tight_layout()
    Path(cfg.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(cfg.out, dpi=110)
    print(f"wrote {cfg.out}")


def task(cfg: DictConfig) -> None:
    """Run ``cfg.action`` (see paper/conf/wallgap_probe.yaml)."""
    actions = {"discount": _discount, "rounds": _rounds, "plot": _plot}
    if cfg.action not in actions:
        raise UsageError(f"action={cfg.action!r}; pick one of {', '.join(actions)}")
    if cfg.action != "discount" and not cfg.runs:
        raise UsageError(f"{cfg.action} needs run folders: wallgap_probe.py {cfg.action} RUN ...")
    actions[cfg.action](cfg)


if __name__ == "__main__":
    run_script(task, "wallgap_probe", positional=("action", "runs..."))
