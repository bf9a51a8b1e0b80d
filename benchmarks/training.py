"""Benchmark what a whole training run costs: EASRL-SAC's Fetch preset against SAC+HER with
the same demos.

Both arms run the real training loop (:func:`easrl.train.run.run_from_config`) on
FetchPickAndPlace, each with its preset as configured: EASRL-SAC with
``fetch_pick_and_place_prior`` (the learned skill prior, demo replay, Q-filtered behaviour
cloning toward the demos' steps, 2 updates per decision) in the preset decoder's latent
space, and SAC+HER with ``fetch_pick_and_place_demos`` (the same 100 demos replayed as half
of every batch, Q-filtered behaviour cloning, 1 update per env step; Nair et al. 2018's
recipe) on primitive actions.

Each arm trains ``training.env_steps`` env steps after its random warm-up (the loop's timers
start at the first gradient update). That window gives the cost of one update and of
collecting one decision; the printed whole run (:func:`whole_run`) scales them to
``training.run_env_steps`` with the macro length of a real run: the latent policy's executed
macros shorten from 8-17 env steps early on to about 4.4 over a whole 200k run
(``training.run_macro_length``, read from the preset's recorded runs), so a 3,000-step window
alone overstates the latent arm's speed several times. The last line reads
``training env steps/s: latent=<x> primitive=<y> ratio=<x/y>``, for whole runs.

Usage (options: the ``training:`` block of ``conf/benchmark.yaml``):
    python scripts/benchmark.py training                          # 3,000 env steps per arm
    python scripts/benchmark.py training training.env_steps=500   # a quicker look
    python scripts/benchmark.py training "training.latent_overrides=['algo.schedule.utd_ratio=1']"
    python scripts/benchmark.py training training.primitive_experiment=fetch_pick_and_place_her
    python scripts/benchmark.py training \
        "training.latent_variants=[['algo.critic.decode_horizon=null'],['algo.schedule.utd_ratio=1']]"

The first run on a fresh machine also builds the preset's decoder (demos, segmentation and
a 1000-epoch FAVAE: several minutes), cached under ``artifacts/`` for the next.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def compose_config(overrides: Sequence[str]) -> Any:
    """The training config ``scripts/train.py`` would build from ``overrides``."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from easrl.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def preset_overrides(options: Mapping[str, Any], *extra: str) -> list[str]:
    """The training overrides of a suite's ``experiment``, ``env``, ``seed`` and
    ``overrides`` options (CSV logs, no progress bars), ``extra`` before the user's own.

    Examples:
        >>> preset_overrides({"experiment": "e", "env": "FetchPush", "seed": 1,
        ...                   "overrides": ["algo.lr=1e-4"]}, "plot=false")[3:]
        ['logger=csv', 'progress=false', 'plot=false', 'algo.lr=1e-4']
    """
    return [
        f"experiment={options['experiment']}",
        f"env={options['env']}",
        f"seed={int(options['seed'])}",
        "logger=csv",
        "progress=false",
        *extra,
        *list(options["overrides"]),
    ]


def warmup_env_steps(cfg: Any) -> int:
    """Env steps the random warm-up takes: ``init_random_frames`` decisions of uniform
    latents, each as long as the decoder's mean macro under such latents."""
    from easrl.train.decoder_builder import make_decoder

    decisions = int(cfg.algo.schedule.init_random_frames)
    if cfg.action_space.kind == "primitive":
        return decisions
    from easrl.envs import make_env

    probe = make_env(cfg.env.name)
    spec = probe.action_spec_unbatched
    decoder, _ = make_decoder(cfg, spec.space.low.tolist(), spec.space.high.tolist(), 4)
    probe.close()
    low, high = float(cfg.action_space.latent_low), float(cfg.action_space.latent_high)
    z = torch.empty(4096, decoder.latent_dim).uniform_(low, high, generator=torch.Generator())
    with torch.no_grad():
        _, length = decoder.decode(z)
    return int(decisions * float(length.float().mean()))


def run_arm(name: str, overrides: Sequence[str], env_steps: int) -> dict[str, Any]:
    """Train one arm for ``env_steps`` after its warm-up; its throughput figures over that
    window, with the config's update schedule for :func:`whole_run`."""
    from easrl.train.run import run_from_config

    cfg = compose_config(overrides)
    cfg.total_env_steps = warmup_env_steps(cfg) + int(env_steps)
    with tempfile.TemporaryDirectory() as run_dir:
        summary = run_from_config(cfg, run_dir)
    timing = summary["timing"]
    steps = max(int(timing["env_steps"]), 1)
    decisions = max(int(timing["decisions"]), 1)
    seconds = timing["collect_s"] + timing["update_s"]
    return {
        "arm": name,
        "env_steps": steps,
        "decisions": decisions,
        "collect_s": float(timing["collect_s"]),
        "env_steps_per_s": steps / max(seconds, 1e-9),
        "ms_per_update": 1e3 * timing["update_s"] / max(int(timing["updates"]), 1),
        "updates_per_env_step": int(timing["updates"]) / steps,
        "collect_ms_per_env_step": 1e3 * timing["collect_s"] / steps,
        "update_ms_per_env_step": 1e3 * timing["update_s"] / steps,
        "macro_length": steps / decisions,
        "env_name": str(cfg.env.name),
        "utd_basis": str(cfg.algo.schedule.utd_basis),
        "utd_ratio": float(cfg.algo.schedule.utd_ratio),
        "primitive": cfg.action_space.kind == "primitive",
    }


def mujoco_step_ms(env_name: str, steps: int = 2000) -> float:
    """Milliseconds per ``step`` of the raw gymnasium env behind ``env_name`` (random actions,
    resets included): the part of collection that grows with env steps, not decisions."""
    import gymnasium as gym

    from easrl.envs import FETCH_IDS

    env = gym.make(FETCH_IDS[env_name])
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(int(steps)):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    env.close()
    return 1e3 * (time.perf_counter() - start) / max(int(steps), 1)


def whole_run(
    row: Mapping[str, Any], run_env_steps: int, run_macro_length: float, step_ms: float
) -> dict[str, float]:
    """A whole run's figures from a timed window (:func:`run_arm`).

    The window gives the cost of an update and the collection cost per decision beyond the
    simulator's own steps (``step_ms`` per env step, :func:`mujoco_step_ms`); the run makes
    ``run_env_steps / run_macro_length`` decisions (primitive actions: one per env step) and
    the config's updates per decision or per env step. So the estimate is
    ``updates * ms_per_update + decisions * collect_ms_per_decision + env_steps * step_ms``
    (evaluation and checkpoints left out, as in the window).

    Examples:
        >>> row = {"env_steps": 1000, "decisions": 100, "collect_s": 0.3, "ms_per_update": 20.0,
        ...        "utd_basis": "decisions", "utd_ratio": 2.0, "primitive": False}
        >>> out = whole_run(row, 200_000, 4.0, step_ms=0.1)
        >>> out["decisions"], out["updates"], round(out["collect_ms_per_decision"], 2)
        (50000, 100000, 2.0)
    """
    steps = int(run_env_steps)
    length = 1.0 if row["primitive"] else float(run_macro_length)
    decisions = int(round(steps / length))
    per = {"decisions": decisions, "env_steps": steps, "transitions": decisions}
    updates = int(round(float(row["utd_ratio"]) * per[str(row["utd_basis"])]))
    window_steps_ms = int(row["env_steps"]) * float(step_ms)
    per_decision = max(1e3 * float(row["collect_s"]) - window_steps_ms, 0.0) / int(row["decisions"])
    update_s = updates * float(row["ms_per_update"]) / 1e3
    collect_s = (decisions * per_decision + steps * float(step_ms)) / 1e3
    return {
        "decisions": decisions,
        "updates": updates,
        "collect_ms_per_decision": per_decision,
        "update_s": update_s,
        "collect_s": collect_s,
        "train_min": (update_s + collect_s) / 60.0,
        "env_steps_per_s": steps / max(update_s + collect_s, 1e-9),
    }


def format_rows(rows: Sequence[Mapping[str, Any]]) -> str:
    """A markdown table of :func:`run_arm` results."""
    head = (
        "| arm | env steps | env steps/s | ms/update | updates/env step | "
        "collect ms/env step | update ms/env step | macro length |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|"
    )
    body = [
        f"| {r['arm']} | {r['env_steps']} | {r['env_steps_per_s']:.1f} | "
        f"{r['ms_per_update']:.1f} | {r['updates_per_env_step']:.3f} | "
        f"{r['collect_ms_per_env_step']:.2f} | {r['update_ms_per_env_step']:.2f} | "
        f"{r['macro_length']:.1f} |"
        for r in rows
    ]
    return "\n".join([head, *body])


def format_whole_runs(
    rows: Sequence[Mapping[str, Any]], runs: Sequence[Mapping[str, Any]], run_env_steps: int
) -> str:
    """A markdown table of :func:`whole_run` estimates beside their arms."""
    head = (
        f"| arm ({run_env_steps:,} env steps) | decisions | updates | updates/env step | "
        "ms/update | collect ms/decision | train min | env steps/s |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|"
    )
    body = [
        f"| {r['arm']} | {w['decisions']:,} | {w['updates']:,} | "
        f"{w['updates'] / run_env_steps:.3f} | {r['ms_per_update']:.1f} | "
        f"{w['collect_ms_per_decision']:.2f} | {w['train_min']:.1f} | {w['env_steps_per_s']:.1f} |"
        for r, w in zip(rows, runs)
    ]
    return "\n".join([head, *body])


def main(options: Mapping[str, Any], quick: bool = False) -> list[dict[str, Any]]:
    """Run both arms with the ``training:`` options of ``conf/benchmark.yaml``: a timed window
    of each, then the whole run it implies (:func:`whole_run`)."""
    env_steps = 300 if quick else int(options["env_steps"])
    timing = (
        "eval_every=0",
        "checkpoint_every=0",
        f"eval_episodes={int(options['eval_episodes'])}",
        "plot=false",
        f"threads={torch.get_num_threads()}",
    )
    latent_options = dict(options)
    primitive_options = {**options, "experiment": options["primitive_experiment"]}
    rows = [
        run_arm(
            f"EASRL-SAC (latent, {options['experiment']})",
            [
                *preset_overrides(latent_options, *timing),
                "action_space=latent",
                *list(options.get("latent_overrides") or []),
            ],
            env_steps,
        ),
        run_arm(
            f"SAC+HER (primitive, {options['primitive_experiment']})",
            [
                *preset_overrides(primitive_options, *timing),
                "action_space=primitive",
                *list(options.get("primitive_overrides") or []),
            ],
            env_steps,
        ),
    ]
    for variant in options.get("latent_variants") or []:  # more latent arms, same window
        variant = [str(v) for v in variant]
        rows.insert(
            len(rows) - 1,
            run_arm(
                f"EASRL-SAC + {' '.join(variant)}",
                [
                    *preset_overrides(latent_options, *timing),
                    "action_space=latent",
                    *list(options.get("latent_overrides") or []),
                    *variant,
                ],
                env_steps,
            ),
        )
    print(f"window: {env_steps:,} env steps per arm after its warm-up")
    print(format_rows(rows))
    step_ms = mujoco_step_ms(str(rows[0]["env_name"]), 200 if quick else 2000)
    run_steps, run_length = int(options["run_env_steps"]), float(options["run_macro_length"])
    runs = [whole_run(r, run_steps, run_length, step_ms) for r in rows]
    print(
        f"whole runs: {run_steps:,} env steps, the latent policy's macros {run_length:g} env "
        f"steps long (training.run_macro_length), simulator {step_ms:.3f} ms per env step"
    )
    print(format_whole_runs(rows, runs, run_steps))
    latent, primitive = runs[0]["env_steps_per_s"], runs[-1]["env_steps_per_s"]
    print(
        f"training env steps/s: latent={latent:.1f} primitive={primitive:.1f} "
        f"ratio={latent / primitive:.2f}"
    )
    for row, run in zip(rows, runs):
        row["whole_run"] = run
    return rows
