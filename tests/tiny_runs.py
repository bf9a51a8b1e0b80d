"""Tiny real SAC runs shared by the tests that need a trained run folder.

The run is a real run (:func:`easrl.train.builders.make_run`, then
:func:`easrl.train.loop.train`) on ContinuousWorld-DownOnly with a 3-step raw-chunk action
space: about a second of CPU time, small enough for every test that needs a checkpoint to
make its own.
"""

from __future__ import annotations

from typing import Any

import torch
from config_helpers import ppo_config, sac_config
from tensordict import TensorDict

from easrl.config import (
    ActionSpaceConfig,
    EnvConfig,
    LoggerConfig,
    TrainConfig,
)
from easrl.decoders.simple import RawChunkDecoder


def tiny_ppo_config(
    total_env_steps: int = 48,
    hidden: int = 8,
    frames_per_batch: int = 16,
    minibatch_size: int = 8,
    epochs: int = 1,
    **kw: Any,
) -> TrainConfig:
    """A :class:`TrainConfig` for a tiny primitive-action PPO run on 2 ContinuousWorld-DownOnly
    worlds; ``kw`` sets top-level keys (by default no checkpoints, an eval every 16 env steps)."""
    top: dict[str, Any] = dict(eval_every=16, eval_episodes=2, checkpoint_every=0)
    top.update(kw)
    return TrainConfig(
        env=EnvConfig(
            name="ContinuousWorld-DownOnly",
            max_episode_steps=30,
            goal_conditioned=False,
            num_envs=2,
        ),
        algo=ppo_config(
            hidden=[hidden],
            frames_per_batch=frames_per_batch,
            minibatch_size=minibatch_size,
            epochs=epochs,
        ),
        action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
        logger=LoggerConfig(wandb=False),
        total_env_steps=total_env_steps,
        progress=False,
        plot=False,
        **top,
    )


def tiny_sac_config(
    steps: int = 96,
    logger: LoggerConfig | None = None,
    checkpoint_every: int = 48,
    critic_input: str = "auto",
    **kw: Any,
) -> TrainConfig:
    """A :class:`TrainConfig` for a ``steps``-env-step SAC run; ``kw`` sets top-level keys."""
    return TrainConfig(
        env=EnvConfig(
            name="ContinuousWorld-DownOnly",
            max_episode_steps=30,
            sparse=False,
            goal_conditioned=False,
            demo_env="ContinuousWorld-DownOnly",
            num_envs=2,
        ),
        algo=sac_config(
            hidden=[16],
            batch_size=16,
            init_random_frames=8,
            frames_per_batch=8,
            buffer_size=1000,
            critic_input=critic_input,
        ),
        action_space=ActionSpaceConfig(
            name="raw_chunk", kind="raw_chunk", chunk_length=3, latent_low=-1.0, latent_high=1.0
        ),
        logger=logger or LoggerConfig(wandb=False),
        total_env_steps=steps,
        eval_every=0,
        eval_episodes=2,
        checkpoint_every=checkpoint_every,
        progress=False,
        plot=False,
        **kw,
    )


def tiny_decoder() -> RawChunkDecoder:
    """The decoder :func:`tiny_sac_config`'s action space expects (2-D actions, 3 steps)."""
    return RawChunkDecoder(action_dim=2, chunk_length=3)


def sac_batch(n: int = 8, obs: int = 3, seed: int = 0) -> TensorDict:
    """A replay batch of ``n`` random transitions with ``obs``-d observations and 2-d actions
    in ``[-2, 2]`` (reward -1, never done), for one SAC update."""
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        {
            "observation": torch.randn(n, obs, generator=g),
            "action": torch.rand(n, 2, generator=g) * 4 - 2,
            ("next", "observation"): torch.randn(n, obs, generator=g),
            ("next", "reward"): -torch.ones(n, 1),
            ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
            ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool),
        },
        [n],
    )
