"""Seeded Gaussian action noise for the scripted experts (demo diversity).

Examples:
    >>> import torch
    >>> from easrl.envs.noise import SeededGaussianNoise
    >>> a = SeededGaussianNoise(0.1, seed=0)(torch.zeros(3, 2))
    >>> b = SeededGaussianNoise(0.1, seed=0)(torch.zeros(3, 2))
    >>> bool(torch.equal(a, b)), a.shape
    (True, torch.Size([3, 2]))
"""

from __future__ import annotations

import torch


class _SeededGenerator:
    """A private CPU generator, created lazily and seeded with ``seed`` (system entropy for
    ``None``): an expert's draws are reproducible and leave torch's global RNG alone."""

    def __init__(self, seed: int | None = None) -> None:
        self.seed = seed
        self._generator: torch.Generator | None = None

    @property
    def generator(self) -> torch.Generator:
        if self._generator is None:
            self._generator = torch.Generator(device="cpu")
            if self.seed is None:
                self._generator.seed()
            else:
                self._generator.manual_seed(int(self.seed))
        return self._generator


class SeededUniformFactor(_SeededGenerator):
    """Factors ``1 + spread * U(-1, 1)`` shaped like a tensor, from a private generator
    (an expert's gain that changes by up to ``±spread`` from step to step).

    Examples:
        >>> import torch
        >>> f = SeededUniformFactor(0.5, seed=0)(torch.zeros(1000))
        >>> bool((f >= 0.5).all() and (f <= 1.5).all()), f.shape
        (True, torch.Size([1000]))
    """

    def __init__(self, spread: float, seed: int | None = None) -> None:
        super().__init__(seed)
        self.spread = float(spread)

    def __call__(self, like: torch.Tensor) -> torch.Tensor:
        u = torch.rand(like.shape, generator=self.generator, dtype=torch.float32)
        return (1.0 + self.spread * (2.0 * u - 1.0)).to(device=like.device, dtype=like.dtype)


class SeededGaussianNoise(_SeededGenerator):
    """``scale * N(0, 1)`` samples shaped like a tensor, from a private CPU generator.

    The generator is created lazily and seeded with ``seed`` (or from system entropy when
    ``seed`` is None), so an expert's noise is reproducible and independent of torch's
    global RNG.

    Examples:
        >>> import torch
        >>> noise = SeededGaussianNoise(0.5, seed=1)
        >>> noise(torch.zeros(4)).dtype
        torch.float32
    """

    def __init__(self, scale: float, seed: int | None = None) -> None:
        super().__init__(seed)
        self.scale = float(scale)

    def __call__(self, like: torch.Tensor) -> torch.Tensor:
        eps = torch.randn(like.shape, generator=self.generator, dtype=torch.float32)
        return eps.to(device=like.device, dtype=like.dtype) * self.scale
