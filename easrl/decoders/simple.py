"""The non-learned decoders the baselines need.

:class:`RawChunkDecoder` (fixed-length chunks of raw actions), :class:`ActionRepeatDecoder`
(FiGAR-like action repetition) and :class:`ConstantChunkDecoder` (one fixed chunk, for tests
and benchmarks).

Examples:
    >>> import torch
    >>> from easrl.decoders.simple import RawChunkDecoder
    >>> dec = RawChunkDecoder(action_dim=2, chunk_length=3, action_low=-1.0, action_high=1.0)
    >>> actions, length = dec.decode(torch.zeros(5, dec.latent_dim))
    >>> actions.shape, length.tolist()
    (torch.Size([5, 3, 2]), [3, 3, 3, 3, 3])
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from easrl.decoders.base import ActionSequenceDecoder, register_decoder


@register_decoder
class RawChunkDecoder(ActionSequenceDecoder):
    """Fixed-length chunks of raw actions: ``z`` is the flattened chunk (no learning).

    The "fixed-length raw chunks" baseline: the policy outputs ``chunk_length * action_dim``
    numbers; they are reshaped to a chunk, clipped to the bounds, and always executed in
    full.

    Examples:
        >>> import torch
        >>> dec = RawChunkDecoder(action_dim=4, chunk_length=5)
        >>> dec.latent_dim
        20
        >>> actions, length = dec.decode(torch.full((2, 20), 3.0))
        >>> float(actions.max()), length.tolist()
        (1.0, [5, 5])
    """

    kind = "raw_chunk"

    def __init__(
        self,
        action_dim: int,
        chunk_length: int,
        action_low: float | list[float] = -1.0,
        action_high: float | list[float] = 1.0,
    ) -> None:
        super().__init__(
            action_dim * chunk_length, action_dim, chunk_length, action_low, action_high
        )

    def decode(self, z: Tensor) -> tuple[Tensor, Tensor]:
        self.check_latent(z)
        actions = self.clip_actions(z.reshape(*z.shape[:-1], self.max_length, self.action_dim))
        length = torch.full(z.shape[:-1], self.max_length, dtype=torch.long, device=z.device)
        return actions, length

    def config(self) -> dict[str, Any]:
        return {
            "action_dim": self.action_dim,
            "chunk_length": self.max_length,
            "action_low": self.action_low.tolist(),
            "action_high": self.action_high.tolist(),
        }


@register_decoder
class ActionRepeatDecoder(ActionSequenceDecoder):
    """FiGAR-like action repetition: one primitive action repeated a chosen number of times.

    ``z = (action [A], repeat_score [1])``; the action is clipped to the bounds and the
    repeat count is ``1 + round(sigmoid(repeat_score) * (max_repeat - 1))``.

    Examples:
        >>> import torch
        >>> dec = ActionRepeatDecoder(action_dim=2, max_repeat=8)
        >>> z = torch.tensor([[0.5, -0.5, -20.0], [0.5, -0.5, 20.0]])
        >>> actions, length = dec.decode(z)
        >>> length.tolist(), actions.shape
        ([1, 8], torch.Size([2, 8, 2]))
    """

    kind = "action_repeat"

    def __init__(
        self,
        action_dim: int,
        max_repeat: int,
        action_low: float | list[float] = -1.0,
        action_high: float | list[float] = 1.0,
    ) -> None:
        super().__init__(action_dim + 1, action_dim, max_repeat, action_low, action_high)

    def decode(self, z: Tensor) -> tuple[Tensor, Tensor]:
        self.check_latent(z)
        action = self.clip_actions(z[..., : self.action_dim])
        actions = action.unsqueeze(-2).expand(*action.shape[:-1], self.max_length, self.action_dim)
        frac = torch.sigmoid(z[..., self.action_dim])
        length = (1 + torch.round(frac * (self.max_length - 1))).long()
        return actions.contiguous(), length

    def config(self) -> dict[str, Any]:
        return {
            "action_dim": self.action_dim,
            "max_repeat": self.max_length,
            "action_low": self.action_low.tolist(),
            "action_high": self.action_high.tolist(),
        }


@register_decoder
class ConstantChunkDecoder(ActionSequenceDecoder):
    """Always returns the same chunk (and length), whatever ``z`` is.

    For tests and benchmarks: it makes :class:`~easrl.transform.LatentActionTransform`
    replay exactly what TorchRL's ``MultiAction`` would.

    Args:
        chunk: ``[L, A]`` actions in env units.
        length: how many of them to execute (default ``L``).
        latent_dim: size of the (ignored) latent.

    Examples:
        >>> import torch
        >>> dec = ConstantChunkDecoder(torch.zeros(10, 4), length=10, latent_dim=3)
        >>> dec.decode(torch.zeros(2, 3))[0].shape
        torch.Size([2, 10, 4])
    """

    kind = "constant_chunk"

    def __init__(
        self,
        chunk: Tensor | list[list[float]],
        length: int | None = None,
        latent_dim: int = 1,
        action_low: float | list[float] = -1.0,
        action_high: float | list[float] = 1.0,
    ) -> None:
        chunk = torch.as_tensor(chunk, dtype=torch.float32)
        if chunk.ndim != 2:
            raise ValueError(f"chunk must be [L, A], got shape {tuple(chunk.shape)}")
        super().__init__(latent_dim, chunk.shape[1], chunk.shape[0], action_low, action_high)
        length = chunk.shape[0] if length is None else int(length)
        if not 1 <= length <= chunk.shape[0]:
            raise ValueError(f"length must be in [1, {chunk.shape[0]}], got {length}")
        self.register_buffer("chunk", self.clip_actions(chunk))
        self.length = length

    def decode(self, z: Tensor) -> tuple[Tensor, Tensor]:
        self.check_latent(z)
        batch = z.shape[:-1]
        actions = self.chunk.to(z.device).expand(*batch, *self.chunk.shape)
        length = torch.full(batch, self.length, dtype=torch.long, device=z.device)
        return actions, length

    def config(self) -> dict[str, Any]:
        return {
            "chunk": self.chunk.tolist(),
            "length": self.length,
            "latent_dim": self.latent_dim,
            "action_low": self.action_low.tolist(),
            "action_high": self.action_high.tolist(),
        }


def build_simple_decoder(
    kind: str,
    action_dim: int,
    action_low: Any,
    action_high: Any,
    chunk_length: int = 4,
    max_repeat: int = 8,
) -> ActionSequenceDecoder:
    """The non-learned baselines' decoders.

    Examples:
        >>> build_simple_decoder("raw_chunk", 2, -1.0, 1.0, chunk_length=3).latent_dim
        6
    """
    if kind == "raw_chunk":
        return RawChunkDecoder(action_dim, chunk_length, action_low, action_high)
    if kind == "action_repeat":
        return ActionRepeatDecoder(action_dim, max_repeat, action_low, action_high)
    raise ValueError(f"{kind!r} is not a non-learned action space (raw_chunk, action_repeat)")
