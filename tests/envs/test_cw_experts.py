"""Scripted ContinuousWorld experts: success rate and the datasets' action patterns."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.transforms import StepCounter

from easrl.envs import make_env, make_expert
from easrl.envs.continuous_world import VARIANTS, ContinuousWorldEnv
from easrl.envs.cw_experts import (
    ContinuousWorldExpert,
    evaluate_continuous_world_expert,
    make_continuous_world_expert,
)
from easrl.errors import UnknownEnvError

N_EPISODES = 100


def _episodes(variant: str, n: int = N_EPISODES, seed: int = 0):
    """One batched rollout of ``n`` episodes; returns the rollout and each episode's length."""
    env = ContinuousWorldEnv(variant, batch_size=[n])
    env.set_seed(seed)
    expert = make_continuous_world_expert(variant, env)
    td = env.rollout(400, expert, break_when_any_done=False, break_when_all_done=True)
    done = td["next", "done"].squeeze(-1)
    assert done.any(1).all(), "every episode must end within the 400-step limit"
    lengths = done.float().argmax(1) + 1
    return env, expert, td, lengths


@pytest.fixture(scope="module", params=VARIANTS)
def rollout(request):
    return (request.param, *_episodes(request.param))


def test_success_rate_and_demo_length(rollout) -> None:
    variant, env, expert, td, lengths = rollout
    success = td["next", "terminated"].squeeze(-1).any(1).float().mean().item()
    assert success >= 0.95, f"{variant}: success {success}"
    assert lengths.max() < 400
    assert 40 <= lengths.float().mean() <= 150, f"{variant}: mean length {lengths.float().mean()}"


def test_phases_change_exactly_where_actions_change(rollout) -> None:
    variant, env, expert, td, lengths = rollout
    changes = []
    for i, length in enumerate(lengths.tolist()):
        phase = td["expert_phase"][i, :length]
        action = td["action"][i, :length]
        phase_change = phase[1:] != phase[:-1]
        action_change = (action[1:] != action[:-1]).any(-1)
        assert torch.equal(phase_change, action_change), f"{variant} episode {i}"
        changes.append(int(phase_change.sum()))
        assert phase.dtype == torch.int64
        assert int(phase.max()) < len(expert.phase_names)
    mean = sum(changes) / len(changes)
    low, high = (2.0, 3.0) if variant != "WallGap" else (4.0, 5.0)
    assert low <= mean <= high, f"{variant}: {mean} changes per demo"


def test_actions_piecewise_constant_in_box(rollout) -> None:
    variant, env, expert, td, lengths = rollout
    action = td["action"]
    assert action.abs().max() <= 1
    assert set(action.unique().tolist()) <= {-1.0, 0.0, 1.0}  # bang-bang, sharp switches


def test_dataset_action_patterns(rollout) -> None:
    variant, env, expert, td, lengths = rollout
    mask = torch.arange(td.shape[1]) < lengths[:, None]
    y_acc = td["action"][..., 1][mask]
    if variant in ("DownOnly", "PushedDownOnly"):
        assert (y_acc <= 0).all(), "DownOnly demos never accelerate upward"
    if variant.startswith("Pushed"):
        assert (y_acc.abs() == 1).all(), "Pushed demos always accelerate vertically"
        x_acc = td["action"][..., 0][mask]
        assert (x_acc != 0).any()  # diagonal combinations
    if variant == "PushedDownOnly":
        assert (y_acc == -1).all()
    if variant == "DownAndUp":
        # each demo uses both up and down accelerations (go + brake)
        for i, length in enumerate(lengths.tolist()):
            y = td["action"][i, :length, 1]
            assert (y > 0).any() and (y < 0).any()
    if variant == "PushedDownAndUp":
        assert (y_acc > 0).any() and (y_acc < 0).any()  # starts at the top and the bottom


def test_stateless_and_batched() -> None:
    expert = make_continuous_world_expert("DownAndUp")
    obs = torch.tensor([[-0.8, 0.8, 0.0, 0.0, 0.8, -0.9], [0.8, -0.8, 0.0, 0.0, -0.8, 0.9]])
    action, phase = expert.act(obs)
    assert action.tolist() == [[0.0, -1.0], [0.0, 1.0]] and phase.tolist() == [0, 0]
    a3, p3 = expert.act(obs.expand(3, 2, 6))  # extra leading dims
    assert a3.shape == (3, 2, 2) and p3.shape == (3, 2)
    assert torch.equal(a3[1], action)
    td = expert(TensorDict(observation=obs, batch_size=[2]))
    assert td["expert_phase"].dtype == torch.int64 and td["action"].shape == (2, 2)


def test_registry_and_wrapped_env() -> None:
    env = make_env("ContinuousWorld-WallGap", num_envs=4, seed=1, goal_radius=0.2)
    expert = make_expert("ContinuousWorld-WallGap", env)
    assert isinstance(expert, ContinuousWorldExpert)
    assert expert.physics.goal_radius == 0.2  # physics taken from the env
    wrapped = TransformedEnv(env, StepCounter())
    expert2 = make_continuous_world_expert("WallGap", wrapped)
    assert expert2.physics is env.physics
    td = wrapped.rollout(200, expert2, break_when_any_done=False, break_when_all_done=True)
    assert td["next", "terminated"].any(1).all()


def test_bad_input() -> None:
    with pytest.raises(UnknownEnvError, match="Valid variants"):
        make_continuous_world_expert("UpOnly")
    with pytest.raises(TypeError, match="ContinuousWorldEnv"):
        make_continuous_world_expert("DownOnly", env=object())
    with pytest.raises(ValueError, match="6 entries"):
        make_continuous_world_expert("DownOnly").act(torch.zeros(2, 4))


def test_evaluate_expert_statistics() -> None:
    stats = evaluate_continuous_world_expert("PushedDownOnly", n_episodes=20, seed=3)
    assert stats["success_rate"] == 1.0
    assert stats["max_y_acc"] == -1.0 and stats["min_abs_y_acc"] == 1.0
    assert 40 <= stats["mean_length"] <= 150 and stats["max_length"] < 400
    assert 2.0 <= stats["mean_phase_changes"] <= 3.0
    hard = evaluate_continuous_world_expert("DownAndUp", n_episodes=10, max_episode_steps=30)
    assert hard["success_rate"] == 0.0 and hard["max_length"] == 30  # truncated demos


def test_robust_to_physics_changes() -> None:
    """The expert predicts with the env's physics, so it adapts to other constants."""
    for physics in ({"damping": 1.0}, {"max_speed": 0.4, "accel": 0.8}, {"goal_radius": 0.12}):
        for variant in ("DownAndUp", "DownOnly", "PushedDownOnly", "WallGap"):
            stats = evaluate_continuous_world_expert(variant, n_episodes=20, **physics)
            assert stats["success_rate"] >= 0.95, (variant, physics, stats)


def test_expert_in_collector() -> None:
    from torchrl.collectors import Collector

    env = make_env("ContinuousWorld-PushedDownOnly", num_envs=4, seed=2)
    expert = make_expert("ContinuousWorld-PushedDownOnly", env)
    collector = Collector(
        env,
        expert,
        frames_per_batch=4 * 120,
        total_frames=4 * 120,
        auto_register_policy_transforms=False,  # a stateless expert needs no InitTracker
    )
    batch = next(iter(collector))
    collector.shutdown()
    assert batch["expert_phase"].dtype == torch.int64 and batch["expert_phase"].shape == (4, 120)
    assert (batch["action"][..., 1] == -1).all()
    # every world finishes at least one episode and is auto-reset (phase back to 0)
    terminated = batch["next", "terminated"].squeeze(-1)
    assert terminated.any(1).all()
    first = terminated.float().argmax(1)
    assert all(batch["expert_phase"][i, first[i] + 1] == 0 for i in range(4))


def test_noise_option() -> None:
    env = ContinuousWorldEnv("DownOnly", batch_size=[50])
    env.set_seed(0)
    runs = []
    for _ in range(2):
        expert = make_continuous_world_expert("DownOnly", env, noise=0.1, seed=4)
        runs.append(env.rollout(400, expert, break_when_any_done=False, break_when_all_done=True))
        env.set_seed(0)
    a = runs[0]["action"]
    assert torch.equal(a, runs[1]["action"])  # seeded noise is reproducible
    assert a.abs().max() <= 1 and not set(a.unique().tolist()) <= {-1.0, 0.0, 1.0}
    assert runs[0]["next", "terminated"].any(1).float().mean() >= 0.9  # still mostly succeeds
    with pytest.raises(ValueError, match="noise"):
        make_continuous_world_expert("DownOnly", noise=-1.0)
    with pytest.raises(KeyError, match="observation"):
        make_continuous_world_expert("DownOnly")(TensorDict(batch_size=[2]))
