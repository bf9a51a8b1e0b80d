"""paper.probes.random_reach: the untrained policies' goal-reaching rate per ladder level."""

import torch

from paper.probes.random_reach import first_episode_reached, ladder_random_reach


def test_only_a_first_episode_that_ends_at_the_goal_counts():
    done = torch.tensor([[0, 1, 0, 1], [0, 0, 0, 1], [1, 0, 1, 0], [0, 0, 0, 0]], dtype=torch.bool)
    terminated = torch.tensor(
        [[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0]], dtype=torch.bool
    )
    # world 0 reached it; world 1 timed out; world 2 timed out first, reached it later; 3 ran on
    assert first_episode_reached(terminated, done) == [1.0, 0.0, 0.0, 0.0]


def test_random_primitive_policy_finds_the_easiest_goal_more_often_than_the_corner():
    table = ladder_random_reach([0, 2], spaces=("primitive",), worlds=200)
    easy, hard = table[0]["primitive"], table[2]["primitive"]
    assert 0.2 < easy <= 1.0 and hard < 0.05
