"""Segmentation (Algorithm 1) against the experts' phase switches: the paper's rule, our old
default and the new one, with the time each takes.

Collects each demo set from its scripted expert, segments it with

* ``paper``: :data:`PAPER_RULE` (the paper's window 4 and 4 features, the height rule, the
  paper's training: batch 32, lr 1e-3, 500 epochs, capped at 4,000 updates),
* ``onset``: :data:`ONSET` (windows 2 and 1, the onset rule over a fixed span, a lower
  floor; the default before the since-peak rule; the old training),
* ``onset+settle``: the same cuts through
  :func:`~easrl.demos.segmentation.drop_settling_cuts` (``settle_radius=3``; opt-in: it
  assumes 0 is rest in the velocity-like channels),
* ``since-peak``: :data:`OLD_DEFAULT`, the default before issue 47 (the onset rise measured
  since the previous peak, a lower rise, the binary-aware settle filter at radius 5; 500
  epochs of the old training),
* ``since-peak+command``: its cuts through
  :func:`~easrl.demos.cut_points.drop_decay_cuts` (span 2), computed after the fact,
* ``new``: :class:`~easrl.demos.segmentation.SegmentationConfig`'s defaults (the since-peak
  rule on a running median of 9 steps of the jittery channels, the command-change filter, and
  the autoencoder trained until its loss plateaus),
* ``new-no-median`` / ``new-no-command``: the new default without the median
  (``smooth_width=1``) / without the command-change filter (``command_span=0``),

and prints precision / recall / F1 of the cuts against the expert's phase switches (a cut
matches a switch within ``±3`` steps, one to one; cuts are interior, never 0 or ``T``), the
cuts per episode, and the seconds per demo of the old and the new default (wall time of
:func:`~easrl.demos.segmentation.segment_episodes`, one torch thread) with their ratio. Demo
sets: RobotHand (smooth proportional control, 4 channels), RobotHand with noise 0.05 on the
desired velocities, RobotHand under the lumpy proportional control of real robot demos
(:data:`easrl.envs.hand_experts.LUMPY_CONTROL`), without and with that noise, the four
ContinuousWorld sets (bang-bang), FetchPickAndPlace (2-step phases).

Usage (options: the ``segmentation:`` block of ``conf/benchmark.yaml``):
    python scripts/benchmark.py segmentation                 # 100 demos per set, full AE schedule
    python scripts/benchmark.py segmentation quick=true      # 30 demos, 1000 AE updates (smoke)
    python scripts/benchmark.py segmentation segmentation.figures=docs   # + the figures
    python scripts/benchmark.py segmentation "segmentation.sets=[RobotHand]" \
        segmentation.markdown=true
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

from easrl.demos.cut_points import drop_decay_cuts  # noqa: E402
from easrl.demos.segmentation import (  # noqa: E402
    SegmentationConfig,
    cut_point_scores,
    drop_settling_cuts,
    segment_episodes,
    switch_points,
)
from easrl.envs.hand_experts import LUMPY_CONTROL  # noqa: E402

OLD_TRAINING: dict[str, Any] = {
    "lr": 1e-3,
    "batch_size": 32,
    "plateau_tol": 0.0,
    "smooth_width": 1,
    "command_span": 0,
}
"""The autoencoder's training and input before issue 47: 500 epochs (capped at 4,000
updates), no plateau stop, no median, no command-change filter."""
PAPER_RULE: dict[str, Any] = {
    **OLD_TRAINING,
    "window": 4,
    "extra_windows": [],
    "peak_rule": "height",
    "min_peak_height": 0.1,
    "settle_radius": 0,
}
"""The paper's window with the height rule (the default before the onset rule)."""
OLD_DEFAULT: dict[str, Any] = dict(OLD_TRAINING)
"""The default before issue 47: the since-peak onset rule and the binary-aware settle filter."""
RECOMMENDED: dict[str, Any] = {}
"""Our settings: :class:`~easrl.demos.segmentation.SegmentationConfig`'s defaults."""
ONSET: dict[str, Any] = {
    **OLD_TRAINING,
    "onset_since_peak": False,
    "onset_rise": 0.8,
    "settle_radius": 0,
    "settle_skip_binary": False,
}
"""The onset rule before the since-peak rule (and without the settle filter)."""
ABLATIONS: dict[str, dict[str, Any]] = {
    "new-no-median": {"smooth_width": 1},
    "new-no-command": {"command_span": 0},
}
"""The new default less one of its pieces."""


SETTLE_RADIUS = 3
COMMAND_SPAN = 2
"""``since-peak+command``: the default's cuts, kept only where a command changes between 2
steps before and 2 after (:func:`easrl.demos.cut_points.drop_decay_cuts`)."""
TOLERANCE = 3

DEMO_SETS: dict[str, tuple[str, dict[str, Any]]] = {
    "RobotHand": ("RobotHand", {}),
    "RobotHand-noise": ("RobotHand", {"noise": 0.05}),
    "RobotHand-lumpy": ("RobotHand", {**LUMPY_CONTROL}),
    "RobotHand-lumpy-noise": ("RobotHand", {**LUMPY_CONTROL, "noise": 0.05}),
    "ContinuousWorld-DownAndUp": ("ContinuousWorld-DownAndUp", {}),
    "ContinuousWorld-DownOnly": ("ContinuousWorld-DownOnly", {}),
    "ContinuousWorld-PushedDownAndUp": ("ContinuousWorld-PushedDownAndUp", {}),
    "ContinuousWorld-PushedDownOnly": ("ContinuousWorld-PushedDownOnly", {}),
    "FetchPickAndPlace": ("FetchPickAndPlace", {}),
}
"""Benchmark name -> (env name, expert keyword arguments)."""

CHANNELS = {
    "RobotHand": ["x_vel", "y_vel", "rotation", "grasp"],
    "FetchPickAndPlace": ["dx", "dy", "dz", "gripper"],
}
METHODS = (
    "paper",
    "onset",
    "onset+settle",
    "since-peak",
    "since-peak+command",
    "new",
    *ABLATIONS,
)
TIMED = ("since-peak", "new")
"""The old default and the new one: their seconds per demo go in the table."""


def collect(set_name: str, n_demos: int, seed: int) -> tuple[list[torch.Tensor], list[list[int]]]:
    """The demo set's action episodes and the expert's switch points per episode."""
    from easrl.demos.dataset import collect_demos
    from easrl.envs import is_fetch, make_env, make_expert

    env_name, expert_kwargs = DEMO_SETS[set_name]
    env = make_env(env_name, num_envs=1 if is_fetch(env_name) else n_demos, seed=seed)
    if expert_kwargs.get("noise") or expert_kwargs.get("gain_jitter"):
        expert_kwargs = {**expert_kwargs, "seed": seed}
    expert = make_expert(env_name, env=env, **expert_kwargs)
    demos = collect_demos(env, expert, n_demos, seed=seed, progress=False, env_name=env_name)
    env.close()
    phases = demos.phase_episodes()
    return demos.action_episodes(), [switch_points(p) for p in phases]


def configs(quick: bool) -> dict[str, SegmentationConfig]:
    """The segmentations the benchmark trains (``quick``: at most 1000 AE updates)."""
    out = {
        "paper": SegmentationConfig(**PAPER_RULE),
        "onset": SegmentationConfig(**ONSET),
        "since-peak": SegmentationConfig(**OLD_DEFAULT),
        "new": SegmentationConfig(**RECOMMENDED),
        **{name: SegmentationConfig(**kw) for name, kw in ABLATIONS.items()},
    }
    if quick:
        out = {name: replace(cfg, max_updates=1000) for name, cfg in out.items()}
    return out


def run_set(set_name: str, n_demos: int, seed: int, quick: bool) -> dict[str, Any]:
    """Segment one demo set with every method; scores, cut points, distance curves, times."""
    t0 = time.perf_counter()
    episodes, truth = collect(set_name, n_demos, seed)
    out: dict[str, Any] = {
        "set": set_name,
        "n_demos": len(episodes),
        "mean_length": sum(e.shape[0] for e in episodes) / len(episodes),
        "collect_seconds": time.perf_counter() - t0,
        "episodes": episodes,
        "truth": truth,
        "methods": {},
    }
    for name, cfg in configs(quick).items():
        start = time.perf_counter()
        result = segment_episodes(episodes, cfg, progress=False)
        out["methods"][name] = {
            "cuts": result.cut_points,
            "distances": {cfg.window: result.distances, **result.scale_distances},
            "seconds": time.perf_counter() - start,
            "train_seconds": result.train_seconds,
        }
    onset = out["methods"]["onset"]
    out["methods"]["onset+settle"] = {
        "cuts": drop_settling_cuts(onset["cuts"], episodes, SETTLE_RADIUS),
        "distances": onset["distances"],
        "seconds": onset["seconds"],
    }
    since_peak = out["methods"]["since-peak"]
    out["methods"]["since-peak+command"] = {  # the old default through the command filter
        "cuts": drop_decay_cuts(since_peak["cuts"], episodes, COMMAND_SPAN),
        "distances": since_peak["distances"],
        "seconds": since_peak["seconds"],
    }
    for method in out["methods"].values():
        method["scores"] = cut_point_scores(method["cuts"], truth, tolerance=TOLERANCE)
    return out


def table(results: list[dict[str, Any]], markdown: bool = False) -> str:
    """Precision / recall / F1 and cuts per episode, one row per demo set; then the seconds
    per demo of the old default (``since-peak``) and the new one, and old / new."""
    head = ["demo set", "true/ep"] + [f"{m} P / R / F1 (cuts/ep)" for m in METHODS]
    head += ["s/demo old", "s/demo new", "old/new"]
    rows = []
    for r in results:
        cells = [r["set"], f"{r['methods']['paper']['scores']['mean_true_per_episode']:.2f}"]
        for m in METHODS:
            s = r["methods"][m]["scores"]
            cells.append(
                f"{s['precision']:.2f} / {s['recall']:.2f} / {s['f1']:.3f} "
                f"({s['mean_pred_per_episode']:.2f})"
            )
        old, new = (r["methods"][m]["seconds"] / r["n_demos"] for m in TIMED)
        cells += [f"{old:.3f}", f"{new:.3f}", f"{old / max(new, 1e-9):.1f}x"]
        rows.append(cells)
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(c) + " |" for c in rows]
        return "\n".join(lines)
    widths = [max(len(x[i]) for x in [head, *rows]) for i in range(len(head))]
    fmt = "  ".join(f"{{:{w}}}" for w in widths)
    return "\n".join(fmt.format(*x) for x in [head, *rows])


def figure(result: dict[str, Any], path: str, episode: int = 0) -> None:
    """One episode of a demo set: actions, the paper's distance curve and cuts, ours."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    actions = result["episodes"][episode]
    truth = result["truth"][episode]
    steps = range(actions.shape[0])
    env_name = DEMO_SETS[result["set"]][0]
    names = CHANNELS.get(env_name, ["x_acc", "y_acc"])
    fig, axes = plt.subplots(3, 1, figsize=(8, 5.6), sharex=True)
    for c in range(actions.shape[1]):
        axes[0].plot(steps, actions[:, c].numpy(), lw=1.2, label=names[c])
    axes[0].legend(loc="upper right", fontsize=7, ncol=4, frameon=False)
    axes[0].set_ylabel("action")
    panels = (
        (axes[1], "since-peak", "tab:red", "old default: windows 2 + 1, since-peak onset rule"),
        (axes[2], "new", "tab:green", "new: + median of jittery channels, command filter"),
    )
    for ax, method, colour, label in panels:
        m = result["methods"][method]
        for i, (w, curves) in enumerate(sorted(m["distances"].items(), reverse=True)):
            ax.plot(
                steps,
                curves[episode].numpy(),
                color="k" if i == 0 else "0.55",
                lw=1.0 if i == 0 else 0.8,
                label=f"window {w}",
            )
        s = m["scores"]
        ax.set_yscale("symlog", linthresh=0.5)  # gripper toggles would flatten the rest
        ax.set_ylabel("feature distance")
        ax.set_title(
            f"{label}: P {s['precision']:.2f}, R {s['recall']:.2f}, F1 {s['f1']:.3f} "
            f"(all {result['n_demos']} demos)",
            fontsize=8,
        )
        ax.legend(loc="upper right", fontsize=7, frameon=False)
        for c in m["cuts"][episode]:
            ax.axvline(c, color=colour, ls="--", lw=1.0)
    for ax in axes:
        for t in truth:
            ax.axvspan(t - 0.5, t + 0.5, color="0.8", lw=0)
    axes[0].set_title(f"{result['set']}, episode {episode}", fontsize=9)
    axes[2].set_xlabel("step (grey: expert's phase switches; dashed: cuts)")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)


def main(options: Mapping[str, Any], quick: bool = False) -> list[dict[str, Any]]:
    """Score the demo sets with the ``segmentation:`` options of ``conf/benchmark.yaml``."""
    sets = list(options["sets"] or DEMO_SETS)
    unknown = [s for s in sets if s not in DEMO_SETS]
    if unknown:
        raise ValueError(f"segmentation.sets: unknown {unknown}; choose from {list(DEMO_SETS)}")
    args = SimpleNamespace(
        quick=quick,
        demos=options["demos"],
        seed=int(options["seed"]),
        sets=sets,
        figures=options["figures"],
        json=options["json"],
        markdown=bool(options["markdown"]),
    )
    torch.set_num_threads(1)
    n_demos = args.demos or (30 if args.quick else 100)
    print(
        f"{n_demos} demos per set (seed {args.seed}), "
        f"{'at most 1000' if args.quick else 'the default'} AE updates, ±{TOLERANCE} steps; "
        f"old default = {OLD_DEFAULT}, new = SegmentationConfig() defaults",
        flush=True,
    )
    results = []
    start = time.perf_counter()
    for name in args.sets:
        r = run_set(name, n_demos, args.seed, args.quick)
        seconds = r["collect_seconds"] + sum(m["seconds"] for m in r["methods"].values())
        old, new = (r["methods"][m]["seconds"] for m in TIMED)
        print(
            f"  {name}: {r['mean_length']:.0f} steps per demo, {seconds:.0f} s "
            f"(segmentation: old default {old:.1f} s, new {new:.1f} s)",
            flush=True,
        )
        results.append(r)
        if args.figures:
            figure(r, os.path.join(args.figures, f"segmentation_{name}.png"))
    print(table(results))
    if args.markdown:
        print(table(results, markdown=True))
    print(f"total {time.perf_counter() - start:.0f} s")
    if args.json:
        plain = [
            {
                "set": r["set"],
                "n_demos": r["n_demos"],
                "mean_length": r["mean_length"],
                "scores": {m: r["methods"][m]["scores"] for m in METHODS},
                "seconds_per_demo": {m: r["methods"][m]["seconds"] / r["n_demos"] for m in METHODS},
            }
            for r in results
        ]
        with open(args.json, "w") as fh:
            json.dump({"old_default": OLD_DEFAULT, "results": plain}, fh, indent=1)
    return results
