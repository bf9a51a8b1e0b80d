"""Comparison decoders (same API and checkpoint format as FAVAE) and the demos->decoder pipeline.

Kinds:

* ``"vae"`` (:class:`VAEDecoder`): a plain VAE over the same macro actions: one ladder,
  ``beta = 1``, no capacity (``C = 0``). Same network family as FAVAE.
* ``"fixed_vae"`` (:class:`FixedVAEDecoder`): SPiRL-style skill space: a one-ladder VAE over
  *fixed* windows of ``window`` steps cut from the demos with no segmentation; it always
  returns ``window`` steps.
* ``"segment_library"`` (:class:`SegmentLibraryDecoder`): the memorised demo segments
  (no interpolation): ``z`` holds ``K`` scores, the argmax picks the stored segment. ``K``
  is capped by ``max_segments`` (farthest-point selection keeps the most diverse ones).

:func:`build_decoder_from_demos` runs segmentation -> macro dataset -> training for any
learned kind with plain arguments (no Hydra); it is what ``scripts/fit_decoder.py`` and the
training script call.

Examples:
    >>> import torch
    >>> from easrl.baseline_decoders import build_decoder_from_demos
    >>> eps = [torch.cat([torch.ones(6, 2) * 0.5, -torch.ones(6, 2) * 0.5]) for _ in range(4)]
    >>> dec, report = build_decoder_from_demos(
    ...     eps, "segment_library", segmentation={"epochs": 20}, progress=False)
    >>> dec.kind, dec.decode(torch.zeros(1, dec.latent_dim))[1].tolist()
    ('segment_library', [6])
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from typing import Any

import torch
from torch import Tensor

from easrl.decoder import ActionSequenceDecoder, register_decoder
from easrl.errors import DatasetError
from easrl.favae import FAVAEConfig, FAVAEDecoder, evaluate_decoder, train_favae
from easrl.macro import MacroActionDataset, build_macro_dataset
from easrl.segmentation import SegmentationConfig, check_episodes, segment_episodes

__all__ = [
    "VAEDecoder",
    "FixedVAEDecoder",
    "SegmentLibraryDecoder",
    "train_vae",
    "train_fixed_vae",
    "build_fixed_window_dataset",
    "build_segment_library",
    "build_decoder_from_demos",
    "DECODER_KINDS",
]

DECODER_KINDS = ("favae", "vae", "fixed_vae", "segment_library")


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
        >>> from easrl.macro import build_macro_dataset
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


def build_decoder_from_demos(
    episodes: Sequence[Tensor],
    kind: str = "favae",
    segmentation: SegmentationConfig | Mapping[str, Any] | None = None,
    model: FAVAEConfig | Mapping[str, Any] | None = None,
    max_length: int | None = None,
    window: int = 10,
    stride: int | None = None,
    max_segments: int | None = 64,
    val_fraction: float = 0.1,
    action_low: float | Sequence[float] | Tensor = -1.0,
    action_high: float | Sequence[float] | Tensor = 1.0,
    true_phases: Sequence[Tensor] | None = None,
    progress: bool = True,
    log_fn: Callable[[dict[str, float]], None] | None = None,
) -> tuple[ActionSequenceDecoder, dict[str, Any]]:
    """Demos -> (segmentation ->) macro dataset -> trained decoder of ``kind``.

    Args:
        episodes: ``[T_i, A]`` action sequences in env units.
        kind: ``"favae"``, ``"vae"``, ``"fixed_vae"`` or ``"segment_library"``.
        segmentation: :class:`SegmentationConfig` or its fields (not used by ``fixed_vae``).
        model: :class:`FAVAEConfig` or its fields (VAE kinds).
        max_length: ``L_max`` of the macro dataset (default: longest segment).
        window, stride: ``fixed_vae`` windows.
        max_segments: ``segment_library`` size cap (``None``: all segments).
        val_fraction: share of *demos* held out for the report's ``val`` scores.
        action_low, action_high: the env's action bounds.
        true_phases: optional ground-truth phase labels per episode; adds segmentation
            precision / recall (±3 steps) to the report.
        progress: tqdm bars.
        log_fn: training-loss callback (see :func:`~easrl.favae.train_favae`).

    Returns:
        ``(decoder, report)``; the report is plain-typed (JSON-able) and holds
        ``segmentation`` (cut counts, timing, scores), ``dataset`` (summary text),
        ``train`` / ``val`` scores and ``train_seconds``; ``history`` for VAE kinds.
    """
    from easrl.segmentation import cut_point_scores, switch_points

    if kind not in DECODER_KINDS:
        raise ValueError(f"unknown decoder kind {kind!r}; choose one of {DECODER_KINDS}")
    seg_cfg = (
        segmentation
        if isinstance(segmentation, SegmentationConfig)
        else SegmentationConfig.from_dict(dict(segmentation or {}))
    )
    fa_cfg = model if isinstance(model, FAVAEConfig) else FAVAEConfig.from_dict(dict(model or {}))
    episodes = check_episodes(episodes)
    report: dict[str, Any] = {"kind": kind}
    start = time.perf_counter()
    if kind == "fixed_vae":
        dataset = build_fixed_window_dataset(episodes, window, stride, action_low, action_high)
    else:
        seg = segment_episodes(episodes, seg_cfg, progress=progress)
        seg_report = seg.to_json()
        seg_report.pop("cut_points")
        seg_report["mean_cuts"] = sum(seg_report.pop("n_cuts")) / len(episodes)
        seg_report.pop("episode_lengths")
        if true_phases is not None:
            truth = [switch_points(p) for p in true_phases]
            seg_report["scores"] = cut_point_scores(seg.cut_points, truth, tolerance=3)
        report["segmentation"] = seg_report
        dataset = build_macro_dataset(episodes, seg.cut_points, max_length, action_low, action_high)
    report["dataset"] = dataset.summary()
    if progress:
        print(report["dataset"])
    train, val = dataset.split(val_fraction, seed=fa_cfg.seed)
    if kind == "segment_library":
        decoder: ActionSequenceDecoder = build_segment_library(train, max_segments, fa_cfg.seed)
        report["train"] = evaluate_decoder(decoder, train)
        report["val"] = evaluate_decoder(decoder, val) if len(val) else None
    else:
        trainer = {"favae": train_favae, "vae": train_vae, "fixed_vae": train_fixed_vae}[kind]
        decoder, fit = trainer(train, fa_cfg, progress, log_fn, val)
        report.update(fit)
    report["total_seconds"] = time.perf_counter() - start
    report["segmentation_config"] = asdict(seg_cfg)
    return decoder, report
