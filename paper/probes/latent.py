"""Which latent units set a decoder's macro length, and where a trained policy puts them.

A FAVAE decoder learns its latent space from demos whose segment latents follow the prior
``N(0, I)``; the policy acts in a box around it (``action_space.latent_low/high``, ``[-3,
3]`` by default). Two measurements show whether a policy picks short macro actions by
steering into a corner of that box that the demos never used:

- :func:`length_by_unit`: the mean decoded length with one unit held at each of
  ``values`` and the others drawn from the prior. A unit whose sweep moves the length a
  lot is a *length unit* (on the Fetch preset's decoder, one unit of the coarsest ladder
  takes the mean length from about 30 steps at -3 to about 3 at +3).
- :func:`edge_fraction`: per unit, how often a set of latents lies near the box's
  boundary. Under the prior that is rare (about 1.6% of draws beyond 80% of a ``[-3, 3]``
  box's half-width); a policy that saturates its tanh on a unit has it near 1.

``python paper/scripts/latent_probe.py <run folder>`` prints both for a run's checkpoint, for the
policy's latents in the states it last trained on.

Examples:
    >>> import torch
    >>> from easrl.decoders.simple import ActionRepeatDecoder
    >>> dec = ActionRepeatDecoder(action_dim=1, max_repeat=4)  # z[-1] sets the length
    >>> profile = length_by_unit(dec, values=(-1.0, 1.0), samples=64)
    >>> profile[1][-1.0] < profile[1][1.0], profile[0][-1.0] == profile[0][1.0]
    (True, True)
    >>> z = torch.tensor([[0.95, 0.0], [-0.9, 0.1]])
    >>> edge_fraction(z, low=-1.0, high=1.0).tolist()
    [1.0, 0.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.envs.utils import ExplorationType, set_exploration_type

from easrl.decoders.base import ActionSequenceDecoder

__all__ = ["length_by_unit", "edge_fraction", "decoded_lengths", "latent_usage"]


def decoded_lengths(decoder: ActionSequenceDecoder, latents: Tensor) -> Tensor:
    """The executed length (env steps) of each latent's macro action, as a float tensor."""
    with torch.no_grad():
        _, lengths = decoder.decode(latents)
    return lengths.reshape(latents.shape[:-1]).float()


def length_by_unit(
    decoder: ActionSequenceDecoder,
    values: Sequence[float] = (-3.0, -1.5, 0.0, 1.5, 3.0),
    samples: int = 1000,
    seed: int = 0,
) -> dict[int, dict[float, float]]:
    """``{unit: {value: mean decoded length}}`` with ``unit`` held at ``value``.

    The other units are drawn from the prior ``N(0, 1)``; every unit and value uses the
    same ``samples`` draws, so differences between values come from the unit alone.

    Args:
        decoder: any :class:`~easrl.decoders.base.ActionSequenceDecoder` (``decode`` returns
            the lengths).
        values: the unit's values to score (typically across the policy's latent box).
        samples: prior draws per (unit, value).
        seed: the draws' seed.
    """
    if samples < 1 or not values:
        raise ValueError(f"length_by_unit needs samples >= 1 and values; got {samples}, {values}")
    dim = decoder.latent_dim
    base = torch.randn(samples, dim, generator=torch.Generator().manual_seed(seed))
    profile: dict[int, dict[float, float]] = {}
    for unit in range(dim):
        latents = base.repeat(len(values), 1)
        latents[:, unit] = torch.tensor([float(v) for v in values]).repeat_interleave(samples)
        means = decoded_lengths(decoder, latents).reshape(len(values), samples).mean(-1)
        profile[unit] = {float(v): float(m) for v, m in zip(values, means, strict=True)}
    return profile


def edge_fraction(latents: Tensor, low: float, high: float, edge: float = 0.8) -> Tensor:
    """Per unit, the fraction of ``latents`` farther than ``edge`` x the half-width from
    the centre of the box ``[low, high]`` (1 = always at the boundary)."""
    if not high > low or not 0.0 < edge < 1.0:
        raise ValueError(
            f"edge_fraction needs low < high and 0 < edge < 1; got {low}, {high}, {edge}"
        )
    centre, half = (high + low) / 2, (high - low) / 2
    far = (latents.reshape(-1, latents.shape[-1]) - centre).abs() > edge * half
    return far.float().mean(0)


def latent_usage(
    actor: torch.nn.Module,
    decoder: ActionSequenceDecoder,
    states: TensorDictBase,
    low: float,
    high: float,
    values: Sequence[float] | None = None,
    units: int = 6,
    samples: int = 1000,
) -> dict[str, Any]:
    """Where a SAC policy puts the length units, for ``paper/scripts/latent_probe.py``.

    Runs ``actor`` deterministically on ``states`` and returns (rounded, JSON-ready): the
    ``units`` latent units whose :func:`length_by_unit` sweep over ``values`` (default:
    ``low``, 0, ``high``) moves the length most, each with the policy's mean value and
    :func:`edge_fraction`; the edge fraction over all units; and the decoded length of the
    policy's latents against latents drawn from the prior (clamped to the box).
    """
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        latents = actor(states.clone())["action"]
    values = tuple(values) if values else (low, 0.0, high)
    profile = length_by_unit(decoder, values, samples=samples)
    spread = {u: max(v.values()) - min(v.values()) for u, v in profile.items()}
    ranked = sorted(spread, key=spread.get, reverse=True)[:units]
    at_edge = edge_fraction(latents, low, high)
    policy_length = decoded_lengths(decoder, latents)
    generator = torch.Generator().manual_seed(0)
    prior = torch.randn(samples, decoder.latent_dim, generator=generator).clamp(low, high)
    prior_length = decoded_lengths(decoder, prior)
    return {
        "states": int(latents.shape[0]),
        "box": [low, high],
        "units": [
            {
                "unit": u,
                "length_at": {str(v): round(m, 3) for v, m in profile[u].items()},
                "policy_mean": round(float(latents[:, u].mean()), 3),
                "policy_at_edge": round(float(at_edge[u]), 3),
            }
            for u in ranked
        ],
        "policy_at_edge_all_units": round(float(at_edge.mean()), 3),
        "policy_length_mean": round(float(policy_length.mean()), 3),
        "policy_length_le2": round(float((policy_length <= 2).float().mean()), 3),
        "prior_at_edge_all_units": round(float(edge_fraction(prior, low, high).mean()), 3),
        "prior_length_mean": round(float(prior_length.mean()), 3),
        "prior_length_le2": round(float((prior_length <= 2).float().mean()), 3),
    }
