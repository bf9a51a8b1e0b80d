"""Record scripted-expert demonstrations of the base task (stage 0 of the pipeline).

    python scripts/collect_demos.py                                   # 100 FetchPickAndPlace demos
    python scripts/collect_demos.py env=ContinuousWorld-DownOnly      # 100 DownOnly demos, batched
    python scripts/collect_demos.py n_episodes=20 noise=0.1 out=artifacts/demos/pnp_noisy

Writes a dataset folder (``meta.json`` + memory-mapped ``td/``, see :mod:`easrl.demos.dataset`) at
``out`` and prints the expert's success rate (:func:`easrl.demos.dataset.collect_demos`).
"""

from __future__ import annotations

import time

import hydra
import torch
from hydra.utils import to_absolute_path
from omegaconf import DictConfig

from easrl.demos.dataset import DemoDataset, collect_demos
from easrl.envs import is_fetch, make_env, make_expert


@hydra.main(config_path="../conf", config_name="collect_demos", version_base="1.3")
def main(cfg: DictConfig) -> None:
    torch.set_num_threads(1)
    name = cfg.env.name
    out = DemoDataset.check_writable(to_absolute_path(cfg.out), overwrite=cfg.overwrite)
    fetch = is_fetch(name)
    num_envs = cfg.num_envs or (1 if fetch else cfg.n_episodes)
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
    main()
