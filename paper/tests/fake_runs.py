"""Fake training run folders and sweeps, in the exact layout of ``easrl.train.trainer``.

``metrics.json`` with ``history`` and ``config``, ``logs/<exp>/scalars/<group>/<name>.csv`` as
torchrl's CSVLogger writes them, ``.hydra/overrides.yaml``, and the sweep's ``multirun.yaml``;
``test_report.py::test_real_training_run_folder_is_read`` checks that layout against a real
(tiny) training run.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from paper.report import PAPER_SEEDS, collect, render

SEEDS = PAPER_SEEDS[:3]


def write_run(
    run_dir: Path,
    *,
    env="ContinuousWorld-WallGap",
    algo="ppo",
    space="latent",
    seed=0,
    success=(0.0, 0.5),
    returns=(-500.0, -100.0),
    macro=(20.0, 10.0),
    smdp=True,
    sparse=False,
    beta=0.1,
    demo_env="ContinuousWorld-DownAndUp",
    total=300_000,
    status="ok",
    overrides=None,
    train_success=0.5,
    decoder_path=None,
    time_penalty=None,
    decoder_epochs=1000,
    decoder_units=(4, 2, 1),
    algo_extra=None,
    env_extra=None,
) -> Path:
    """A run folder as scripts/train.py leaves it (two evaluations, a train curve)."""
    run_dir.mkdir(parents=True)
    steps = [total // 2, total]
    exp = f"{env}-{algo}-{space}-seed{seed}"
    hydra = run_dir / ".hydra"
    hydra.mkdir()
    config = {
        "env": {
            "name": env,
            "max_episode_steps": 400,
            "sparse": sparse,
            "goal_conditioned": False,
            "demo_env": demo_env,
            "num_envs": 8,
            **(env_extra or {}),
        },
        "algo": {"name": algo, "lr": 3e-4, **(algo_extra or {})},
        "action_space": {"name": space, "kind": space, "smdp": smdp, "reward_mode": "discounted"},
        "decoder": {
            "kind": "favae",
            "model": {"beta": beta, "epochs": decoder_epochs, "units": list(decoder_units)},
        },
        "seed": seed,
        "total_env_steps": total,
    }
    if time_penalty is not None:  # runs made before the key existed have none
        config["env"]["time_penalty"] = time_penalty
    (hydra / "config.yaml").write_text(yaml.safe_dump(config))
    (hydra / "overrides.yaml").write_text(
        yaml.safe_dump(overrides or [f"seed={seed}", f"algo={algo}", f"action_space={space}"])
    )
    if status != "ok":
        (run_dir / "metrics.json").write_text(
            json.dumps(
                {
                    "status": "error",
                    "error": "RuntimeError: boom",
                    "traceback": "...",
                    "total_wall_time_s": 1.0,
                    "run_dir": str(run_dir),
                }
            )
        )
        return run_dir
    history = [
        {
            "env_steps": s,
            "policy_steps": s // 10,
            "eval/success_rate": sr,
            "eval/return_mean": r,
            "eval/return_std": 1.0,
            "eval/macro_length_mean": 9.0,
            "eval/episode_env_steps_mean": 300.0,
            "eval/episodes": 20,
        }
        for s, sr, r in zip(steps, success, returns)
    ]
    metrics = {
        "status": "ok",
        "env": env,
        "algo": algo,
        "action_space": space,
        "seed": seed,
        "success_rate": success[-1],
        "return_mean": returns[-1],
        "macro_length_mean": 9.0,
        "env_steps": total + 7,
        "policy_steps": total // 10,
        "updates": 40,
        "resumed": 0,
        "train_wall_time_s": 12.5,
        "run_dir": str(run_dir),
        "checkpoint": "c.pt",
        "logs": str(run_dir / "logs"),
        "learning_curve": None,
        "decoder": {"path": decoder_path, "cached": True, "kind": "favae"} if decoder_path else {},
        "history": history,
        "total_wall_time_s": 20.0,
        "config": config,
    }
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    scalars = run_dir / "logs" / exp / "scalars"
    (scalars / "train").mkdir(parents=True)
    (scalars / "eval").mkdir(parents=True)
    n = 100  # one training row per collector batch, more than the binning keeps
    with open(scalars / "train" / "macro_length.csv", "w") as f:
        for i in range(n):
            f.write(f"{(i + 1) * total // n},{macro[0] + (macro[1] - macro[0]) * i / (n - 1)}\n")
    with open(scalars / "train" / "success_rate.csv", "w") as f:
        for i in range(n):
            f.write(f"{(i + 1) * total // n},{train_success}\n")
    with open(scalars / "eval" / "success_rate.csv", "w") as f:
        for s, sr in zip(steps, success):
            f.write(f"{s},{sr}\n")
    return run_dir


def write_sweep(root: Path, task: list[str], jobs: list[dict]) -> Path:
    root.mkdir(parents=True)
    (root / "multirun.yaml").write_text(
        yaml.safe_dump({"hydra": {"overrides": {"hydra": ["hydra.mode=MULTIRUN"], "task": task}}})
    )
    for i, job in enumerate(jobs):
        write_run(root / f"{i}-job", **job)
    return root


def rendered(tmp_path: Path, experiment: str, jobs: list[dict]) -> str:
    """docs/results.md after collecting ``jobs`` as one sweep of ``experiment``."""
    sweep = write_sweep(tmp_path / "sweep", [f"experiment={experiment}"], jobs)
    collect(experiment, [sweep], tmp_path / "results")
    return render(tmp_path / "results", tmp_path / "docs").read_text()


def rendered_after_appending(tmp_path: Path, experiment: str, sweep: str, jobs: list[dict]) -> str:
    """docs/results.md after appending ``jobs``, as the sweep folder ``sweep``, to the
    experiment's already collected runs (``rendered`` or ``collect`` first)."""
    folder = write_sweep(tmp_path / sweep, [f"experiment={experiment}"], jobs)
    collect(experiment, [folder], tmp_path / "results", append=True)
    return render(tmp_path / "results", tmp_path / "docs").read_text()
