"""Tiny real SAC runs shared by the tests that need a trained run folder.

The run is a real run (:func:`easrl.train.builders.make_run`, then
:func:`easrl.train.loop.train`) on ContinuousWorld-DownOnly with a 3-step raw-chunk action
space: about a second of CPU time, small enough for every test that needs a checkpoint to
make its own.
"""

from __future__ import annotations

from typing import Any

from easrl.config import ActionSpaceConfig, EnvConfig, LoggerConfig, SACConfig, TrainConfig
from easrl.decoders.simple import RawChunkDecoder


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
        algo=SACConfig(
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
