"""``env.num_workers``: the worlds step in worker processes, the latent transform in each."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from tiny_runs import tiny_sac_config

from easrl.config import ActionSpaceConfig, EnvConfig
from easrl.config_validation import validate
from easrl.decoders.simple import RawChunkDecoder
from easrl.errors import ConfigError
from easrl.train.builders import make_run


def _fetch_reach_config(workers: int):
    cfg = tiny_sac_config()
    env = EnvConfig(name="FetchReach", num_envs=2, num_workers=workers)
    space = ActionSpaceConfig(
        name="raw_chunk", kind="raw_chunk", chunk_length=3, latent_low=-1.0, latent_high=1.0
    )
    return dataclasses.replace(cfg, env=env, action_space=space)


def _rollout(run, steps: int = 6):
    torch.manual_seed(0)
    actions = torch.rand(steps, 2, 12) * 2 - 1  # 3-step chunks of 4-D Fetch actions

    def policy(td):
        policy.t = getattr(policy, "t", -1) + 1
        return td.set("action", actions[policy.t])

    try:
        return run.env.rollout(steps, policy, break_when_any_done=False)
    finally:
        run.env.close()


def test_worker_processes_give_the_rollouts_of_one_process(tmp_path):
    """Two FetchReach worlds, each in its own worker with its own transform, step as the
    same two worlds do in the training process (the same seeds: seed and seed + 1)."""
    decoder = RawChunkDecoder(action_dim=4, chunk_length=3)
    one = _rollout(make_run(_fetch_reach_config(1), tmp_path / "one", decoder))
    two = _rollout(make_run(_fetch_reach_config(2), tmp_path / "two", decoder))
    assert two.batch_size == one.batch_size == torch.Size([2, 6])
    for key in (("next", "observation"), ("next", "reward"), ("next", "chunk_length")):
        torch.testing.assert_close(two[key], one[key])
    assert bool((one["next", "chunk_length"] == 3).all())


def test_worlds_must_split_evenly_over_the_workers(tmp_path):
    cfg = _fetch_reach_config(2)
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, num_envs=3))
    with pytest.raises(ConfigError, match="multiple of env.num_workers"):
        validate(cfg)
