"""Scripted Fetch experts: success rates, phases, batching, collectors, noise, errors."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector

from easrl.envs import make_expert
from easrl.envs.fetch import fetch_is_success, make_fetch_env
from easrl.envs.fetch_experts import (
    FetchPickAndPlaceExpert,
    FetchPushExpert,
    FetchReachExpert,
    make_fetch_expert,
)
from easrl.errors import SpecMismatchError, UnknownEnvError


def _run(env_id: str, n: int, seed: int = 0, noise: float = 0.0):
    """Success per episode and each episode's phase sequence, over ``n`` seeded episodes."""
    env = make_fetch_env(env_id, seed=seed)
    expert = make_fetch_expert(env_id, env=env, noise=noise, seed=seed)
    wins, phases = [], []
    for _ in range(n):
        td = env.rollout(50, policy=expert)
        nxt = td["next"]
        wins.append(bool(fetch_is_success(nxt["achieved_goal"][-1], nxt["desired_goal"][-1])))
        phases.append(td["expert_phase"].unique_consecutive().tolist())
    env.close()
    return sum(wins) / n, phases, expert


def test_pick_and_place_success_and_phase_order():
    rate, phases, expert = _run("FetchPickAndPlace-v4", 20)
    assert rate >= 0.9
    names = expert.phase_names
    assert names == ["approach", "descend", "grasp", "lift", "carry", "release", "hold"]
    for seq in phases:
        if seq == [names.index("release")]:  # the block started at its (table) goal
            continue
        # approach, descend, grasp, (lift), carry, then release (table goal) or hold (air)
        assert seq[:3] == [0, 1, 2], [names[i] for i in seq]
        assert names.index("carry") in seq
        assert seq[-1] in (names.index("release"), names.index("hold"))
    monotone = sum(all(b > a for a, b in zip(s, s[1:])) for s in phases)
    assert monotone >= 18


def test_reach_success_and_phases():
    rate, phases, _ = _run("FetchReach-v4", 20)
    assert rate >= 0.95
    assert all(seq[0] == 0 for seq in phases)  # reach, then (mostly) hold
    assert sum(seq == [0, 1] for seq in phases) >= 15


def test_push_success_and_phases():
    rate, phases, expert = _run("FetchPush-v4", 20)
    assert rate >= 0.9
    push = expert.phase_names.index("push")
    hold = expert.phase_names.index("hold")
    # approach ... push, or hold at once when the block starts at the goal
    assert all((seq[0] == 0 and push in seq) or seq == [hold] for seq in phases)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["FetchPickAndPlace-v4", "FetchPush-v4", "FetchReach-v4"])
def test_success_over_100_seeded_episodes(env_id):
    rate, _, _ = _run(env_id, 100, seed=0)
    assert rate >= 0.95


def test_output_keys_dtypes_and_bounds():
    env = make_fetch_env("FetchPickAndPlace-v4", seed=2)
    expert = make_fetch_expert("FetchPickAndPlace-v4", env=env)
    td = env.rollout(50, policy=expert)
    assert td["action"].dtype == torch.float32 and td["action"].shape == (50, 4)
    assert td["action"].abs().max() <= 1.0
    assert td["expert_phase"].dtype == torch.int64 and td["expert_phase"].shape == (50,)
    # sharp control: most steps saturate at least one motion channel or hold it still
    assert (td["action"][:, 3].abs() == 1).all()  # the gripper is always fully open / closed
    env.close()


def test_batched_serial_env_rollout():
    env = make_fetch_env("FetchPickAndPlace-v4", num_envs=2, seed=3)
    expert = make_fetch_expert("FetchPickAndPlace-v4", env=env)
    td = env.rollout(50, policy=expert)
    assert td["action"].shape == (2, 50, 4) and td["expert_phase"].shape == (2, 50)
    ok = fetch_is_success(td["next", "achieved_goal"][:, -1], td["next", "desired_goal"][:, -1])
    assert ok.all()
    # a batch-of-batches input works too (stateless: the same per-sample answer)
    flat = expert(td[:, :5].clone().exclude("action", "expert_phase"))
    torch.testing.assert_close(flat["action"], td["action"][:, :5])
    env.close()


def test_collector():
    env = make_fetch_env("FetchReach-v4", seed=4)
    expert = make_fetch_expert("FetchReach-v4", env=env)
    collector = Collector(
        env,
        expert,
        frames_per_batch=60,
        total_frames=120,
        auto_register_policy_transforms=False,  # a stateless expert needs no InitTracker
    )
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2
    for batch in batches:
        assert batch["expert_phase"].shape == batch.batch_size
        assert torch.isfinite(batch["action"]).all()
    # 120 frames = 2.4 episodes of 50 steps: the expert reaches each goal after a reset too
    data = torch.cat([b.reshape(-1) for b in batches])
    ends = data["next", "truncated"].squeeze(-1)
    assert ends.sum() == 2
    assert fetch_is_success(
        data["next", "achieved_goal"][ends], data["next", "desired_goal"][ends]
    ).all()


def test_noise_is_seeded_and_changes_actions():
    obs = torch.tensor([1.34, 0.75, 0.53, 1.30, 0.80, 0.42, -0.04, 0.05, -0.11] + [0.0] * 16)
    td = TensorDict({"observation": obs, "desired_goal": torch.tensor([1.4, 0.7, 0.6])}, [])
    a = make_fetch_expert("FetchPickAndPlace", noise=0.1, seed=7)(td.clone())["action"]
    b = make_fetch_expert("FetchPickAndPlace", noise=0.1, seed=7)(td.clone())["action"]
    c = make_fetch_expert("FetchPickAndPlace", noise=0.0)(td.clone())["action"]
    torch.testing.assert_close(a, b)
    assert not torch.equal(a, c)
    assert a[3] == c[3]  # noise touches only the motion channels
    rate, _, _ = _run("FetchPickAndPlace-v4", 10, noise=0.1)
    assert rate >= 0.8


def test_registry_and_errors():
    assert isinstance(make_expert("FetchReach"), FetchReachExpert)
    assert isinstance(make_expert("FetchPush"), FetchPushExpert)
    assert isinstance(make_expert("FetchPickAndPlace"), FetchPickAndPlaceExpert)
    with pytest.raises(UnknownEnvError):
        make_fetch_expert("FetchSlide-v4")
    reach_env = make_fetch_env("FetchReach-v4")
    with pytest.raises(SpecMismatchError, match="25-dim"):
        make_fetch_expert("FetchPickAndPlace-v4", env=reach_env)
    reach_env.close()
    with pytest.raises(KeyError, match="desired_goal"):
        make_fetch_expert("FetchReach")(TensorDict({"observation": torch.zeros(10)}, []))
    with pytest.raises(ValueError, match="noise"):
        make_fetch_expert("FetchReach", noise=-1.0)
