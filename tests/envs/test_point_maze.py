"""PointMaze envs: keys, specs, episode ends, batching, reward functions, names, HER wiring."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from torchrl.envs import GymWrapper, SerialEnv
from torchrl.envs.utils import check_env_specs

from easrl.config import register_configs
from easrl.config_validation import validate
from easrl.envs import (
    ENV_NAMES,
    goal_success_fn,
    goal_value_bounds,
    is_fetch,
    is_goal_conditioned,
    is_point_maze,
    make_env,
    relabel_reward_fn,
)
from easrl.envs.point_maze import (
    SUCCESS_RADIUS,
    canonical_point_maze_name,
    make_point_maze_env,
    point_maze_compute_reward,
    point_maze_is_success,
)
from easrl.errors import UnknownEnvError

NAMES = ("PointMaze-Medium", "PointMaze-Large")
CONF = str(Path(__file__).resolve().parents[2] / "conf")


@pytest.mark.parametrize("name", NAMES)
def test_keys_dtypes_and_specs(name):
    env = make_env(name, seed=0)
    assert isinstance(env, GymWrapper)  # bare: the transform's raw-gym path applies
    check_env_specs(env)
    td = env.rollout(5)
    for key, dim in (("observation", 4), ("achieved_goal", 2), ("desired_goal", 2)):
        assert td[key].shape == (5, dim) and td[key].dtype == torch.float32
        assert td["next", key].dtype == torch.float32
    assert env.action_spec.shape == (2,)
    assert torch.equal(env.action_spec.space.low, -torch.ones(2))
    assert torch.equal(env.action_spec.space.high, torch.ones(2))
    # achieved goal = the ball's position, the first two observation entries
    torch.testing.assert_close(td["next", "achieved_goal"], td["next", "observation"][:, :2])
    assert set(td["next", "reward"].unique().tolist()) <= {0.0, 1.0}
    env.close()


@pytest.mark.parametrize("name, limit", [("PointMaze-Medium", 600), ("PointMaze-Large", 800)])
def test_default_limits_and_truncation(name, limit):
    env = make_env(name, seed=0)
    assert env._env.spec.max_episode_steps == limit
    assert not env._env.unwrapped.continuing_task  # episodes end at the goal
    env.close()
    env = make_env(name, seed=0, max_episode_steps=7)
    td = env.rollout(100, lambda td: td.set("action", torch.zeros(2)))  # stays put
    assert td.shape == (7,)
    assert bool(td["next", "truncated"][-1]) and not bool(td["next", "terminated"].any())
    env.close()


def test_an_episode_terminates_at_success_with_reward_one():
    env = make_point_maze_env("PointMaze-Medium", seed=0)
    raw = env._env.unwrapped
    start = env.reset()
    # put the goal next to the ball: one step reaches it
    raw.goal = raw.point_env.data.qpos[:2].copy() + np.array([0.3, 0.0])
    still = lambda td: td.set("action", torch.zeros(2))  # noqa: E731
    td = env.rollout(5, still, auto_reset=False, tensordict=start)
    assert td.shape == (1,)
    assert bool(td["next", "terminated"][-1]) and float(td["next", "reward"][-1]) == 1.0
    env.close()


def test_batched_serial_env_and_seeding():
    env = make_env("PointMaze-Large", num_envs=2, seed=5)
    assert isinstance(env, SerialEnv) and env.batch_size == torch.Size([2])
    torch.manual_seed(0)
    td = env.rollout(4)
    assert td["observation"].shape == (2, 4, 4)
    assert not torch.equal(td["desired_goal"][0, 0], td["desired_goal"][1, 0])
    env2 = make_env("PointMaze-Large", num_envs=2, seed=5)
    torch.manual_seed(0)
    td2 = env2.rollout(4)
    torch.testing.assert_close(td["observation"], td2["observation"])
    env.close()
    env2.close()


@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_reward_matches_the_gym_compute_reward_on_random_goals(reward_type):
    env = make_point_maze_env("PointMaze-Medium", seed=0, reward_type=reward_type)
    raw = env._env.unwrapped
    gen = torch.Generator().manual_seed(0)
    achieved = torch.rand(2000, 2, generator=gen) * 6 - 3
    # half of the goals within ~0.6 m of the achieved goal, so both rewards occur
    near = achieved + (torch.rand(2000, 2, generator=gen) - 0.5) * 1.2
    desired = torch.where(torch.arange(2000)[:, None] % 2 == 0, near, -achieved)
    want = raw.compute_reward(achieved.double().numpy(), desired.double().numpy(), {})
    got = point_maze_compute_reward(achieved, desired, reward_type=reward_type)
    np.testing.assert_allclose(got.numpy(), want, rtol=1e-5, atol=1e-6)
    if reward_type == "sparse":
        assert 0 < float(got.mean()) < 1
        relabel = relabel_reward_fn("PointMaze-Medium", sparse=True)
        assert torch.equal(relabel(achieved, desired), got)
        assert point_maze_compute_reward(achieved, desired, keepdim=True).shape == (2000, 1)
        success = goal_success_fn("PointMaze-Medium")(achieved, desired)
        assert torch.equal(success, got.bool())
    env.close()


def test_success_matches_the_envs_info_along_a_rollout():
    from easrl.envs.fetch import _gym

    raw = _gym().make("PointMaze_Medium-v3", continuing_task=True)  # runs past the goal
    obs, info = raw.reset(seed=3)
    for _ in range(200):
        obs, _, _, _, info = raw.step(raw.action_space.sample())
        ag, g = torch.tensor(obs["achieved_goal"]), torch.tensor(obs["desired_goal"])
        assert bool(point_maze_is_success(ag, g)) == info["success"]
    raw.close()
    assert SUCCESS_RADIUS == 0.45


def test_names_and_goal_conditioned_lookups():
    assert set(NAMES) <= set(ENV_NAMES)
    assert all(is_point_maze(n) and is_goal_conditioned(n) and not is_fetch(n) for n in NAMES)
    assert is_goal_conditioned("FetchReach") and not is_goal_conditioned("RobotHand")
    assert canonical_point_maze_name("PointMaze_Medium-v3") == "PointMaze-Medium"
    with pytest.raises(ValueError, match="not a goal-conditioned task"):
        relabel_reward_fn("ContinuousWorld-DownOnly")
    # the Fetch lookup is unchanged: -1/0 within 5 cm
    fetch = relabel_reward_fn("FetchReach", sparse=True)
    assert fetch(torch.zeros(2, 3), torch.tensor([[0.01, 0, 0], [1.0, 0, 0]])).tolist() == [
        -0.0,
        -1.0,
    ]
    # sparse 0/1 and the episode (and every HER copy) ends at success: returns in [0, 1]
    assert goal_value_bounds("PointMaze-Large", 0.99) == (0.0, 1.0)
    assert goal_value_bounds("PointMaze-Large", 0.99, sparse=False) == pytest.approx((0.0, 100.0))
    assert goal_value_bounds("FetchPush", 0.98, sparse=False) == (None, 0.0)


def test_unknown_names_list_the_point_mazes():
    with pytest.raises(UnknownEnvError, match="Did you mean 'PointMaze-Medium'") as err:
        make_env("PointMaze-Medum")
    assert "PointMaze-Medium" in str(err.value) and "PointMaze-Large" in str(err.value)
    with pytest.raises(UnknownEnvError, match="PointMaze-Large"):
        make_env("CartPole")
    with pytest.raises(UnknownEnvError, match="Supported: PointMaze-Medium"):
        make_point_maze_env("PointMaze-Huge")


def test_time_penalty_is_refused():
    with pytest.raises(ValueError, match="time_penalty"):
        make_env("PointMaze-Medium", time_penalty=0.1)


def _compose(*overrides):
    register_configs()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("name", NAMES)
def test_configs_validate_with_her_and_resolve_goal_choices(name):
    from easrl.train.choices import RunChoices, goal_reward_fn
    from easrl.train.evaluation import success_fn_for

    cfg = _compose(
        f"env={name}", "action_space=primitive", "her=true", "algo.critic.clip_targets=true"
    )
    validate(cfg)
    assert cfg.env.demo_env == name and cfg.env.position_control is False
    choices = RunChoices.resolve(cfg)
    assert choices.her and choices.goal_task and choices.eval_envs == 1
    assert choices.policy_keys == ("observation", "desired_goal", "achieved_goal")
    assert choices.value_bounds == (0.0, 1.0)  # sparse, the episode ends at the goal
    reward = goal_reward_fn(name, sparse=True)
    assert reward(torch.zeros(1, 2), torch.tensor([[0.2, 0.0]])).tolist() == [1.0]
    assert reward.terminal_success is not None  # HER copies terminate at their success
    latent = RunChoices.resolve(_compose(f"env={name}"))
    assert latent.critic_input == "latent"  # forces, not displacements
    success = success_fn_for(name)
    from tensordict import TensorDict

    last = TensorDict(
        {
            ("next", "achieved_goal"): torch.tensor([1.0, 1.0]),
            ("next", "desired_goal"): torch.tensor([1.3, 1.0]),
        },
        [],
    )
    assert success(last) is True
    last["next", "desired_goal"] = torch.tensor([2.0, 1.0])
    assert success(last) is False


def test_a_tiny_sac_her_run_on_point_maze(tmp_path):
    """SAC + HER with primitive actions runs end to end (relabelling with PointMaze's reward)."""
    from easrl.config import (
        ActionSpaceConfig,
        EnvConfig,
        LoggerConfig,
        SACConfig,
        SACScheduleConfig,
        TrainConfig,
    )
    from easrl.train.run import run_from_config

    cfg = TrainConfig(
        env=EnvConfig(name="PointMaze-Medium", max_episode_steps=20, demo_env="PointMaze-Medium"),
        algo=SACConfig(hidden=[8], batch_size=8, schedule=SACScheduleConfig(init_random_frames=8)),
        action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
        logger=LoggerConfig(wandb=False),
        total_env_steps=48,
        eval_every=0,
        eval_episodes=1,
        checkpoint_every=0,
        progress=False,
        plot=False,
    )
    summary = run_from_config(cfg, str(tmp_path / "run"))
    assert summary["status"] == "ok" and summary["env_steps"] == 48
    assert 0.0 <= summary["success_rate"] <= 1.0


def test_the_latent_transform_runs_chunks_on_the_raw_gym_path():
    from torchrl.envs import TransformedEnv

    from easrl.decoders.simple import RawChunkDecoder
    from easrl.transform import LatentActionTransform

    decoder = RawChunkDecoder(action_dim=2, chunk_length=3)
    for execution in ("gym", "generic"):
        base = make_env("PointMaze-Medium", seed=0)
        transform = LatentActionTransform(
            decoder, execution=execution, stack_steps=True, stack_keys=["achieved_goal"]
        )
        env = TransformedEnv(base, transform)
        torch.manual_seed(0)
        td = env.rollout(4)
        assert td["next", "chunk_length"].flatten().tolist() == [3, 3, 3, 3]
        assert td["next", "chunk", "achieved_goal"].shape == (4, 3, 2)
        if execution == "gym":
            fast = td
        env.close()
    torch.testing.assert_close(fast["next", "observation"], td["next", "observation"])
