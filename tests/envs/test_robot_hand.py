"""RobotHandEnv and its scripted expert: specs, batching, seeding, task rules, smooth demos."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.transforms import StepCounter
from torchrl.envs.utils import check_env_specs

from easrl.envs import ENV_NAMES, is_fetch, make_env, make_expert
from easrl.envs.hand_experts import (
    PHASE_NAMES,
    RobotHandExpert,
    evaluate_robot_hand_expert,
    make_robot_hand_expert,
)
from easrl.envs.robot_hand import OBSERVATION_LAYOUT as L
from easrl.envs.robot_hand import RobotHandEnv, RobotHandPhysics


def _env(n: int = 8, seed: int = 0, **kw) -> RobotHandEnv:
    env = RobotHandEnv(batch_size=[n], **kw)
    env.set_seed(seed)
    return env


def _expert_rollout(n: int = 100, env_seed: int = 0, **expert_kw):
    env = _env(n, env_seed)
    expert = make_robot_hand_expert(env, **expert_kw)
    td = env.rollout(500, expert, break_when_any_done=False, break_when_all_done=True)
    done = td["next", "done"].squeeze(-1)
    lengths = torch.where(done.any(1), done.float().argmax(1) + 1, td.shape[1])
    return env, expert, td, lengths


@pytest.fixture(scope="module")
def demos():
    return _expert_rollout()


def test_check_env_specs() -> None:
    check_env_specs(_env(4))
    check_env_specs(_env(1, sparse=True, time_penalty=0.1))


def test_keys_shapes_dtypes() -> None:
    td = _env(5).rollout(3, break_when_any_done=False)
    assert td.batch_size == (5, 3)
    assert td["next", "observation"].shape == (5, 3, 17)
    assert td["next", "observation"].dtype == torch.float32
    assert td["action"].shape == (5, 3, 4)
    assert td["next", "reward"].shape == (5, 3, 1)
    for key in ("done", "terminated", "truncated"):
        assert td["next", key].shape == (5, 3, 1) and td["next", key].dtype == torch.bool


def test_seeding_reproducible_and_seed_dependent() -> None:
    runs = []
    for seed in (3, 3, 4):
        env = _env(6, seed)
        torch.manual_seed(0)  # the random policy draws from torch's RNG
        runs.append(env.rollout(30, break_when_any_done=False))
    assert torch.equal(runs[0]["next", "observation"], runs[1]["next", "observation"])
    assert torch.equal(runs[0]["next", "reward"], runs[1]["next", "reward"])
    assert not torch.equal(runs[0]["observation"][:, 0], runs[2]["observation"][:, 0])


def test_batched_equals_single_envs_same_seed() -> None:
    """World i of a batched env == a single env with world_offset=i and the same seed."""
    n, steps = 3, 60
    actions = torch.rand(n, steps, 4, generator=torch.Generator().manual_seed(1)) * 2 - 1
    batched = _env(n, seed=11, max_episode_steps=25)
    singles = [_env(1, seed=11, max_episode_steps=25, world_offset=i) for i in range(n)]
    td_b, td_s = batched.reset(), [s.reset() for s in singles]
    for t in range(steps):
        td_b["action"] = actions[:, t]
        out_b, td_b = batched.step_and_maybe_reset(td_b)
        for i, single in enumerate(singles):
            td_s[i]["action"] = actions[i : i + 1, t]
            out_s, td_s[i] = single.step_and_maybe_reset(td_s[i])
            for key in ("observation", "reward", "done", "terminated", "truncated"):
                assert torch.equal(out_b["next", key][i], out_s["next", key][0]), (t, i, key)


def test_layout_distribution() -> None:
    env, ph = _env(500), RobotHandPhysics()
    obs = env.reset()["observation"]
    rod, rod_angle = obs[:, L["rod_pos"]], obs[:, L["rod_angle"]].squeeze(-1)
    basket_angle = obs[:, L["basket_angle"]].squeeze(-1)
    assert (rod[:, 0].abs() <= ph.rod_x).all()
    assert ((rod[:, 1] >= ph.rod_y_low) & (rod[:, 1] <= ph.rod_y_high)).all()
    for angle in (rod_angle, basket_angle):
        assert ((angle.abs() >= ph.min_angle) & (angle.abs() <= ph.max_angle)).all()
    assert (rod_angle * basket_angle < 0).all()  # the second turn crosses 0
    basket_x = obs[:, L["basket_pos"]][:, 0]
    assert (basket_x > 0).any() and (basket_x < 0).any()  # left and right baskets
    assert torch.equal(obs[:, L["hand_pos"]], obs[:, L["start_pos"]])
    assert (obs[:, 2:7] == 0).all()  # at rest, angle 0, open


def test_partial_reset_and_step_mask() -> None:
    env = _env(4)
    td = env.reset()
    td["action"] = torch.ones(4, 4)
    td = env.step(td)["next"]
    before = td["observation"].clone()
    td["_reset"] = torch.tensor([[True], [False], [True], [False]])
    obs = env.reset(td)["observation"]
    assert torch.equal(obs[1], before[1]) and torch.equal(obs[3], before[3])
    assert (obs[[0, 2], 2:7] == 0).all()
    td = TensorDict(
        action=torch.ones(4, 4), _step=torch.tensor([True, False, True, False]), batch_size=[4]
    )
    nxt = env.step(td)["next"]
    assert torch.equal(nxt["observation"][1], obs[1]) and torch.equal(nxt["observation"][3], obs[3])
    assert not torch.equal(nxt["observation"][0], obs[0])
    assert (nxt["reward"][[1, 3]] == 0).all() and (nxt["reward"][[0, 2]] < 0).all()
    none = TensorDict(
        action=torch.ones(4, 4), _step=torch.zeros(4, dtype=torch.bool), batch_size=[4]
    )
    out = env.step(none)["next"]
    assert torch.equal(out["observation"], nxt["observation"]) and (out["reward"] == 0).all()


def test_kinematics_limits() -> None:
    env, ph = _env(1), RobotHandPhysics()
    env.reset()
    for _ in range(200):
        out = env.step(TensorDict(action=torch.tensor([[2.0, 1.0, 1.0, 1.0]]), batch_size=[1]))
    obs = out["next", "observation"][0]
    assert obs[0] == ph.box_size and obs[1] == ph.box_size  # clipped actions, box walls
    assert obs[L["hand_vel"]].tolist() == pytest.approx([ph.max_speed] * 2)
    assert obs[4].item() == pytest.approx(math.pi / 2)  # the angle stops at pi/2
    assert obs[6] == 1.0 and obs[10] == 0.0  # closed, but far from the rod: nothing held


def test_expert_succeeds_with_smooth_demos(demos) -> None:
    env, expert, td, lengths = demos
    assert td["next", "terminated"].any(1).float().mean() >= 0.95
    assert 250 <= lengths.float().mean() <= 450 and lengths.max() < 500
    action = td["action"]
    for i, length in enumerate(lengths.tolist()):
        a = action[i, :length]
        assert set(a[:, 3].unique().tolist()) <= {-1.0, 1.0}  # the grasp channel toggles
        # the velocity channels ramp: a step closes a `smoothing` share of a gap <= 2
        assert (a[1:, :3] - a[:-1, :3]).abs().max() <= 2 * expert.smoothing
        phase = td["expert_phase"][i, :length]
        values, counts = torch.unique_consecutive(phase, return_counts=True)
        assert values.tolist() == list(range(len(PHASE_NAMES))), i  # every phase, in order
        assert counts[1:-1].min() >= 5 and counts.max() <= 120


def test_rewards_bonus_and_time_penalty(demos) -> None:
    env, expert, td, lengths = demos
    reward = td["next", "reward"].squeeze(-1)
    terminated = td["next", "terminated"].squeeze(-1)
    assert (reward[terminated] == 200).all()  # at the basket the remaining path is 0
    alive = torch.arange(td.shape[1]) < lengths[:, None]
    assert (reward[alive & ~terminated] <= 0).all()
    # the remaining path shrinks as the task goes on: the last steps cost less than the first
    assert (reward[:, 0] < reward[torch.arange(len(lengths)), lengths - 2]).all()
    plain, penalised = _env(3, sparse=True), _env(3, sparse=True, time_penalty=0.5)
    actions = torch.rand(10, 3, 4, generator=torch.Generator().manual_seed(0)) * 2 - 1

    def rollout(e):
        steps = iter(actions)
        return e.rollout(10, lambda td: td.set("action", next(steps)), break_when_any_done=False)

    a, b = rollout(plain), rollout(penalised)
    assert (a["next", "reward"] == 0).all()  # sparse: only the bonus
    assert torch.allclose(b["next", "reward"], a["next", "reward"] - 0.5)
    with pytest.raises(ValueError, match="time_penalty"):
        RobotHandEnv(batch_size=[1], time_penalty=-1.0)


def test_grasp_release_elsewhere_drops_the_rod() -> None:
    env = _env(1, seed=2)
    expert = make_robot_hand_expert(env)
    td = env.reset()
    for _ in range(500):
        td = env.step(expert(td))["next"]
        if td["observation"][0, 10] == 1:  # held
            break
    assert td["observation"][0, 10] == 1
    for _ in range(3):  # open the hand in the middle of the return leg
        td = env.step(td.set("action", torch.tensor([[0.0, 0.0, 0.0, -1.0]])))["next"]
    obs = td["observation"][0]
    assert obs[10] == 0 and obs[11] == 0 and not td["terminated"].any()
    assert torch.equal(obs[L["rod_pos"]], obs[L["hand_pos"]])  # dropped where the hand is
    for _ in range(5):
        td = env.step(td.set("action", torch.tensor([[1.0, 0.0, 0.0, -1.0]])))["next"]
    obs = td["observation"][0]
    assert not torch.equal(obs[L["rod_pos"]], obs[L["hand_pos"]])  # it stays behind


def test_truncation() -> None:
    env = _env(2, max_episode_steps=7)
    td = env.rollout(7, lambda td: td.set("action", torch.zeros(2, 4)), break_when_any_done=False)
    assert not td["next", "done"][:, :6].any()
    assert td["next", "truncated"][:, 6].all() and not td["next", "terminated"].any()


def test_step_chunk_equals_step_by_step() -> None:
    actions = torch.rand(3, 6, 4, generator=torch.Generator().manual_seed(3)) * 2 - 1
    lengths = torch.tensor([6, 0, 4])
    a, b = _env(3, seed=5), _env(3, seed=5)
    a.reset(), b.reset()
    out = a.step_chunk(None, actions, lengths, return_stacks=True)
    rewards = torch.zeros(3, 6, 1)
    for t in range(6):
        mask = t < lengths
        nxt = b.step(TensorDict(action=actions[:, t], _step=mask, batch_size=[3]))["next"]
        rewards[:, t] = nxt["reward"]
        assert torch.equal(out["chunk", "observation"][mask, t], nxt["observation"][mask])
    assert torch.equal(out["observation"], nxt["observation"])
    assert torch.equal(out["chunk_rewards"], rewards)
    assert out["chunk_length"].tolist() == [6, 0, 4]
    with pytest.raises(ValueError, match="actions must have shape"):
        a.step_chunk(None, torch.ones(3, 4, 2), torch.full((3,), 4))
    with pytest.raises(ValueError, match="lengths must lie"):
        a.step_chunk(None, torch.ones(3, 4, 4), torch.full((3,), 5))
    with pytest.raises(TypeError, match="integer"):
        a.step_chunk(None, torch.ones(3, 4, 4), torch.full((3,), 4.0))


def test_latent_transform_uses_the_native_chunk_path() -> None:
    from easrl.decoders.simple import build_simple_decoder
    from easrl.transform import LatentActionTransform

    decoder = build_simple_decoder("raw_chunk", 4, -1.0, 1.0, chunk_length=5)
    transform = LatentActionTransform(decoder)
    env = TransformedEnv(_env(2), transform)
    td = env.rollout(3, break_when_any_done=False)
    assert (td["next", "chunk_length"] == 5).all() and td.shape == (2, 3)
    assert transform._select_path() == "step_chunk"


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="batch_size"):
        RobotHandEnv(batch_size=[2, 2])
    with pytest.raises(TypeError, match="valid ones"):
        RobotHandEnv(batch_size=[1], max_sped=1.0)
    with pytest.raises(ValueError, match="max_speed"):
        RobotHandEnv(batch_size=[1], max_speed=0.0)
    env = _env(2)
    env.reset()
    with pytest.raises(ValueError, match="action must have shape"):
        env.step(TensorDict(action=torch.zeros(2, 2), batch_size=[2]))
    with pytest.raises(ValueError, match="17 entries"):
        make_robot_hand_expert().act(torch.zeros(2, 6))
    with pytest.raises(TypeError, match="RobotHandEnv"):
        make_robot_hand_expert(env=object())
    with pytest.raises(ValueError, match="smoothing"):
        RobotHandExpert(smoothing=0.0)
    with pytest.raises(KeyError, match="observation"):
        make_robot_hand_expert()(TensorDict(batch_size=[2]))


def test_registry_wrapped_env_and_demo_collection() -> None:
    from easrl.demos.dataset import collect_demos

    assert "RobotHand" in ENV_NAMES and not is_fetch("RobotHand")
    env = make_env("RobotHand", num_envs=4, seed=1, grasp_radius=0.04)
    wrapped = TransformedEnv(env, StepCounter())
    expert = make_expert("RobotHand", wrapped)
    assert isinstance(expert, RobotHandExpert) and expert.physics is env.physics
    demos = collect_demos(env, expert, 4, seed=1, progress=False, env_name="RobotHand")
    assert demos.meta["success_rate"] == 1.0
    assert demos.meta["expert_phase_names"] == list(PHASE_NAMES)
    phases = demos.phase_episodes()
    assert all(int(p.max()) == 6 for p in phases) and demos.action_episodes()[0].shape[1] == 4


def test_noise_option_is_seeded_and_keeps_success() -> None:
    runs = [_expert_rollout(30, 0, noise=0.05, seed=4) for _ in range(2)]
    a = runs[0][2]["action"]
    assert torch.equal(a, runs[1][2]["action"])
    clean = _expert_rollout(30, 0)[2]["action"]
    assert not torch.equal(a[:, :5], clean[:, :5])
    assert runs[0][2]["next", "terminated"].any(1).float().mean() >= 0.9
    stats = evaluate_robot_hand_expert(n_episodes=10, seed=1)
    assert stats["success_rate"] == 1.0 and stats["mean_phase_changes"] == 6.0
    assert stats["min_phase_length"] >= 3


def test_lumpy_control_saturates_decays_unevenly_and_keeps_success() -> None:
    from easrl.envs.hand_experts import LUMPY_CONTROL

    env, _, td, lengths = _expert_rollout(40, 2, **LUMPY_CONTROL, seed=3)
    again = _expert_rollout(40, 2, **LUMPY_CONTROL, seed=3)[2]
    assert torch.equal(td["action"], again["action"])  # seeded
    assert td["next", "terminated"].any(1).float().mean() == 1.0
    actions, phases = td["action"], td["expert_phase"]
    grasp = actions[..., 3][torch.arange(td.shape[1]) < lengths[:, None]]
    assert set(grasp.unique().tolist()) == {-0.5, 0.5}  # a channel held constant per phase
    velocity = actions[..., :3]
    assert (velocity.abs() >= 0.99).any()  # commands saturate
    # the decay after saturation is lumpy: the step-to-step ratio of a decaying command varies
    x = velocity[..., 0].abs()
    decaying = (x[:, 1:] < x[:, :-1]) & (x[:, 1:] > 0.2) & (x[:, :-1] < 0.95)
    ratios = (x[:, 1:] / x[:, :-1].clamp_min(1e-6))[decaying]
    assert ratios.numel() > 50 and float(ratios.std()) > 0.05
    clean = _expert_rollout(40, 2, smoothing=1.0, gain=6.0, grasp_close=0.5, grasp_open=-0.5)[2]
    steady = clean["action"][..., 0].abs()
    smooth = (steady[:, 1:] < steady[:, :-1]) & (steady[:, 1:] > 0.2) & (steady[:, :-1] < 0.95)
    smooth_ratios = (steady[:, 1:] / steady[:, :-1].clamp_min(1e-6))[smooth]
    assert float(ratios.std()) > 2 * float(smooth_ratios.std())  # the jitter makes it lumpy
    # the labels stay clean: every episode has the task's 6 switches
    for i, length in enumerate(lengths.tolist()):
        changes = int((phases[i, 1:length] != phases[i, : length - 1]).sum())
        assert changes == 6


def test_lumpy_options_refuse_bad_values() -> None:
    with pytest.raises(ValueError, match="gain_jitter must lie in"):
        RobotHandExpert(gain_jitter=1.0)
    with pytest.raises(ValueError, match="command_noise must be >= 0"):
        RobotHandExpert(command_noise=-0.1)
    with pytest.raises(ValueError, match="grasp_close must lie in"):
        RobotHandExpert(grasp_close=0.0)
