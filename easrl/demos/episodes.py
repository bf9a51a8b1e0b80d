"""Checking action episodes: the ``[T_i, A]`` demo sequences every stage after the demos
takes (segmentation, macro-action datasets, decoder fitting).

:func:`check_episodes` refuses, with one :class:`~easrl.errors.DatasetError` naming the
episode and the fix, an empty list, a wrong rank, mismatched action sizes, NaN/inf values
and episodes shorter than a stage needs, and returns the episodes as float32 tensors.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from easrl.errors import DatasetError

__all__ = ["check_episodes"]


def check_episodes(
    episodes: Sequence[Tensor], min_length: int = 1, what: str = "episodes"
) -> list[Tensor]:
    """Validate a list of ``[T_i, A]`` action episodes; return them as float32 tensors.

    Raises:
        DatasetError: empty list, wrong rank, mismatched action sizes, NaN/inf values,
            or an episode shorter than ``min_length``.

    Examples:
        >>> import torch
        >>> len(check_episodes([torch.zeros(5, 2), torch.ones(7, 2)]))
        2
    """
    if episodes is None or len(episodes) == 0:
        raise DatasetError(
            f"no {what} given (an empty list); pass at least one [T, action_dim] action sequence"
        )
    out: list[Tensor] = []
    action_dim = None
    for i, ep in enumerate(episodes):
        ep = torch.as_tensor(ep, dtype=torch.float32)
        if ep.ndim != 2:
            raise DatasetError(
                f"{what}[{i}] has shape {tuple(ep.shape)}; each episode must be a 2-D "
                "[T, action_dim] array of actions"
            )
        if action_dim is None:
            action_dim = ep.shape[1]
        elif ep.shape[1] != action_dim:
            raise DatasetError(
                f"{what}[{i}] has action size {ep.shape[1]} but {what}[0] has {action_dim}; "
                "all episodes must come from the same action space"
            )
        if ep.shape[0] < min_length:
            raise DatasetError(
                f"{what}[{i}] has {ep.shape[0]} steps, fewer than the {min_length} needed "
                "(e.g. two segmentation windows); drop short episodes or use a smaller window"
            )
        if not bool(torch.isfinite(ep).all()):
            bad = int((~torch.isfinite(ep)).any(dim=1).nonzero()[0])
            raise DatasetError(
                f"{what}[{i}] holds NaN or inf values (first at step {bad}); clean or drop it"
            )
        out.append(ep)
    return out
