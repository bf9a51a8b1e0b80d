"""Fetch env builders: keys, dtypes, specs, batching, seeding, limits, reward functions."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from torchrl.envs import GymWrapper, SerialEnv
from torchrl.envs.utils import check_env_specs

from easrl.envs import make_env
from easrl.envs.fetch import (
    DISTANCE_THRESHOLD,
    FETCH_ENV_IDS,
    _gym,
    canonical_fetch_id,
    fetch_compute_reward,
    fetch_is_success,
    make_fetch_env,
)
from easrl.errors import UnknownEnvError

OBS_DIM = {"FetchReach-v4": 10, "FetchPush-v4": 25, "FetchPickAndPlace-v4": 25}


def test_reach_keys_dtypes_and_specs():
    env = make_fetch_env("FetchReach-v4", seed=0)
    assert isinstance(env, GymWrapper)  # bare: the transform's gym fast path applies
    check_env_specs(env)
    td = env.rollout(5)
    assert td.batch_size == torch.Size([5])
    for key, dim in (("observation", 10), ("achieved_goal", 3), ("desired_goal", 3)):
        assert td[key].shape == (5, dim) and td[key].dtype == torch.float32
        assert td["next", key].dtype == torch.float32
    assert td["action"].shape == (5, 4)
    assert env.action_spec.shape == (4,)
    assert torch.equal(env.action_spec.space.low, -torch.ones(4))
    assert torch.equal(env.action_spec.space.high, torch.ones(4))
    assert td["next", "reward"].shape == (5, 1)
    assert set(td["next", "reward"].unique().tolist()) <= {-1.0, 0.0}
    env.close()


@pytest.mark.parametrize("env_id", ["FetchPush-v4", "FetchPickAndPlace-v4"])
def test_object_tasks_observation_layout(env_id):
    env = make_fetch_env(env_id, seed=1)
    td = env.reset()
    obs = td["observation"]
    assert obs.shape == (OBS_DIM[env_id],)
    # object_rel_pos = object_pos - grip_pos; achieved goal = object position
    torch.testing.assert_close(obs[6:9], obs[3:6] - obs[0:3], atol=1e-5, rtol=0)
    torch.testing.assert_close(td["achieved_goal"], obs[3:6])
    env.close()


def test_batched_serial_env_and_seeding():
    env = make_fetch_env("FetchPickAndPlace", num_envs=2, seed=5)
    assert isinstance(env, SerialEnv) and env.batch_size == torch.Size([2])
    torch.manual_seed(0)  # the random actions
    td = env.rollout(4)
    assert td["observation"].shape == (2, 4, 25)
    # workers are seeded differently, the same seed reproduces the rollout
    assert not torch.equal(td["desired_goal"][0], td["desired_goal"][1])
    env2 = make_fetch_env("FetchPickAndPlace", num_envs=2, seed=5)
    torch.manual_seed(0)
    td2 = env2.rollout(4)
    torch.testing.assert_close(td["observation"], td2["observation"])
    env.close()
    env2.close()


def test_max_episode_steps_truncates():
    env = make_fetch_env("FetchReach-v4", max_episode_steps=7, seed=0)
    td = env.rollout(100)
    assert td.shape == (7,)
    assert bool(td["next", "truncated"][-1]) and not bool(td["next", "terminated"].any())
    assert not bool(td["next", "done"][:-1].any())
    env.close()


def test_dense_reward_is_minus_distance():
    env = make_fetch_env("FetchReach-v4", reward_type="dense", seed=0)
    td = env.rollout(5)
    dist = (td["next", "achieved_goal"] - td["next", "desired_goal"]).norm(dim=-1, keepdim=True)
    torch.testing.assert_close(td["next", "reward"], -dist, atol=1e-5, rtol=1e-5)
    env.close()
    # the registry maps sparse=False to the dense reward
    env = make_env("FetchReach", sparse=False, seed=0)
    assert float(env.rollout(2)["next", "reward"][0]) != -1.0
    env.close()


def test_unknown_id_and_bad_arguments():
    with pytest.raises(UnknownEnvError, match="FetchPush-v4"):
        make_fetch_env("FetchPsh-v4")
    with pytest.raises(UnknownEnvError, match="Supported"):
        canonical_fetch_id("FetchSlide-v4")
    with pytest.raises(ValueError, match="reward_type"):
        make_fetch_env("FetchReach", reward_type="shaped")
    with pytest.raises(ValueError, match="num_envs"):
        make_fetch_env("FetchReach", num_envs=0)
    assert canonical_fetch_id("FetchReach") == "FetchReach-v4"


@pytest.mark.parametrize("env_id", FETCH_ENV_IDS)
@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_compute_reward_equals_gymnasium(env_id, reward_type):
    raw = _gym().make(env_id, reward_type=reward_type).unwrapped
    gen = np.random.default_rng(0)
    achieved = gen.uniform(1.0, 1.6, size=(64, 3))
    desired = achieved + gen.normal(scale=0.05, size=(64, 3))  # straddles the 5 cm radius
    want = raw.compute_reward(achieved, desired, {})
    got = fetch_compute_reward(
        env_id, torch.as_tensor(achieved), torch.as_tensor(desired), reward_type
    )
    assert got.shape == (64,)
    np.testing.assert_allclose(got.numpy(), want, rtol=1e-6, atol=1e-7)
    if reward_type == "sparse":
        assert 0 < (want == 0).sum() < 64  # both outcomes were exercised
    kept = fetch_compute_reward(
        env_id, torch.as_tensor(achieved), torch.as_tensor(desired), reward_type, keepdim=True
    )
    assert kept.shape == (64, 1)
    raw.close()


def test_is_success_matches_info_and_threshold():
    raw = _gym().make("FetchReach-v4")
    obs, _ = raw.reset(seed=0)
    for _ in range(10):
        obs, _, _, _, info = raw.step(
            np.clip((obs["desired_goal"] - obs["observation"][:3]) * 20, -1, 1).tolist() + [0.0]
        )
        ok = fetch_is_success(
            torch.as_tensor(obs["achieved_goal"]), torch.as_tensor(obs["desired_goal"])
        )
        assert bool(ok) == bool(info["is_success"])
    assert bool(info["is_success"])  # the loop reached the goal
    x = torch.zeros(3)
    assert bool(fetch_is_success(x, x + torch.tensor([DISTANCE_THRESHOLD * 0.99, 0, 0])))
    assert not bool(fetch_is_success(x, x + torch.tensor([DISTANCE_THRESHOLD * 1.01, 0, 0])))
    raw.close()


def test_headless_construction_without_display():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MUJOCO_GL")}
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])
    code = (
        "from easrl.envs.fetch import make_fetch_env;"
        "e = make_fetch_env('FetchPickAndPlace', seed=0); print(e.rollout(3).shape)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "torch.Size([3])" in out.stdout


@pytest.mark.slow
def test_parallel_env():
    env = make_fetch_env("FetchReach", num_envs=2, parallel=True, seed=0)
    td = env.rollout(3)
    assert td["observation"].shape == (2, 3, 10)
    env.close()


def test_importing_the_fetch_envs_writes_nothing_to_stderr():
    """gymnasium-robotics' import-time notice (about its Adroit envs) is held back, so an
    easrl error message stays the one line on stderr; other output would pass through."""
    out = subprocess.run(
        [sys.executable, "-c", "import easrl.envs.fetch"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
