"""The macro-action dataset: demo segments padded to ``L_max`` with on/off channels.

Each segment (the steps between two cut points) becomes one sequence ``[L_max, A + 2]``:

* channels ``0..A-1``: the actions, normalised per channel with the dataset's mean / std,
  for the segment's steps, 0 afterwards (padding);
* channel ``A`` (``action_on``): 1 while the macro action runs (``t < length``), else 0;
* channel ``A + 1`` (``action_off``): 1 after it ended (``t >= length``), else 0.

A segment longer than ``L_max`` is split into ``ceil(length / L_max)`` nearly equal parts (never
dropped). ``L_max`` defaults to the longest segment.

Examples:
    >>> import torch
    >>> from easrl.demos.macro import build_macro_dataset
    >>> eps = [torch.tensor([[1.0], [1.0], [-1.0], [-1.0], [-1.0]])]
    >>> ds = build_macro_dataset(eps, [[2]])
    >>> ds.lengths.tolist(), ds.max_length, ds.sequences.shape
    ([2, 3], 3, torch.Size([2, 3, 3]))
    >>> ds.sequences[0, :, 1:].tolist()  # action_on, action_off of the first segment
    [[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor

from easrl.action_bounds import as_bound
from easrl.checkpoint import atomic_save, safe_load
from easrl.demos.segmentation import check_episodes
from easrl.errors import DatasetError

MACRO_FORMAT = "easrl.macro/1"

__all__ = ["MacroActionDataset", "build_macro_dataset", "split_segment", "MACRO_FORMAT"]


def split_segment(length: int, max_length: int) -> list[int]:
    """Lengths of the nearly equal parts a segment of ``length`` steps is split into.

    Examples:
        >>> split_segment(10, 4)
        [4, 3, 3]
    """
    n = max(1, math.ceil(length / max_length))
    base, extra = divmod(length, n)
    return [base + 1] * extra + [base] * (n - extra)


@dataclass
class MacroActionDataset:
    """Padded macro actions with on/off channels, plus the normalisation and action bounds.

    Attributes:
        sequences: ``[N, L_max, A + 2]`` float32 (normalised actions, action_on, action_off).
        lengths: ``[N]`` int64 in ``[1, L_max]``.
        mean, std: ``[A]`` per-channel normalisation (env units = ``x * std + mean``).
        action_low, action_high: ``[A]`` the env's action bounds.
        episode, start: ``[N]`` int64: where each segment came from.
        meta: plain-typed extra info (source path, segmentation settings...).

    Examples:
        >>> import torch
        >>> ds = build_macro_dataset([torch.zeros(6, 2)], [[3]], max_length=4)
        >>> len(ds), ds.action_dim, ds.actions(0).shape
        (2, 2, torch.Size([3, 2]))
    """

    sequences: Tensor
    lengths: Tensor
    mean: Tensor
    std: Tensor
    action_low: Tensor
    action_high: Tensor
    episode: Tensor
    start: Tensor
    meta: dict[str, Any]

    def __len__(self) -> int:
        return int(self.sequences.shape[0])

    @property
    def action_dim(self) -> int:
        return int(self.sequences.shape[-1]) - 2

    @property
    def max_length(self) -> int:
        return int(self.sequences.shape[1])

    def actions(self, i: int) -> Tensor:
        """Segment ``i`` in env units, ``[length_i, A]``."""
        n = int(self.lengths[i])
        return self.sequences[i, :n, : self.action_dim] * self.std + self.mean

    def env_actions(self) -> Tensor:
        """All segments in env units ``[N, L_max, A]`` (padding steps set to 0)."""
        x = self.sequences[..., : self.action_dim] * self.std + self.mean
        return x * self.sequences[..., self.action_dim : self.action_dim + 1]

    def subset(self, index: Tensor) -> MacroActionDataset:
        """A dataset of the segments at ``index`` (same normalisation and bounds)."""
        return MacroActionDataset(
            self.sequences[index],
            self.lengths[index],
            self.mean,
            self.std,
            self.action_low,
            self.action_high,
            self.episode[index],
            self.start[index],
            dict(self.meta),
        )

    def split(
        self, val_fraction: float = 0.1, seed: int = 0
    ) -> tuple[MacroActionDataset, MacroActionDataset]:
        """Split by *episode* (held-out segments come from held-out demos).

        Returns ``(train, val)``; ``val`` is empty if ``val_fraction`` is 0 or there is one
        episode only.
        """
        episodes = torch.unique(self.episode)
        n_val = int(round(val_fraction * len(episodes)))
        n_val = min(n_val, len(episodes) - 1)
        perm = episodes[
            torch.randperm(len(episodes), generator=torch.Generator().manual_seed(seed))
        ]
        val_eps = perm[:n_val]
        is_val = torch.isin(self.episode, val_eps)
        return self.subset(~is_val), self.subset(is_val)

    def summary(self) -> str:
        """Number of segments, a text length histogram and per-channel ranges (env units)."""
        lines = [
            f"macro-action dataset: {len(self)} segments from "
            f"{len(torch.unique(self.episode))} episodes, action_dim={self.action_dim}, "
            f"L_max={self.max_length}, mean length {self.lengths.float().mean():.1f}"
        ]
        n_bins = min(10, self.max_length)
        edges = torch.linspace(1, self.max_length + 1, n_bins + 1)
        counts = torch.histc(self.lengths.float(), bins=n_bins, min=1, max=self.max_length + 1)
        top = max(float(counts.max()), 1.0)
        lines.append("length histogram:")
        for k in range(n_bins):
            lo, hi = int(math.ceil(edges[k])), int(math.ceil(edges[k + 1])) - 1
            bar = "#" * int(round(40 * float(counts[k]) / top))
            lines.append(f"  {lo:4d}-{hi:<4d} {int(counts[k]):6d} {bar}")
        acts = torch.cat([self.actions(i) for i in range(len(self))]) if len(self) else None
        lines.append("per-channel ranges (env units): min / max / mean / std")
        for c in range(self.action_dim):
            if acts is None:
                break
            ch = acts[:, c]
            lines.append(
                f"  ch{c}: {float(ch.min()):+.3f} / {float(ch.max()):+.3f} / "
                f"{float(self.mean[c]):+.3f} / {float(self.std[c]):.3f}"
            )
        return "\n".join(lines)

    # -- disk -------------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        return {
            "format": MACRO_FORMAT,
            "sequences": self.sequences,
            "lengths": self.lengths,
            "mean": self.mean,
            "std": self.std,
            "action_low": self.action_low,
            "action_high": self.action_high,
            "episode": self.episode,
            "start": self.start,
            "meta": dict(self.meta),
        }

    def save(self, path: str | os.PathLike) -> None:
        """Write to one ``.pt`` file (atomically; loads with ``weights_only=True``)."""
        atomic_save(self.state(), path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> MacroActionDataset:
        """Read a file written by :meth:`save`.

        Raises:
            CheckpointError: missing / corrupt / wrong-format file.
            DatasetError: entries missing or of inconsistent shapes.
        """
        d = safe_load(path, expected_format="easrl.macro")
        keys = (
            "sequences",
            "lengths",
            "mean",
            "std",
            "action_low",
            "action_high",
            "episode",
            "start",
        )
        missing = [k for k in keys if k not in d]
        if missing:
            raise DatasetError(
                f"macro-action file {str(path)!r} lacks {missing}; rebuild it (scripts/segment.py)"
            )
        ds = cls(*(d[k] for k in keys), meta=dict(d.get("meta", {})))
        a = ds.action_dim
        if (
            ds.sequences.ndim != 3
            or ds.lengths.shape != ds.sequences.shape[:1]
            or ds.mean.shape != (a,)
        ):
            raise DatasetError(
                f"macro-action file {str(path)!r} has inconsistent shapes; rebuild it"
            )
        return ds


def build_macro_dataset(
    episodes: Sequence[Tensor],
    cut_points: Sequence[Sequence[int]],
    max_length: int | None = None,
    action_low: float | Sequence[float] | Tensor = -1.0,
    action_high: float | Sequence[float] | Tensor = 1.0,
    mean: Tensor | None = None,
    std: Tensor | None = None,
    meta: dict[str, Any] | None = None,
) -> MacroActionDataset:
    """Cut episodes at their cut points and pad the segments into a :class:`MacroActionDataset`.

    Args:
        episodes: ``[T_i, A]`` action sequences (env units).
        cut_points: per episode, steps where a new segment starts (``0 < t < T_i``).
        max_length: ``L_max``; default the longest segment. Longer segments are split.
        action_low, action_high: the env's action bounds (scalar or per channel).
        mean, std: normalisation (default: the per-channel statistics of all steps).
        meta: extra plain-typed info stored with the dataset.

    Raises:
        DatasetError: bad episodes (see :func:`~easrl.demos.segmentation.check_episodes`), a cut
            list per episode missing, or a cut point outside ``(0, T_i)``.
    """
    episodes = check_episodes(episodes)
    if len(cut_points) != len(episodes):
        raise DatasetError(
            f"got {len(cut_points)} cut-point lists for {len(episodes)} episodes; pass one list "
            "(possibly empty) per episode"
        )
    A = episodes[0].shape[1]
    low = as_bound(action_low, A, "action_low")
    high = as_bound(action_high, A, "action_high")
    flat = torch.cat(episodes)
    if mean is None:
        mean = flat.mean(0)
    if std is None:
        std = flat.std(0, unbiased=False)
    mean = torch.as_tensor(mean, dtype=torch.float32).reshape(A)
    std = torch.as_tensor(std, dtype=torch.float32).reshape(A).clamp_min(1e-3)

    pieces: list[tuple[int, int, int]] = []  # (episode, start, length)
    for e, (ep, cuts) in enumerate(zip(episodes, cut_points)):
        T = ep.shape[0]
        cuts = sorted(int(c) for c in cuts)
        if any(not 0 < c < T for c in cuts):
            raise DatasetError(f"episode {e} ({T} steps) has cut points outside (0, {T}): {cuts}")
        bounds = [0, *dict.fromkeys(cuts), T]
        for s, t in zip(bounds[:-1], bounds[1:]):
            pieces.append((e, s, t - s))
    longest = max(n for _, _, n in pieces)
    L = longest if max_length is None else int(max_length)
    if L < 1:
        raise DatasetError(f"max_length must be >= 1, got {max_length}")
    split: list[tuple[int, int, int]] = []
    for e, s, n in pieces:
        off = 0
        for part in split_segment(n, L):
            split.append((e, s + off, part))
            off += part

    N = len(split)
    seq = torch.zeros(N, L, A + 2)
    lengths = torch.tensor([n for _, _, n in split], dtype=torch.long)
    steps = torch.arange(L)
    on = (steps[None, :] < lengths[:, None]).float()
    seq[..., A] = on
    seq[..., A + 1] = 1.0 - on
    for i, (e, s, n) in enumerate(split):
        seq[i, :n, :A] = (episodes[e][s : s + n] - mean) / std
    episode = torch.tensor([e for e, _, _ in split], dtype=torch.long)
    start = torch.tensor([s for _, s, _ in split], dtype=torch.long)
    info = {"n_episodes": len(episodes), "longest_segment": longest, "n_split": N - len(pieces)}
    info.update(meta or {})
    return MacroActionDataset(seq, lengths, mean, std, low, high, episode, start, info)
