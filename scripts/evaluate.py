"""Evaluate a trained run: deterministic, seeded episodes from its checkpoint.

python scripts/evaluate.py run=runs/FetchReach/sac-latent/<date> episodes=50 seed=12345
python scripts/evaluate.py --help

Prints the result as JSON (:func:`easrl.train.evaluation.evaluate`'s keys plus what was
evaluated); options in conf/evaluate.yaml.
"""

from __future__ import annotations

import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import hydra  # noqa: E402
import torch  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402

from easrl.errors import ConfigError, one_line_errors, run_script  # noqa: E402
from easrl.train.checkpointing import restore_run  # noqa: E402
from easrl.train.evaluation import evaluate  # noqa: E402


@hydra.main(version_base="1.3", config_path="../conf", config_name="evaluate")
def main(cfg: DictConfig) -> None:
    with one_line_errors(cfg):
        evaluate_run(cfg)


def evaluate_run(cfg: DictConfig) -> None:
    """Evaluate the run ``cfg.run`` names and print the result as JSON."""
    if OmegaConf.is_missing(cfg, "run") or not cfg.run:
        raise ConfigError("no run to evaluate; pass run=PATH (a run folder or checkpoint.pt)")
    if int(cfg.episodes) < 1:
        raise ConfigError(f"episodes={cfg.episodes} evaluates nothing; pass episodes=N, N >= 1")
    torch.set_num_threads(int(cfg.threads))
    run = restore_run(cfg.run)
    result = evaluate(
        run.eval_env,
        run.agent.actor,
        int(cfg.episodes),
        int(cfg.seed),
        int(run.cfg.env.max_episode_steps) + 1,
        success_fn=run.success_fn,
        progress=bool(cfg.progress),
    )
    result.update(
        env=run.cfg.env.name,
        algo=run.cfg.algo.name,
        action_space=run.cfg.action_space.name,
        env_steps_trained=run.progress.env_steps,
        seed=int(cfg.seed),
    )
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    run_script(main, "scripts/evaluate.py")
