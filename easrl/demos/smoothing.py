"""Smoothing of jittery action channels before segmentation (``segmentation.smooth_width``).

Examples:
    >>> import torch
    >>> ep = torch.stack([torch.tensor([1.0, 0.6, 0.9, 0.4, 0.6]), torch.zeros(5)], -1)
    >>> smooth_jittery_channels([ep], width=3)[0].shape
    torch.Size([5, 2])
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from easrl.demos.episodes import check_episodes


def smooth_jittery_channels(
    episodes: Sequence[Tensor], width: int, jitter: float = 0.04
) -> list[Tensor]:
    """A running median of ``width`` steps (edges repeated) on the *jittery* channels: those
    whose median absolute second difference ``|a[t+1] - 2 a[t] + a[t-1]|`` over all steps
    exceeds ``jitter`` times the channel's standard deviation (dataset-wide). A median keeps
    jumps where they are and flattens step-to-step lumps (a jittering gain, command noise);
    a bang-bang or saturated channel (second differences 0 almost everywhere) and a smooth
    ramp (tiny ones) are left as they are.

    Examples:
        >>> import torch
        >>> lumpy = torch.tensor([1.0, 1.0, 0.6, 0.9, 0.4, 0.6, 0.3, 0.35, 0.1, 0.2])
        >>> step = torch.tensor([0.0] * 5 + [1.0] * 5)
        >>> out = smooth_jittery_channels([torch.stack([lumpy, step], -1)], width=3)[0]
        >>> [round(x, 2) for x in out[:, 0].tolist()]  # lumps flattened
        [1.0, 1.0, 0.9, 0.6, 0.6, 0.4, 0.35, 0.3, 0.2, 0.2]
        >>> out[:, 1].tolist() == step.tolist()  # a clean step: untouched
        True
    """
    episodes = check_episodes(episodes)
    if width < 1 or width % 2 == 0:
        raise ValueError(f"width must be an odd number of steps >= 1, got {width}")
    if width == 1:
        return list(episodes)
    flat = torch.cat(episodes)
    std = flat.std(0, unbiased=False).clamp_min(1e-6)
    second = [(e[2:] - 2 * e[1:-1] + e[:-2]).abs() for e in episodes if e.shape[0] >= 3]
    if not second:
        return list(episodes)
    jittery = torch.cat(second).median(0).values > jitter * std
    if not bool(jittery.any()):
        return list(episodes)
    half = width // 2
    out = []
    for ep in episodes:
        padded = torch.cat([ep[:1].expand(half, -1), ep, ep[-1:].expand(half, -1)])
        median = padded.unfold(0, width, 1).median(-1).values
        out.append(torch.where(jittery, median, ep))
    return out
