"""Record scripted-expert demonstrations of the base task (stage 0 of the pipeline).

    python scripts/collect_demos.py                                   # 100 FetchPickAndPlace demos
    python scripts/collect_demos.py env=ContinuousWorld-DownOnly      # 100 DownOnly demos, batched
    python scripts/collect_demos.py env=PointMaze-Medium              # random start/goal pairs
    python scripts/collect_demos.py n_episodes=20 noise=0.1 out=artifacts/demos/pnp_noisy

Writes a dataset folder (``meta.json`` + memory-mapped ``td/``, see :mod:`easrl.demos.dataset`) at
``out`` and prints the expert's success rate (:func:`easrl.demos.dataset.collect_demos`).
Settings and the output folder are checked before anything runs; an existing ``out`` is
never replaced without ``overwrite=true``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import hydra
import torch
from hydra.utils import to_absolute_path
from omegaconf import DictConfig

from easrl.checkpoint import check_writable_dir
from easrl.config_validation import SEED_LIMIT
from easrl.demos.dataset import DemoDataset, collect_demos
from easrl.envs import check_env_name, is_goal_conditioned, make_env, make_expert
from easrl.errors import ConfigError, one_line_errors, run_script


def _whole(cfg: DictConfig, key: str, low: int, high: int | None = None) -> None:
    value = cfg[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{key}={value!r} must be a whole number >= {low} (e.g. {key}={low})")
    if high is not None and value > high:
        raise ConfigError(f"{key}={value!r} must be <= {high}")


def check_settings(cfg: DictConfig) -> None:
    """The script's own settings (not schema-typed): one line naming the key and the fix."""
    check_env_name(cfg.env.name)
    _whole(cfg, "n_episodes", 1)
    _whole(cfg, "seed", 0, SEED_LIMIT - 1)
    if cfg.num_envs is not None:
        _whole(cfg, "num_envs", 1)
    noise = cfg.noise
    if isinstance(noise, bool) or not isinstance(noise, int | float) or not math.isfinite(noise):
        raise ConfigError(f"noise={noise!r} must be a number >= 0 (e.g. noise=0.1)")
    if noise < 0:
        raise ConfigError(f"noise={noise!r} must be >= 0 (the std of the expert's action noise)")
    if not isinstance(cfg.overwrite, bool):
        raise ConfigError(f"overwrite={cfg.overwrite!r} must be true or false")


@hydra.main(config_path="../conf", config_name="collect_demos", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with one_line_errors(cfg):  # a bad input ends the script with one line
        collect(cfg)


def collect(cfg: DictConfig) -> None:
    torch.set_num_threads(1)
    check_settings(cfg)
    name = cfg.env.name
    out = DemoDataset.check_writable(to_absolute_path(cfg.out), overwrite=cfg.overwrite)
    check_writable_dir(Path(out).parent, "the folder of out", create=False)
    gym_task = is_goal_conditioned(name)  # Fetch, PointMaze: gym envs, one at a time
    num_envs = cfg.num_envs or (1 if gym_task else cfg.n_episodes)
    env = make_env(
        name,
        num_envs=num_envs,
        seed=cfg.seed,
        max_episode_steps=cfg.env.max_episode_steps,
        sparse=cfg.env.sparse,
    )
    expert = make_expert(name, env=env, noise=cfg.noise, seed=cfg.seed)
    start = time.perf_counter()
    demos = collect_demos(
        env, expert, cfg.n_episodes, seed=cfg.seed, progress=cfg.progress, env_name=name
    )
    seconds = time.perf_counter() - start
    demos.meta["collect_seconds"] = round(seconds, 2)
    path = demos.save(out, overwrite=cfg.overwrite)
    env.close()
    print(
        f"{name}: {demos.meta['n_episodes']} episodes, {demos.meta['n_steps']} steps in "
        f"{seconds:.1f} s; expert success rate {demos.meta['success_rate']:.3f}"
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    run_script(main, "scripts/collect_demos.py")
