"""paper.probes.random_reach: the untrained policies' goal-reaching rate per ladder level."""

import subprocess
import sys
from pathlib import Path

import torch

from paper.probes.random_reach import first_episode_reached


def test_only_a_first_episode_that_ends_at_the_goal_counts():
    done = torch.tensor([[0, 1, 0, 1], [0, 0, 0, 1], [1, 0, 1, 0], [0, 0, 0, 0]], dtype=torch.bool)
    terminated = torch.tensor(
        [[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0]], dtype=torch.bool
    )
    # world 0 reached it; world 1 timed out; world 2 timed out first, reached it later; 3 ran on
    assert first_episode_reached(terminated, done) == [1.0, 0.0, 0.0, 0.0]


def test_random_primitive_policy_finds_the_easiest_goal_more_often_than_the_corner():
    """Through the script, in its own process (Hydra's ConfigStore is per process, and the
    library's tests register schemas of their own)."""
    script = Path(__file__).resolve().parents[1] / "scripts" / "random_reach.py"
    out = subprocess.run(
        [sys.executable, str(script), "worlds=200", "spaces=[primitive]"],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    ).stdout
    rows = [
        line.split("|") for line in out.splitlines() if line.startswith("| ") and "---" not in line
    ]
    reach = {int(r[1]): float(r[3]) for r in rows[1:]}
    assert sorted(reach) == list(range(len(reach))) and len(reach) >= 4
    assert 0.2 < reach[0] <= 1.0 and reach[max(reach)] < 0.05
