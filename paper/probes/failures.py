"""How a Fetch object task's episodes fail: each episode sorted into one outcome.

The eval success rate says how often a policy places the object; it does not say why the
rest fail. For FetchPickAndPlace and FetchPush (whose ``achieved_goal`` is the object's
position) every episode is sorted, first match wins, into:

- ``success``: the object ends within 5 cm of the goal (Fetch's own rule);
- ``left_the_goal``: it came within 5 cm at some step but ended outside (overshoot, or
  a drop after reaching);
- ``untouched``: the object never moved 1 cm;
- ``lifted_elsewhere``: it was lifted 2 cm or more off its start height but never came
  near the goal (a grasp that carried it to the wrong place, or dropped it);
- ``pushed_not_lifted``: it moved but was never lifted and never came near the goal (a
  missed or failed grasp that shoved it across the table).

Each outcome also keeps whether the goal was in the air (2 cm or more above the object's
start), the executed macro length and the final distance, so the summary can split the
failures by goal height. ``python paper/scripts/failure_probe.py <run folder>`` prints it
for a run's checkpoint.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> after_each_step = torch.tensor([[0.05, 0.0, 0.03], [0.2, 0.0, 0.1]])
    >>> episode = TensorDict({
    ...     "achieved_goal": torch.zeros(2, 3),  # the object's start
    ...     "desired_goal": torch.tensor([0.21, 0.0, 0.1]).expand(2, 3),
    ...     "next": {"achieved_goal": after_each_step}}, [2])
    >>> outcome = episode_outcome(episode)
    >>> outcome["outcome"], outcome["goal_in_air"], round(outcome["final_distance"], 3)
    ('success', True, 0.01)
    >>> summary = summarise([outcome, {**outcome, "outcome": "untouched", "final_distance": 0.3}])
    >>> summary["shares"]["success"], summary["shares"]["untouched"], summary["episodes"]
    (0.5, 0.5, 2)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torch import Tensor, nn

__all__ = ["OUTCOMES", "GOAL_RADIUS", "episode_outcome", "summarise", "prior_mean_policy"]

OUTCOMES = ("success", "left_the_goal", "untouched", "lifted_elsewhere", "pushed_not_lifted")
"""The outcome classes, in the order an episode is tested against them."""

GOAL_RADIUS = 0.05
"""Fetch's success distance (m) between the object and the goal."""

MOVED = 0.01
"""The object counts as touched once it moved this far (m) from its start."""

LIFTED = 0.02
"""The object counts as lifted (and a goal as in the air) this high (m) above its start."""


def episode_outcome(episode: TensorDictBase) -> dict[str, Any]:
    """One episode's outcome class and measurements.

    Args:
        episode: a ``[T]`` tensordict of policy steps with ``"achieved_goal"``,
            ``"desired_goal"`` and ``("next", "achieved_goal")`` (the object's position on
            FetchPush / FetchPickAndPlace), and ``("next", "chunk_length")`` if the actions
            were macro actions.

    Returns:
        ``outcome`` (one of :data:`OUTCOMES`), ``goal_in_air``, ``final_distance``,
        ``closest_distance``, ``moved``, ``lifted`` (m) and ``macro_length``.
    """
    start = episode.get("achieved_goal")[0]
    goal = episode.get("desired_goal")[0]
    path = episode.get(("next", "achieved_goal"))
    distances = (path - goal).norm(dim=-1)
    final, closest = float(distances[-1]), float(distances.min())
    moved = float((path - start).norm(dim=-1).max())
    lifted = float(path[:, 2].max() - start[2])
    if final < GOAL_RADIUS:
        outcome = "success"
    elif closest < GOAL_RADIUS:
        outcome = "left_the_goal"
    elif moved < MOVED:
        outcome = "untouched"
    elif lifted >= LIFTED:
        outcome = "lifted_elsewhere"
    else:
        outcome = "pushed_not_lifted"
    lengths = episode.get(("next", "chunk_length"), None)
    macro = 1.0 if lengths is None else float(lengths.float().mean())
    return {
        "outcome": outcome,
        "goal_in_air": float(goal[2] - start[2]) >= LIFTED,
        "final_distance": final,
        "closest_distance": closest,
        "moved": moved,
        "lifted": lifted,
        "macro_length": macro,
    }


def _share(rows: Sequence[dict[str, Any]], name: str) -> float:
    return sum(r["outcome"] == name for r in rows) / len(rows) if rows else float("nan")


def summarise(outcomes: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The share of each outcome, overall and by goal height, with each one's mean macro
    length and final distance.

    Raises:
        ValueError: no outcomes.
    """
    if not outcomes:
        raise ValueError("summarise needs at least one episode's outcome")
    air = [o for o in outcomes if o["goal_in_air"]]
    table = [o for o in outcomes if not o["goal_in_air"]]
    per_outcome = {}
    for name in OUTCOMES:
        rows = [o for o in outcomes if o["outcome"] == name]
        per_outcome[name] = {
            "episodes": len(rows),
            "macro_length": _mean([r["macro_length"] for r in rows]),
            "final_distance": _mean([r["final_distance"] for r in rows]),
        }
    return {
        "episodes": len(outcomes),
        "goals_in_air": len(air),
        "shares": {name: _share(outcomes, name) for name in OUTCOMES},
        "success_goal_in_air": _share(air, "success"),
        "success_goal_on_table": _share(table, "success"),
        "per_outcome": per_outcome,
    }


def _mean(values: Sequence[float]) -> float:
    return float(torch.tensor(values).mean()) if values else float("nan")


class _PriorMean(nn.Module):
    def __init__(self, prior: nn.Module, low: Tensor, high: Tensor) -> None:
        super().__init__()
        self.prior = prior
        self.register_buffer("low", low.clone())
        self.register_buffer("high", high.clone())

    def forward(self, observation: Tensor) -> Tensor:
        loc, _ = self.prior(observation)
        return torch.maximum(torch.minimum(loc, self.high), self.low)


def prior_mean_policy(prior: nn.Module, low: Tensor, high: Tensor) -> TensorDictModule:
    """A policy that plays a skill prior's mean ``mu(s)``, clipped to the latent box.

    What the prior alone would do, through the run's decoder: the learned prior reads the
    observation only (no goal), so it shows which skills the demos taught, not where to go.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from easrl.decoders.skill_prior import StandardNormalPrior
        >>> policy = prior_mean_policy(StandardNormalPrior(2), -torch.ones(2), torch.ones(2))
        >>> policy(TensorDict({"observation": torch.zeros(3, 5)}, [3]))["action"].shape
        torch.Size([3, 2])
    """
    return TensorDictModule(
        _PriorMean(prior, low, high), in_keys=["observation"], out_keys=["action"]
    )
