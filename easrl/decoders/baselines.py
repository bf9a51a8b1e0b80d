"""Comparison decoders, with the same API and checkpoint format as FAVAE.

Kinds:

* ``"vae"`` (:class:`VAEDecoder`): a plain VAE over the same macro actions: one ladder,
  ``beta = 1``, no capacity (``C = 0``). Same network family as FAVAE.
* ``"fixed_vae"`` (:class:`FixedVAEDecoder`): SPiRL-style skill space: a one-ladder VAE over
  *fixed* windows of ``window`` steps cut from the demos with no segmentation; it always
  returns ``window`` steps.
* ``"segment_library"`` (:class:`SegmentLibraryDecoder`): the memorised demo segments
  (no interpolation): ``z`` holds ``K`` scores, the argmax picks the stored segment. ``K``
  is capped by ``max_segments`` (farthest-point selection keeps the most diverse ones).

They are built from demos by :func:`easrl.decoders.build.build_decoder_from_demos`.

Examples:
    >>> import torch
    >>> from easrl.decoders.build import build_decoder_from_demos
    >>> eps = [torch.cat([torch.ones(6, 2) * 0.5, -torch.ones(6, 2) * 0.5]) for _ in range(4)]
    >>> dec, report = build_decoder_from_demos(
    ...     eps, "segment_library", segmentation={"epochs": 20}, progress=False)
    >>> dec.kind, dec.decode(torch.zeros(1, dec.latent_dim))[1].tolist()
    ('segment_library', [6])
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import Any

import torch
from torch import Tensor

from easrl.decoders.base import ActionSequenceDecoder, register_decoder
from easrl.decoders.favae import FAVAEConfig, FAVAEDecoder, train_favae
from easrl.demos.macro import MacroActionDataset, build_macro_dataset
from easrl.demos.segmentation import check_episodes
from easrl.errors import DatasetError

__all__ = [
    "VAEDecoder",
    "FixedVAEDecoder",
    "SegmentLibraryDecoder",
    "train_vae",
    "train_fixed_vae",
    "build_fixed_window_dataset",
    "build_segment_library",
]


@register_decoder
class VAEDecoder(FAVAEDecoder):
    """A plain VAE decoder (kind ``"vae"``): FAVAE's network with one ladder, beta 1, C 0.

    Examples:
        >>> import torch
        >>> dec = VAEDecoder(action_dim=2, max_length=8, units=[7])
        >>> dec.decode(torch.zeros(2, 7))[0].shape
        torch.Size([2, 8, 2])
    """

    kind = "vae"


@register_decoder
class FixedVAEDecoder(FAVAEDecoder):
    """A fixed-length VAE decoder (kind ``"fixed_vae"``): always returns ``max_length`` steps.

    Examples:
        >>> import torch
        >>> dec = FixedVAEDecoder(action_dim=4, max_length=10, units=[8])
        >>> dec.decode(torch.zeros(3, 8))[1].tolist()
        [10, 10, 10]
    """

    kind = "fixed_vae"

    def lengths_of(self, out: Tensor) -> Tensor:
        return torch.full(out.shape[:-2], self.max_length, dtype=torch.long, device=out.device)


def _vae_cfg(cfg: FAVAEConfig | None, action_dim: int) -> FAVAEConfig:
    cfg = cfg or FAVAEConfig()
    d = asdict(cfg)
    units = cfg.units
    if units is None:
        units = [sum([4, 2, 1] if action_dim <= 2 else [12, 8, 4])]
    d.update(units=[sum(units)], beta=1.0, capacity=None)
    return FAVAEConfig(**d)


def train_vae(
    dataset: MacroActionDataset,
    cfg: FAVAEConfig | None = None,
    progress: bool = True,
    log_fn: Callable[[dict[str, float]], None] | None = None,
    val_dataset: MacroActionDataset | None = None,
) -> tuple[VAEDecoder, dict[str, Any]]:
    """Train the plain-VAE baseline (one ladder of ``sum(cfg.units)`` units, beta 1, C 0)."""
    return train_favae(
        dataset, _vae_cfg(cfg, dataset.action_dim), progress, log_fn, val_dataset, VAEDecoder
    )


def build_fixed_window_dataset(
    episodes: Sequence[Tensor],
    window: int = 10,
    stride: int | None = None,
    action_low: float | Sequence[float] | Tensor = -1.0,
    action_high: float | Sequence[float] | Tensor = 1.0,
) -> MacroActionDataset:
    """Fixed windows of ``window`` steps every ``stride`` steps (default ``window // 2``).

    The tail of an episode shorter than a window is dropped (episodes shorter than one window
    raise).

    Examples:
        >>> import torch
        >>> ds = build_fixed_window_dataset([torch.zeros(20, 2)], window=10, stride=5)
        >>> len(ds), ds.max_length
        (3, 10)
    """
    stride = max(1, window // 2) if stride is None else int(stride)
    episodes = check_episodes(episodes, min_length=window)
    pieces: list[Tensor] = []
    cuts: list[list[int]] = []
    for ep in episodes:
        starts = range(0, ep.shape[0] - window + 1, stride)
        pieces += [ep[s : s + window] for s in starts]
        cuts.append([])
    # each window becomes its own one-segment "episode"; statistics from the full demos
    flat = torch.cat(episodes)
    ds = build_macro_dataset(
        pieces,
        [[] for _ in pieces],
        max_length=window,
        action_low=action_low,
        action_high=action_high,
        mean=flat.mean(0),
        std=flat.std(0, unbiased=False),
        meta={"window": window, "stride": stride, "n_demos": len(episodes)},
    )
    # remember the source demo of every window (for splits by demo)
    ds.episode = torch.cat(
        [
            torch.full((len(range(0, ep.shape[0] - window + 1, stride)),), e, dtype=torch.long)
            for e, ep in enumerate(episodes)
        ]
    )
    return ds


def train_fixed_vae(
    dataset: MacroActionDataset,
    cfg: FAVAEConfig | None = None,
    progress: bool = True,
    log_fn: Callable[[dict[str, float]], None] | None = None,
    val_dataset: MacroActionDataset | None = None,
) -> tuple[FixedVAEDecoder, dict[str, Any]]:
    """Train the SPiRL-style fixed-window VAE (build ``dataset`` with
    :func:`build_fixed_window_dataset`)."""
    return train_favae(
        dataset, _vae_cfg(cfg, dataset.action_dim), progress, log_fn, val_dataset, FixedVAEDecoder
    )


@register_decoder
class SegmentLibraryDecoder(ActionSequenceDecoder):
    """A library of memorised demo segments (kind ``"segment_library"``).

    ``z [*B, K]`` are scores, one per stored segment; the decoder returns the segment with
    the highest score (ties: the lowest index). A continuous-action policy thus picks a
    segment by making its coordinate the largest.

    Args:
        segments: ``[K, L_max, A]`` env-unit actions (padding after each length ignored).
        lengths: ``[K]`` segment lengths.

    Examples:
        >>> import torch
        >>> segs = torch.zeros(3, 4, 2); segs[1] = 0.5
        >>> dec = SegmentLibraryDecoder(segs, [4, 2, 1])
        >>> a, n = dec.decode(torch.tensor([[0.0, 1.0, -1.0]]))
        >>> n.tolist(), a[0, 0].tolist()
        ([2], [0.5, 0.5])
    """

    kind = "segment_library"

    def __init__(
        self,
        segments: Tensor | list,
        lengths: Tensor | list[int],
        action_low: float | Sequence[float] = -1.0,
        action_high: float | Sequence[float] = 1.0,
    ) -> None:
        segments = torch.as_tensor(segments, dtype=torch.float32)
        if segments.ndim != 3 or segments.shape[0] < 1:
            raise DatasetError(
                f"segments must be [K >= 1, L_max, A], got shape {tuple(segments.shape)}"
            )
        K, L, A = segments.shape
        super().__init__(K, A, L, action_low, action_high)
        lengths = torch.as_tensor(lengths, dtype=torch.long).reshape(K)
        if bool((lengths < 1).any() | (lengths > L).any()):
            raise DatasetError(f"segment lengths must lie in [1, {L}], got {lengths.tolist()}")
        self.register_buffer("segments", self.clip_actions(segments))
        self.register_buffer("lengths", lengths)

    def decode(self, z: Tensor) -> tuple[Tensor, Tensor]:
        self.check_latent(z)
        idx = torch.nan_to_num(z, nan=-float("inf")).argmax(dim=-1)
        return self.segments[idx], self.lengths[idx]

    def best_match(self, target: Tensor, lengths: Tensor) -> tuple[Tensor, Tensor]:
        """For evaluation: the stored segment closest to each target ``[N, L, A]`` (squared
        error of the zero-padded sequences, so both actions and length count)."""
        L = min(target.shape[1], self.max_length)
        mask = (torch.arange(self.max_length)[None, :] < self.lengths[:, None]).float()
        s = (self.segments * mask[..., None])[:, :L]
        tmask = (torch.arange(L)[None, :] < lengths[:, None]).float()[..., None]
        t = target[:, :L] * tmask
        err = (t * t).sum((1, 2))[:, None] - 2 * torch.einsum("nla,kla->nk", t, s)
        err = err + (s * s).sum((1, 2))[None, :]
        idx = err.argmin(dim=1)
        return self.segments[idx], self.lengths[idx]

    def config(self) -> dict[str, Any]:
        return {
            "segments": self.segments.tolist(),
            "lengths": self.lengths.tolist(),
            "action_low": self.action_low.tolist(),
            "action_high": self.action_high.tolist(),
        }


def build_segment_library(
    dataset: MacroActionDataset, max_segments: int | None = 64, seed: int = 0
) -> SegmentLibraryDecoder:
    """A :class:`SegmentLibraryDecoder` of ``dataset``'s segments.

    With more than ``max_segments`` segments, keeps a diverse subset by farthest-point
    selection (padded env-unit actions + length, Euclidean), starting from a seeded random one.

    Examples:
        >>> import torch
        >>> from easrl.demos.macro import build_macro_dataset
        >>> ds = build_macro_dataset([torch.randn(40, 2).clamp(-1, 1)], [[10, 20, 30]])
        >>> build_segment_library(ds, max_segments=2).latent_dim
        2
    """
    if len(dataset) == 0:
        raise DatasetError("cannot build a segment library from an empty macro-action dataset")
    acts = dataset.env_actions()
    feats = torch.cat([acts.flatten(1), dataset.lengths[:, None].float() / dataset.max_length], 1)
    n = len(dataset)
    if max_segments is None or n <= max_segments:
        keep = torch.arange(n)
    else:
        first = int(torch.randint(n, (1,), generator=torch.Generator().manual_seed(seed)))
        chosen = [first]
        dist = (feats - feats[first]).norm(dim=1)
        for _ in range(max_segments - 1):
            nxt = int(dist.argmax())
            chosen.append(nxt)
            dist = torch.minimum(dist, (feats - feats[nxt]).norm(dim=1))
        keep = torch.tensor(chosen)
    return SegmentLibraryDecoder(
        acts[keep], dataset.lengths[keep], dataset.action_low.tolist(), dataset.action_high.tolist()
    )
