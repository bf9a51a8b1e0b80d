"""The PointMaze scripted expert: success over random start/goal pairs, phases, planner, demos."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from easrl.demos.dataset import collect_demos
from easrl.envs import make_env, make_expert
from easrl.envs.maze_experts import (
    MazeGeometry,
    MazePlanner,
    PointMazeExpert,
    make_point_maze_expert,
    point_maze_expert_stats,
)
from easrl.errors import SpecMismatchError

NAMES = ("PointMaze-Medium", "PointMaze-Large")


@pytest.mark.parametrize("name", NAMES)
def test_expert_reaches_random_goals(name):
    """20 random start/goal pairs here (~4 s each maze); the 100-pair number is the slow
    test below (docs/pointmaze.md: 1.00 on both mazes)."""
    stats = point_maze_expert_stats(name, n_episodes=20, seed=1)
    assert stats["success_rate"] >= 0.99
    assert stats["max_length"] < {"PointMaze-Medium": 600, "PointMaze-Large": 800}[name]


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_expert_reaches_100_random_goals(name):
    stats = point_maze_expert_stats(name, n_episodes=100, seed=0)
    assert stats["success_rate"] >= 0.99


def test_expert_with_noise_still_succeeds_and_is_reproducible():
    a = point_maze_expert_stats("PointMaze-Medium", n_episodes=5, seed=2, noise=0.3)
    b = point_maze_expert_stats("PointMaze-Medium", n_episodes=5, seed=2, noise=0.3)
    assert a == b and a["success_rate"] == 1.0


def test_phases_count_corridor_runs_down_to_the_goal():
    env = make_env("PointMaze-Large", seed=4)
    expert = make_expert("PointMaze-Large", env=env)
    td = env.rollout(800, expert)
    phase = td["expert_phase"]
    assert phase.dtype == torch.int64 and int(phase[-1]) == 0
    assert bool(td["next", "terminated"][-1])
    runs = phase.unique_consecutive()
    assert len(runs) >= 2 and int(runs[0]) == len(runs) - 1  # one switch per turn
    assert td["action"].abs().max() <= 1.0
    env.close()


def test_planner_uses_the_mazes_cell_centres_and_shortest_paths():
    env = make_env("PointMaze-Medium", seed=0)
    maze = env._env.unwrapped.maze
    geo = MazeGeometry.from_maze(maze)
    for i, j in geo.cells():
        np.testing.assert_allclose(geo.center(i, j), maze.cell_rowcol_to_xy(np.array([i, j])))
        x, y = geo.center(i, j)
        assert tuple(maze.cell_xy_to_rowcol(np.array([x, y]))) == (i, j)
    assert len(geo.cells()) == len(maze.unique_goal_locations)
    planner = MazePlanner(geo)
    g = planner.goal_index[6][6]
    assert int(planner.runs[g, 6, 6, 4]) == 0  # in the goal cell
    assert bool(planner.last_run[g, 6, 5, 4])  # next to it: aim at the goal itself
    # (1, 1) -> (6, 6) turns five times at the least: right, down, right, down, right, down
    assert int(planner.runs[g, 1, 1, 4]) == 6
    env.close()


def test_expert_writes_action_and_phase_for_any_batch_shape():
    expert = PointMazeExpert("PointMaze-Medium")
    td = TensorDict(
        {"observation": torch.zeros(3, 2, 4), "desired_goal": torch.full((3, 2, 2), 1.5)},
        [3, 2],
    )
    out = expert(td)
    assert out["action"].shape == (3, 2, 2) and out["expert_phase"].shape == (3, 2)
    with pytest.raises(KeyError, match="desired_goal"):
        expert(TensorDict({"observation": torch.zeros(4)}, []))


def test_expert_checks_the_env():
    with pytest.raises(SpecMismatchError, match="2-dim action"):
        make_point_maze_expert("PointMaze-Medium", env=make_env("FetchReach"))


def test_collect_demos_records_successful_random_pairs():
    env = make_env("PointMaze-Medium", seed=0)
    demos = collect_demos(env, make_expert("PointMaze-Medium", env=env), 3, seed=0, progress=False)
    assert demos.meta["success_rate"] == 1.0 and demos.meta["n_episodes"] == 3
    assert "expert_phase" in demos.td.keys()
    starts = demos.td["desired_goal"][demos.td["step"] == 0]
    assert len(torch.unique(starts, dim=0)) == 3  # a new goal every episode
    env.close()
