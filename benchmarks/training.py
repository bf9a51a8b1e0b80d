"""Benchmark training throughput: EASRL-SAC against our primitive SAC+HER, same env steps.

Both arms run the real training loop (:func:`easrl.train.run.run_from_config`) on
FetchPickAndPlace with the Fetch preset of EASRL-SAC (``fetch_pick_and_place_prior``: the
learned skill prior, 2 updates per decision): EASRL-SAC in the preset decoder's latent space
(``action_space=latent``) and our SAC+HER on primitive actions (``action_space=primitive``
with :data:`PRIMITIVE_OVERRIDES`: no prior, 1 update per env step, no alpha cap, SAC's
entropy in the TD target, no macro floor, no demo replay, i.e. the SAC+HER of the
``paper_fetch`` and ``fetch_pick_and_place`` sweeps and of
``experiment=fetch_pick_and_place_her``).
Each runs ``training.env_steps`` env steps after its random warm-up (the loop's timers start
at the first gradient update) and reports env steps/s, ms per update, updates per env step,
and the ms per env step spent collecting vs updating. The last line reads
``training env steps/s: latent=<x> primitive=<y> ratio=<x/y>``.

Usage (options: the ``training:`` block of ``conf/benchmark.yaml``):
    python scripts/benchmark.py training                          # 3,000 env steps per arm
    python scripts/benchmark.py training training.env_steps=500   # a quicker look
    python scripts/benchmark.py training \
        "training.latent_overrides=['algo.schedule.utd_basis=env_steps','algo.schedule.utd_ratio=1']"
    python scripts/benchmark.py training training.experiment=paper_fetch   # no prior (experiment 6)

The first run on a fresh machine also builds the preset's decoder (demos, segmentation and
a 1000-epoch FAVAE: several minutes), cached under ``artifacts/`` for the next.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
PRIMITIVE_OVERRIDES = (
    "algo.prior.kind=none",
    "algo.schedule.utd_basis=env_steps",
    "algo.schedule.utd_ratio=1",
    "algo.prior.max_alpha=null",
    "algo.critic.kl_in_target=true",
    "action_space.min_macro_length=1",
    "algo.demos.fraction=0",
    "algo.demos.bc_weight=0",
)
"""The primitive arm is plain SAC+HER whatever the preset: a skill prior lives in a latent
space, and SAC+HER takes one update per env step (for primitive actions a decision *is* an
env step, so a preset's "2 per decision" would double its updates)."""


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


def run_arm(name: str, overrides: Sequence[str], env_steps: int) -> dict[str, float]:
    """Train one arm for ``env_steps`` after its warm-up; its throughput figures."""
    from easrl.train.run import run_from_config

    cfg = compose_config(overrides)
    cfg.total_env_steps = warmup_env_steps(cfg) + int(env_steps)
    with tempfile.TemporaryDirectory() as run_dir:
        summary = run_from_config(cfg, run_dir)
    timing = summary["timing"]
    steps = max(int(timing["env_steps"]), 1)
    seconds = timing["collect_s"] + timing["update_s"]
    return {
        "arm": name,
        "env_steps": steps,
        "env_steps_per_s": steps / max(seconds, 1e-9),
        "ms_per_update": 1e3 * timing["update_s"] / max(int(timing["updates"]), 1),
        "updates_per_env_step": int(timing["updates"]) / steps,
        "collect_ms_per_env_step": 1e3 * timing["collect_s"] / steps,
        "update_ms_per_env_step": 1e3 * timing["update_s"] / steps,
        "macro_length": steps / max(int(timing["decisions"]), 1),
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


def main(options: Mapping[str, Any], quick: bool = False) -> list[dict[str, float]]:
    """Run both arms with the ``training:`` options of ``conf/benchmark.yaml``."""
    env_steps = 300 if quick else int(options["env_steps"])
    common = preset_overrides(
        options,
        "eval_every=0",
        "checkpoint_every=0",
        f"eval_episodes={int(options['eval_episodes'])}",
        "plot=false",
        f"threads={torch.get_num_threads()}",
    )
    rows = [
        run_arm(
            "EASRL-SAC (latent)",
            [*common, "action_space=latent", *list(options.get("latent_overrides") or [])],
            env_steps,
        ),
        run_arm(
            "SAC+HER (primitive)",
            [*common, "action_space=primitive", *PRIMITIVE_OVERRIDES],
            env_steps,
        ),
    ]
    print(format_rows(rows))
    latent, primitive = rows[0]["env_steps_per_s"], rows[1]["env_steps_per_s"]
    print(
        f"training env steps/s: latent={latent:.1f} primitive={primitive:.1f} "
        f"ratio={latent / primitive:.2f}"
    )
    return rows
