"""Evaluate a trained run: deterministic, seeded episodes from its checkpoint.

python scripts/evaluate.py runs/FetchReach/sac-latent/<date> [--episodes 50] [--seed 123]
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

from easrl.train.evaluation import evaluate  # noqa: E402
from easrl.train.trainer import Trainer  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a run folder or its checkpoint.pt")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=12345)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    trainer = Trainer.from_checkpoint(args.run)
    cfg = trainer.cfg
    result = evaluate(
        trainer.eval_env,
        trainer.agent.actor,
        args.episodes,
        args.seed,
        int(cfg.env.max_episode_steps) + 1,
        success_fn=trainer.success_fn,
        progress=True,
    )
    result.update(
        env=cfg.env.name,
        algo=cfg.algo.name,
        action_space=cfg.action_space.name,
        env_steps_trained=trainer.state["env_steps"],
        seed=args.seed,
    )
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
