"""The search ladder's configs (conf/env/ContinuousWorld-Ladder*.yaml, experiment=search_ladder)
and the env keys they use: ``env.physics`` and ``env.level``."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from easrl.config import register_configs
from easrl.config_validation import validate
from easrl.errors import ConfigError
from easrl.train.builders import make_env

CONF = Path(__file__).resolve().parents[1] / "conf"
LADDER = "ContinuousWorld-Ladder"
LEVELS = sorted(int(p.stem.removeprefix(LADDER)) for p in CONF.glob(f"env/{LADDER}*.yaml"))
register_configs()


def _compose(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def test_ladder_has_at_least_four_consecutive_levels():
    assert len(LEVELS) >= 4 and LEVELS == list(range(len(LEVELS)))


@pytest.mark.parametrize("level", LEVELS)
def test_each_level_composes_sparse_and_labelled(level):
    cfg = _compose("experiment=search_ladder", f"env=ContinuousWorld-Ladder{level}")
    validate(cfg)
    assert cfg.env.level == level and cfg.env.sparse is True
    assert cfg.env.demo_env == cfg.env.name == "ContinuousWorld-DownAndUp"
    assert cfg.algo.name == "ppo" and 0 < cfg.env.physics.goal_fraction <= 1


def test_levels_get_harder_goal_farther_or_time_shorter():
    envs = [_compose(f"env=ContinuousWorld-Ladder{i}").env for i in LEVELS]
    for easier, harder in zip(envs, envs[1:]):
        farther = harder.physics.goal_fraction >= easier.physics.goal_fraction
        shorter = harder.max_episode_steps <= easier.max_episode_steps
        assert farther and shorter
        assert (harder.physics.goal_fraction, -harder.max_episode_steps) != (
            easier.physics.goal_fraction,
            -easier.max_episode_steps,
        )


def test_physics_reaches_the_env_the_policy_acts_in():
    cfg = _compose(
        "env=ContinuousWorld-Ladder1", "algo=ppo", "action_space=primitive", "env.num_envs=4"
    )
    env = make_env(cfg, None, num_envs=4, seed=0)
    assert env.base_env.physics.goal_fraction == cfg.env.physics.goal_fraction < 1
    assert env.base_env.sparse and env.base_env.max_episode_steps == cfg.env.max_episode_steps


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["env=FetchReach", "+env.physics.goal_fraction=0.5"], "FetchReach is not a Continuous"),
        (["env=ContinuousWorld-DownOnly", "+env.physics.goal_frac=0.5"], "valid ones: dt"),
        (["env=ContinuousWorld-DownOnly", "+env.physics.goal_fraction=0"], r"lie in \(0, 1\]"),
    ],
)
def test_bad_physics_is_refused_in_one_line(overrides, message):
    cfg = _compose("algo=ppo", *overrides)
    with pytest.raises(ConfigError, match=message) as err:
        validate(cfg)
    assert "\n" not in str(err.value) and "env.physics" in str(err.value)
