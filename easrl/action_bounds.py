"""Action bounds given as a scalar or one value per action channel, checked against the
action size."""

from __future__ import annotations

import torch
from torch import Tensor

from easrl.errors import SpecMismatchError


def as_bound(value: float | Tensor | list[float], action_dim: int, name: str) -> Tensor:
    """``value`` as one float32 bound per action channel (a scalar is broadcast).

    Examples:
        >>> as_bound(1.0, 3, "action_high").tolist()
        [1.0, 1.0, 1.0]
    """
    bound = torch.as_tensor(value, dtype=torch.float32).flatten()
    if bound.numel() == 1:
        bound = bound.expand(action_dim).clone()
    if bound.numel() != action_dim:
        raise SpecMismatchError(
            f"{name} has {bound.numel()} entries but action_dim is {action_dim}; "
            "pass one bound per action channel or a single scalar"
        )
    return bound
