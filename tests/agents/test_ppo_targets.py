"""PPO's value targets on batches a real collector gathers from batched ContinuousWorlds.

The WallGap probes (docs/wallgap.md) asked whether PPO's targets are wrong where a
collector batch ends, where worlds are batched side by side, or where an episode is cut
by the time limit. These tests check each against the reference SMDP GAE loop, and the
``reward_scale`` flag that the probes settled on.
"""

import pytest
import torch
from config_helpers import ppo_config
from torchrl.collectors import Collector
from torchrl.data import Bounded

from easrl.agents.ppo import make_ppo
from easrl.agents.smdp import smdp_gae
from easrl.envs.continuous_world import ContinuousWorldEnv


def _collected_batch(n_worlds=3, steps=12, max_episode_steps=5, seed=0):
    """One collector batch ``[n_worlds, steps]`` of WallGap with time-limit cuts in it."""
    torch.manual_seed(seed)
    env = ContinuousWorldEnv("WallGap", batch_size=[n_worlds], max_episode_steps=max_episode_steps)
    agent = make_ppo(
        {"observation": 6}, env.action_spec, ppo_config(hidden=[8], gamma=0.9, lmbda=0.8)
    )
    env.set_seed(seed)
    collector = Collector(
        env,
        agent.actor,
        frames_per_batch=n_worlds * steps,
        total_frames=-1,
        auto_register_policy_transforms=False,
    )
    batch = next(iter(collector))
    collector.shutdown()
    return agent, batch


def _reference(agent, batch, world):
    """The plain-loop SMDP GAE of one world's row (``chunk_length`` 1 for primitives)."""
    row = batch[world]
    with torch.no_grad():
        value = agent.critic(row.select("observation").clone())["state_value"]
        next_value = agent.critic(row["next"].select("observation").clone())["state_value"]
    ones = torch.ones_like(row["next", "reward"], dtype=torch.long)
    return smdp_gae(
        row["next", "reward"],
        value,
        next_value,
        ones,
        row["next", "done"],
        row["next", "terminated"],
        0.9,
        0.8,
    )


def test_the_batch_holds_time_limit_cuts_and_no_terminations():
    _, batch = _collected_batch()
    assert batch.shape == torch.Size([3, 12])  # worlds first, time last
    assert bool(batch["next", "truncated"].any())
    assert not bool(batch["next", "terminated"].any())


def test_gae_runs_along_time_per_world_and_bootstraps_at_the_batch_end():
    agent, batch = _collected_batch()
    with torch.no_grad():
        agent.advantage(batch)
    for world in range(batch.shape[0]):
        adv, target = _reference(agent, batch, world)
        torch.testing.assert_close(batch[world]["advantage"], adv, rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(batch[world]["value_target"], target, rtol=1e-4, atol=1e-5)


def test_a_time_limit_cut_bootstraps_from_the_next_state_and_stops_the_trace():
    agent, batch = _collected_batch()
    with torch.no_grad():
        agent.advantage(batch)
        v_next = agent.critic(batch["next"].select("observation").clone())["state_value"]
    cut = batch["next", "truncated"].squeeze(-1)
    target = batch["value_target"][cut]
    # a truncated step is not an end of the task: r + gamma * V(s'), nothing after it
    expected = batch["next", "reward"][cut] + 0.9 * v_next[cut]
    torch.testing.assert_close(target, expected, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_reward_scale_scales_the_value_targets_and_leaves_the_batch_alone(scale):
    agent, batch = _collected_batch()
    reward = batch["next", "reward"].clone()
    scaled = batch.clone()
    scaled.set(("next", "reward"), reward * scale)
    with torch.no_grad():
        agent.advantage(scaled)
    agent.cfg = ppo_config(hidden=[8], gamma=0.9, lmbda=0.8, reward_scale=scale, epochs=1)
    out = agent.advantages(batch)
    torch.testing.assert_close(out["value_target"], scaled["value_target"])
    torch.testing.assert_close(batch["next", "reward"], reward)  # the caller's rewards
    assert (out is batch) == (scale == 1.0)
    critic_before = [p.clone() for p in agent.critic.parameters()]
    agent.update(batch)
    torch.testing.assert_close(batch["next", "reward"], reward)
    assert any(not torch.equal(b, a) for b, a in zip(critic_before, agent.critic.parameters()))


def test_reward_scale_must_be_positive():
    from easrl.config import ActionSpaceConfig, EnvConfig, TrainConfig
    from easrl.config_validation import validate
    from easrl.errors import ConfigError

    cfg = TrainConfig(
        env=EnvConfig(name="ContinuousWorld-WallGap", goal_conditioned=False),
        algo=ppo_config(reward_scale=0.0),
        action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
    )
    with pytest.raises(ConfigError, match="algo.reward_scale"):
        validate(cfg)


def test_make_ppo_reads_the_box_it_acts_in():
    agent = make_ppo({"observation": 6}, Bounded(-3.0, 3.0, shape=(7,)), ppo_config(hidden=[8]))
    assert agent.cfg.reward_scale == 1.0  # the default leaves rewards as collected
