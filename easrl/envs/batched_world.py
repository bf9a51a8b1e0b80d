"""What the batched torch worlds (ContinuousWorld, RobotHand) share: the check of their
episode settings and the counter-based random numbers that make every world's episode
starts independent of the order of resets.

Examples:
    >>> check_world_settings("MyWorld", 8, 200, 0.0)
    torch.Size([8])
    >>> rng = CounterRNG(3, torch.device("cpu"))
    >>> u = rng.uniforms(rng.world_keys(0, torch.arange(4)), torch.zeros(4, dtype=torch.int64))
    >>> u.shape, bool(((u >= 0) & (u < 1)).all())
    (torch.Size([4, 3]), True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

__all__ = ["CounterRNG", "check_world_settings"]

_M32 = 0xFFFFFFFF


def check_world_settings(
    env_name: str, batch_size: int | Sequence[int], max_episode_steps: int, time_penalty: float
) -> torch.Size:
    """A batched world's ``batch_size`` as ``torch.Size([N])``, after checking it and the
    episode settings every batched world shares (ContinuousWorld, RobotHand).

    Examples:
        >>> check_world_settings("ContinuousWorldEnv", 4, 400, 0.0)
        torch.Size([4])
    """
    if isinstance(batch_size, int):
        batch_size = [batch_size]
    batch_size = torch.Size(batch_size)
    if len(batch_size) != 1 or batch_size[0] < 1:
        raise ValueError(f"{env_name} needs batch_size=[N] with N >= 1, got {list(batch_size)}")
    if int(max_episode_steps) < 1:
        raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
    if not math.isfinite(float(time_penalty)) or float(time_penalty) < 0:
        raise ValueError(
            f"time_penalty must be a finite number >= 0 (the cost of one step), got {time_penalty}"
        )
    return batch_size


class CounterRNG:
    """Counter-based uniforms: a pure function of (seed, world, episode, draw).

    A 32-bit multiply-xorshift hash on int64 tensors (values < 2**32, multipliers < 2**31,
    so no product overflows), with every constant a tensor: at reset time the cost is the
    number of torch calls.

    Examples:
        >>> rng = CounterRNG(2, torch.device("cpu"))
        >>> keys = rng.world_keys(7, torch.arange(3))
        >>> torch.equal(rng.uniforms(keys, torch.ones(3, dtype=torch.int64)),
        ...             rng.uniforms(keys, torch.ones(3, dtype=torch.int64)))
        True
    """

    _MULTIPLIERS = (0x7FEB352D, 0x5BD1E995)

    def __init__(self, n_draws: int, device: torch.device) -> None:
        def const(v: int) -> torch.Tensor:
            return torch.tensor(v, dtype=torch.int64, device=device)

        self.m32, self.s15, self.s16, self.s8 = const(_M32), const(15), const(16), const(8)
        self.c1, self.c2 = (const(c) for c in self._MULTIPLIERS)
        self.scale = torch.tensor(1.0 / (1 << 24), device=device)
        # one odd key per draw (Weyl sequence), hashed so that draws are unrelated
        self.draw_keys = self.hash(
            (torch.arange(1, n_draws + 1, device=device) * 0x9E3779B9) & _M32
        )

    def hash(self, x: torch.Tensor) -> torch.Tensor:
        x = x ^ (x >> self.s16)
        x = (x * self.c1) & self.m32
        x = x ^ (x >> self.s15)
        x = (x * self.c2) & self.m32
        return x ^ (x >> self.s16)

    def world_keys(self, seed: int, worlds: torch.Tensor) -> torch.Tensor:
        """Per-world keys for ``seed`` (computed once per seeding)."""
        seed_t = torch.tensor([seed & _M32, (seed >> 32) & _M32], device=worlds.device)
        s = self.hash(self.hash(seed_t[1:]) ^ seed_t[:1])
        return self.hash(s ^ (worlds & self.m32))

    def uniforms(self, keys: torch.Tensor, episode: torch.Tensor) -> torch.Tensor:
        """``[len(keys), n_draws]`` float32 uniforms in ``[0, 1)``."""
        h = self.hash(keys ^ (episode & self.m32))
        u = self.hash(h.unsqueeze(-1) ^ self.draw_keys)
        return (u >> self.s8).to(torch.float32) * self.scale
