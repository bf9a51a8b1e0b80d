"""WallGap's discounted objective: under the preset's discount, reaching the goal must pay.

WallGap rewards ``-|p - g|`` per step and ``+200`` at the goal, which ends the episode; the
episode is cut at 400 steps, and a cut is bootstrapped (a time limit, not an end of the
task). Pressing against the wall on the goal's side keeps ``|p - g|`` near 0.85 and never
ends. At ``gamma = 0.99`` that wall is worth more than any goal path slower than the
scripted expert's (a path with an undiscounted return of -162, 190 better than the wall's
-351, is worth -126 against the wall's -94), so a learner that finds the goal is right, by
its own objective, to give it up: the collapse of docs/wallgap.md. These tests hold the
preset's discount to the task.
"""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from easrl.config import register_configs
from easrl.envs.continuous_world import ContinuousWorldEnv
from easrl.envs.cw_experts import make_continuous_world_expert

CONF = str(Path(__file__).resolve().parents[2] / "conf")
register_configs()
N_WORLDS = 8


def _preset_gamma(experiment: str) -> float:
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={experiment}"])
    return float(cfg.algo.gamma)


def _rewards(policy) -> tuple[torch.Tensor, torch.Tensor]:
    """``[N, 400]`` rewards of one episode per world (0 after its end), and who succeeded."""
    env = ContinuousWorldEnv("WallGap", batch_size=[N_WORLDS], max_episode_steps=400)
    env.set_seed(0)
    td = env.reset()
    alive = torch.ones(N_WORLDS, dtype=torch.bool)
    success = torch.zeros(N_WORLDS, dtype=torch.bool)
    rewards = torch.zeros(N_WORLDS, 400)
    for t in range(400):
        out = env.step(policy(td, t))
        rewards[:, t] = torch.where(alive, out["next", "reward"].squeeze(-1), 0.0)
        success |= alive & out["next", "terminated"].squeeze(-1)
        alive &= ~out["next", "done"].squeeze(-1)
        td = out["next"].clone()
    return rewards, success


def _value(rewards: torch.Tensor, success: torch.Tensor, gamma: float) -> float:
    """Mean discounted return from the start, a time-limit cut bootstrapped as a learner does
    (the last reward continued forever: the state at the cut is the wall, unchanged)."""
    T = rewards.shape[1]
    discounted = (rewards * gamma ** torch.arange(T, dtype=torch.float32)).sum(1)
    tail = torch.where(success, 0.0, rewards[:, -1] * gamma**T / (1 - gamma))
    return float((discounted + tail).mean())


def _late_expert(wait: int):
    """Stand still for ``wait`` steps, then the scripted expert: a slow path to the goal."""
    expert = make_continuous_world_expert("WallGap")

    def policy(td, t):
        td = expert(td)
        if t < wait:
            td["action"] = torch.zeros_like(td["action"])
        return td

    return policy


def _wall_hug(td, t):
    """Accelerate toward the goal, wall or not: the greedy answer to ``-|p - g|``."""
    obs = td["observation"]
    td["action"] = torch.sign(obs[:, 4:6] - obs[:, 0:2])
    return td


@pytest.fixture(scope="module")
def behaviours():
    slow, wall = _rewards(_late_expert(100)), _rewards(_wall_hug)
    assert bool(slow[1].all()) and not bool(wall[1].any())
    assert float(slow[0].sum(1).mean()) > float(wall[0].sum(1).mean()) + 150
    return slow, wall


def test_at_gamma_099_the_wall_is_worth_more_than_a_slow_goal_path(behaviours):
    slow, wall = behaviours
    assert _value(*wall, 0.99) > _value(*slow, 0.99)


@pytest.mark.parametrize("experiment", ["paper_search", "paper_search_sac"])
def test_under_the_presets_discount_a_slow_goal_path_beats_the_wall(behaviours, experiment):
    slow, wall = behaviours
    gamma = _preset_gamma(experiment)
    assert _value(*slow, gamma) > _value(*wall, gamma) + 100, f"algo.gamma={gamma}"
