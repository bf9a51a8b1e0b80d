"""The WallGap collapse probes (docs/wallgap.md): what the discount rewards, and what the
training episodes did.

* :func:`discounted_values`: the discounted value, from the start, of a slow path to the goal
  (stand still ``wait`` steps, then the scripted expert) and of pressing against the wall on
  the goal's side, at several discounts. A time-limit cut is bootstrapped as a learner
  bootstraps it (the wall's last reward continued forever).
* :func:`episode_rounds`: a run's training-episode success in rounds of 32 consecutive
  finished episodes, each batch's rate weighted by the episodes it covers
  (``train/episodes``). A batch's rate covers only the episodes that ended in it: with
  synchronised worlds the early batches of a round hold just the goal's early finishers, so
  per-batch rates read as 1.00 where 13 of 32 episodes succeeded.
* :func:`collapse`: whether a run, once a round reached 0.9, later fell below 0.8.

Examples:
    >>> rounds = [0.1, 0.95, 0.85, 1.0]
    >>> collapse(rounds)
    {'first_round_at_0.9': 1, 'min_after': 0.85, 'collapsed': False}
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from pathlib import Path

import torch

ROUND_EPISODES = 32
"""Finished training episodes per round (one per world of experiment 1's 32 worlds)."""


def wallgap_rewards(
    policy: Callable, worlds: int = 64, steps: int = 400
) -> tuple[torch.Tensor, torch.Tensor]:
    """``[worlds, steps]`` rewards of one WallGap episode per world under ``policy(td, t)``
    (0 after the episode's end), and which worlds reached the goal."""
    from easrl.envs.continuous_world import ContinuousWorldEnv

    env = ContinuousWorldEnv("WallGap", batch_size=[worlds], max_episode_steps=steps)
    env.set_seed(0)
    td = env.reset()
    alive = torch.ones(worlds, dtype=torch.bool)
    success = torch.zeros(worlds, dtype=torch.bool)
    rewards = torch.zeros(worlds, steps)
    for t in range(steps):
        out = env.step(policy(td, t))
        rewards[:, t] = torch.where(alive, out["next", "reward"].squeeze(-1), 0.0)
        success |= alive & out["next", "terminated"].squeeze(-1)
        alive &= ~out["next", "done"].squeeze(-1)
        td = out["next"].clone()
    return rewards, success


def late_expert(wait: int) -> Callable:
    """Stand still for ``wait`` steps, then the scripted WallGap expert."""
    from easrl.envs.cw_experts import make_continuous_world_expert

    expert = make_continuous_world_expert("WallGap")

    def policy(td, t):
        td = expert(td)
        if t < wait:
            td["action"] = torch.zeros_like(td["action"])
        return td

    return policy


def wall_hug(td, t):
    """Accelerate toward the goal, wall or not: the greedy answer to ``-|p - g|``."""
    obs = td["observation"]
    td["action"] = torch.sign(obs[:, 4:6] - obs[:, 0:2])
    return td


def discounted_value(rewards: torch.Tensor, success: torch.Tensor, gamma: float) -> float:
    """Mean discounted return of ``rewards [N, T]``, a cut episode bootstrapped forever.

    Examples:
        >>> discounted_value(torch.ones(1, 2), torch.tensor([True]), 0.5)
        1.5
    """
    T = rewards.shape[1]
    discounted = (rewards * gamma ** torch.arange(T, dtype=torch.float32)).sum(1)
    tail = torch.where(success, 0.0, rewards[:, -1] * gamma**T / (1 - gamma))
    return float((discounted + tail).mean())


def discounted_values(
    waits: Sequence[int] = (0, 50, 100, 150, 200),
    gammas: Sequence[float] = (0.99, 0.995, 0.999),
    worlds: int = 64,
    steps: int = 400,
) -> list[dict[str, float | str]]:
    """One row per behaviour: success, undiscounted return, value at each of ``gammas``."""
    behaviours = [(f"expert after {w} steps still", late_expert(w)) for w in waits]
    behaviours.append(("press against the wall", wall_hug))
    rows = []
    for name, policy in behaviours:
        rewards, success = wallgap_rewards(policy, worlds, steps)
        row: dict[str, float | str] = {
            "behaviour": name,
            "success": float(success.float().mean()),
            "return": float(rewards.sum(1).mean()),
        }
        for g in gammas:
            row[f"value at {g}"] = discounted_value(rewards, success, g)
        rows.append(row)
    return rows


def _scalars(run_dir: Path, name: str) -> dict[float, float]:
    out: dict[float, float] = {}
    for path in sorted(Path(run_dir).glob(f"logs/*/scalars/train/{name}.csv")):
        with open(path) as f:
            for row in list(csv.reader(f))[1:]:
                out[float(row[0])] = float(row[1])
    return out


def episode_rounds(run_dir: str | Path, size: int = ROUND_EPISODES) -> list[tuple[float, float]]:
    """``(last env step, success rate)`` per round of ``size`` finished training episodes.

    Runs logged before ``train/episodes`` existed weight every batch as one episode.
    """
    rates = _scalars(Path(run_dir), "success_rate")
    counts = _scalars(Path(run_dir), "episodes")
    rounds, hits, seen = [], 0.0, 0.0
    for step in sorted(rates):
        n = counts.get(step, 1.0)
        hits += rates[step] * n
        seen += n
        if seen >= size:
            rounds.append((step, hits / seen))
            hits, seen = 0.0, 0.0
    return rounds


def collapse(rates: Sequence[float], reach: float = 0.9, hold: float = 0.8) -> dict:
    """Where the rounds first reach ``reach``, their minimum after that, and whether it fell
    below ``hold`` (``None`` fields when no round reached ``reach``)."""
    first = next((i for i, r in enumerate(rates) if r >= reach), None)
    if first is None:
        return {"first_round_at_0.9": None, "min_after": None, "collapsed": None}
    after = list(rates[first + 1 :]) or [rates[first]]
    return {
        "first_round_at_0.9": first,
        "min_after": min(after),
        "collapsed": min(after) < hold,
    }
