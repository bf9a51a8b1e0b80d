"""Unsupervised segmentation of demonstrations into macro actions (the paper's Algorithm 1).

An autoencoder-based change-point method (after Lee et al. 2018):

1. every demo's action sequence is normalised per channel (dataset mean / std), padded with
   ``window`` copies of its first and last action (so that switches near the ends show), and
   cut into sliding windows of ``window`` steps (stride 1);
2. one small MLP autoencoder is trained on *all* windows of *all* demos; its code (``n_features``
   numbers) is the window's feature;
3. the distance curve ``d[t] = || f(a[t-w:t]) - f(a[t:t+w]) ||`` compares the window that ends
   at ``t`` with the one that starts at ``t``;
4. its peaks are the cut points: a new macro action starts at step ``t``. Each is then
   refined to the step within ``±refine_radius`` where the raw windows differ most (the
   learned features place a sharp switch only to within a step or two).

Peak rule (not specified by the paper; ours, all configurable in :class:`SegmentationConfig`):
a peak of ``d`` (``scipy.signal.find_peaks``) is a cut point when

* its height is at least ``peak_height`` times the episode's largest distance, **and** at least
  ``min_peak_height`` times the 95th percentile of the per-episode maxima over the dataset
  (so an episode with no real change gets no spurious cuts), and
* it is at least ``min_distance`` steps (default ``window + 1``) from any higher cut.

The height rule fails on smooth demos, where a proportional controller's velocity commands
*ramp* after each switch (:mod:`easrl.envs.hand_experts`): the distance stays raised along
the whole ramp, with bumps wherever the ramp bends, and their height says nothing of whether a
new macro action began. Two flags (off by default, see :class:`SegmentationConfig`) handle it:

* ``peak_rule="onset"``: a peak is a cut only where the distance *rose abruptly*: by at least
  ``onset_rise`` of its height within the last ``onset_window`` steps (default ``3 * window``)
  and to at least ``min_peak_height`` times the dataset's 95th-percentile episode maximum. A
  switch (a jump, or a ramp's start: a kink) lifts the distance from a quiet level within about
  a window; a ramp's bends and its tapering end lift it slowly, over many steps, and are not
  cut. So is a rise measured against the edge padding (the first ``window`` steps: a demo
  that starts mid-ramp does not begin with a switch).
  The per-episode ``peak_height`` is not used: one large switch (a gripper toggle) no longer
  hides the small ones in the same episode. Default gap between cuts: 2 steps.
* ``extra_windows``: more window lengths (multi-scale), one autoencoder each; the cuts of all
  scales are merged, a cut within ``merge_distance`` steps of one from a shorter window giving
  way to it. A window of 1 or 2 resolves phases of 2 steps (Fetch), a longer one sees ramps.

An opt-in filter for proportional controllers whose channels settle one after another,
``settle_radius``: a cut where channels only come to rest (each changing channel moves
towards 0 while another keeps moving) within ``settle_radius`` steps of another cut is dropped
(it assumes 0 is rest in the velocity-like channels).

Lumpy demos (issue 47: proportional control as recorded on a real robot: a command jumps to
saturation, then decays by uneven steps as the gain jitters; idle channels jitter): every
kink of such a decay lifts the distance abruptly, and the onset rule cut them all. Two more
steps, on by default: a running median (``smooth_width``) of the channels whose step-to-step
second differences are large (:func:`smooth_jittery_channels`; bang-bang, saturated and
smooth channels are left as they are), and the command-change filter (``command_span``,
:func:`~easrl.demos.cut_points.drop_decay_cuts`): a cut needs some channel's command to change
between ``command_span`` steps before and after it other than by decaying towards 0.

Speed: all windows live in one tensor and mini-batches are drawn by index; the gradients of
the tiny autoencoder and Adam's update are written out by hand on one flat parameter buffer
(the same update as ``torch.optim.Adam``, about 6 times cheaper per step than autograd), on
one torch thread (the caller's count is restored). The training stops when its loss
plateaus (``plateau_tol``): rounds of ``plateau_updates`` steps (or an epoch) until two in a
row gain less than 1%; ``max_updates`` (4,000) and ``epochs`` (500) cap it. With
``plateau_tol=0`` it runs the paper's schedule (500 epochs of batch 32, ``500 * n_windows /
32`` steps), the batch growing so the 500 epochs fit in ``max_updates`` steps.

The peak rules, the filters and the scoring of cut points live in :mod:`easrl.demos.cut_points`,
the check of the episodes in :mod:`easrl.demos.episodes`; both are re-exported here.

Examples:
    >>> import torch
    >>> from easrl.demos.segmentation import SegmentationConfig, segment_episodes
    >>> a = torch.zeros(60, 2); a[20:40, 0] = 1.0; a[40:, 1] = -1.0
    >>> res = segment_episodes([a], SegmentationConfig(), progress=False)
    >>> res.cut_points
    [[20, 40]]
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import torch
from torch import Tensor

from easrl.demos.cut_points import (
    _merge_scales,
    _refine,
    cut_point_scores,
    drop_decay_cuts,
    drop_settling_cuts,
    pick_onsets,
    pick_peaks,
    switch_points,
)
from easrl.demos.episodes import check_episodes
from easrl.demos.smoothing import smooth_jittery_channels
from easrl.demos.window_autoencoder import AdamTrainer, WindowAutoencoder

PEAK_RULES = ("height", "onset")
"""The cut-point rules of :class:`SegmentationConfig` (``peak_rule``)."""

__all__ = [
    "PEAK_RULES",
    "SegmentationConfig",
    "SegmentationResult",
    "WindowAutoencoder",
    "check_episodes",
    "segment_episodes",
    "pick_peaks",
    "pick_onsets",
    "drop_settling_cuts",
    "drop_decay_cuts",
    "smooth_jittery_channels",
    "switch_points",
    "cut_point_scores",
    "load_demos",
]


@dataclass
class SegmentationConfig:
    """Settings of :func:`segment_episodes`: the paper's supplement values, except windows of
    2 and 1 steps (the paper: 4) and the onset peak rule, which cut smooth proportional-control
    demos once per switch, the median of jittery channels and the command-change filter, which
    cut lumpy ones once per switch, and a training that stops on a plateau
    (docs/segmentation.md measures them). The paper's rule and schedule:
    ``SegmentationConfig(window=4, extra_windows=[], peak_rule="height", min_peak_height=0.1,
    settle_radius=0, smooth_width=1, command_span=0, lr=1e-3, batch_size=32,
    plateau_tol=0)``.

    Args:
        window: window length ``w`` in steps (paper: 4; default 2).
        n_features: autoencoder code size (paper: 4).
        hidden: width of the autoencoder's hidden layer.
        lr: Adam learning rate (paper: 1e-3; default 3e-3).
        epochs: passes over all windows, at most (paper: 500).
        batch_size: mini-batch size (paper: 32; default 256); with ``plateau_tol=0`` it may
            grow, see ``max_updates``.
        max_updates: cap on optimiser steps (``None``: none). With ``plateau_tol=0`` the
            batch grows instead so that all ``epochs`` fit (``None``: the paper's schedule).
        seed: torch seed of the autoencoder's init and batch order (paper: 190312).
        plateau_tol: stop the training when ``plateau_patience`` rounds in a row improve the
            best round's mean loss by less than this fraction (and 1e-5); a round is an
            epoch, or ``plateau_updates`` steps when an epoch is shorter. The cost follows the
            data (how soon the loss stops falling), not a fixed epoch count. 0: off (every
            epoch runs; the schedule before issue 47).
        plateau_updates: plateau stop: the shortest round, in optimiser steps.
        plateau_patience: plateau stop: rounds without improvement before it stops.
        peak_height: a cut's distance must be >= this fraction of its episode's max distance.
        min_peak_height: ... and >= this fraction of the dataset's 95th-percentile episode max.
        refine_radius: each cut moves to the step within ``±refine_radius`` where the raw
            (normalised) actions of the two adjacent windows differ most (0: off).
        min_distance: minimum gap in steps between two cuts of one episode (``None``:
            ``window + 1`` for the height rule: the autoencoder's features can make one sharp
            switch look like two nearby bumps within ``±window`` steps, and changes closer
            than a window cannot be told apart by windows anyway; 2 for the onset rule).
        peak_rule: ``"height"`` (the rule above) or ``"onset"`` (the default: cut only where
            the distance rose abruptly; robust to smooth ramps, see the module docstring).
        onset_rise: onset rule: the share of a peak's distance gained within the last
            ``onset_window`` steps (``d[p] - min(d[p - k : p + 1]) >= onset_rise * d[p]``).
        onset_window: onset rule: ``k`` above, in steps (``None``: 3 times the window).
        onset_since_peak: onset rule: the rise is measured over the steps since the previous
            peak only, so a bump on a distance that stays high after a switch (an axis of a
            proportional controller reaching its target) does not count by the quiet before
            that switch.
        extra_windows: more window lengths; each gets its own autoencoder and its cuts are
            merged with the main window's (default ``[1]``; ``[]``: one scale, as the paper).
        merge_distance: multi-scale: a cut within this many steps of a cut from a shorter
            window is dropped (the shorter window places switches more precisely).
        settle_radius: drop a cut where channels only come to rest (every changing channel
            moves towards 0, another keeps moving) within this many steps of another cut
            (0: off; assumes 0 means rest in the velocity-like channels).
        settle_skip_binary: settle filter: binary channels (at least 90% of a channel's
            values within 5% of its largest magnitude, e.g. a gripper's open / close command)
            never count as "still moving" (a held command is not motion).
        settle_tolerance: settle filter: a channel "changes" or "moves" when it differs by
            more than this many dataset standard deviations (per channel).
        smooth_width: a running median of this many steps (odd; 1: off; default 9) on the
            jittery channels before anything else (:func:`smooth_jittery_channels`): lumpy
            proportional decays (a jittering gain, command noise) become smooth ones; jumps
            stay where they are; bang-bang, saturated and smooth channels are untouched.
        smooth_jitter: a channel is jittery when its median absolute second difference
            exceeds this many of its standard deviations (lumpy robot demos: 0.07 to 0.4;
            smooth, bang-bang or Fetch demos: at most 0.021).
        command_span: keep a cut only where some channel's command changes between
            ``command_span`` steps before and after it other than by decaying towards 0
            (:func:`~easrl.demos.cut_points.drop_decay_cuts`; 0: off; default 2).

    Examples:
        >>> SegmentationConfig(window=6).window
        6
        >>> SegmentationConfig(peak_rule="onset").min_distance
        2
    """

    window: int = 2
    n_features: int = 4
    hidden: int = 32
    lr: float = 3e-3
    epochs: int = 500
    batch_size: int = 256
    max_updates: int | None = 4000
    seed: int = 190312
    plateau_tol: float = 0.01
    plateau_updates: int = 100
    plateau_patience: int = 2
    peak_height: float = 0.1
    min_peak_height: float = 0.05
    min_distance: int | None = None
    refine_radius: int = 1
    peak_rule: str = "onset"
    onset_rise: float = 0.6
    onset_window: int | None = None
    onset_since_peak: bool = True
    extra_windows: list[int] = field(default_factory=lambda: [1])
    merge_distance: int = 2
    settle_radius: int = 5
    settle_tolerance: float = 0.5
    settle_skip_binary: bool = True
    smooth_width: int = 9
    smooth_jitter: float = 0.04
    command_span: int = 2

    def __post_init__(self) -> None:
        if self.peak_rule not in PEAK_RULES:
            raise ValueError(
                f"SegmentationConfig.peak_rule must be one of {', '.join(PEAK_RULES)}, got "
                f"{self.peak_rule!r}"
            )
        if self.min_distance is None:
            self.min_distance = int(self.window) + 1 if self.peak_rule == "height" else 2
        names = ("window", "n_features", "hidden", "epochs", "batch_size", "min_distance")
        for name in (*names, "plateau_updates", "plateau_patience"):
            if int(getattr(self, name)) < 1:
                raise ValueError(
                    f"SegmentationConfig.{name} must be >= 1, got {getattr(self, name)}"
                )
        self.extra_windows = [int(w) for w in (self.extra_windows or [])]
        if any(w < 1 for w in self.extra_windows) or int(self.window) in self.extra_windows:
            raise ValueError(
                "SegmentationConfig.extra_windows must hold window lengths >= 1 other than "
                f"window={self.window}, got {self.extra_windows}"
            )
        if self.onset_window is not None and int(self.onset_window) < 1:
            raise ValueError(
                f"SegmentationConfig.onset_window must be >= 1 or None, got {self.onset_window}"
            )
        if not 0.0 < self.onset_rise <= 1.0:
            raise ValueError(
                f"SegmentationConfig.onset_rise must be in (0, 1], got {self.onset_rise}"
            )
        if int(self.smooth_width) < 1 or int(self.smooth_width) % 2 == 0:
            raise ValueError(
                f"SegmentationConfig.smooth_width must be an odd number >= 1, got "
                f"{self.smooth_width}"
            )
        if self.smooth_jitter < 0:
            raise ValueError(
                f"SegmentationConfig.smooth_jitter must be >= 0, got {self.smooth_jitter}"
            )
        for name in ("merge_distance", "settle_radius", "refine_radius", "command_span"):
            if int(getattr(self, name)) < 0:
                raise ValueError(
                    f"SegmentationConfig.{name} must be >= 0, got {getattr(self, name)}"
                )
        if not self.settle_tolerance > 0:
            raise ValueError(
                f"SegmentationConfig.settle_tolerance must be > 0, got {self.settle_tolerance}"
            )
        if not 0.0 <= self.plateau_tol < 1.0:
            raise ValueError(
                f"SegmentationConfig.plateau_tol must be in [0, 1), got {self.plateau_tol}"
            )
        if self.max_updates is not None and self.max_updates < 1:
            raise ValueError(
                f"SegmentationConfig.max_updates must be >= 1 or None, got {self.max_updates}"
            )
        if not 0.0 <= self.peak_height <= 1.0 or self.min_peak_height < 0.0:
            raise ValueError(
                "SegmentationConfig.peak_height must be in [0, 1] and min_peak_height >= 0, got "
                f"{self.peak_height}, {self.min_peak_height}"
            )

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> SegmentationConfig:
        """Build from a plain mapping (e.g. a Hydra config section); unknown keys are an error."""
        d = dict(d or {})
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(
                f"unknown segmentation settings {sorted(unknown)}; "
                f"known: {sorted(cls.__dataclass_fields__)}"
            )
        return cls(**d)


@dataclass
class SegmentationResult:
    """What :func:`segment_episodes` found.

    Attributes:
        cut_points: per episode, the sorted steps where a new macro action starts
            (never 0 or ``T``).
        distances: per episode, the distance curve ``[T]`` (``d[t]``: window ending at
            ``t`` vs window starting at ``t``, on the edge-padded sequence).
        losses: the autoencoder's mean reconstruction loss per round (an epoch, or
            ``plateau_updates`` steps when an epoch is shorter; per epoch with
            ``plateau_tol=0``).
        train_seconds: wall time of the autoencoder training.
        batch_size: the batch size actually used (see ``max_updates``).
        config: the settings used.
        scale_distances: multi-scale (``extra_windows``): every window length's distance
            curves, per episode (``distances`` is the main window's).

    Examples:
        >>> import torch
        >>> from easrl.demos.segmentation import SegmentationConfig, segment_episodes
        >>> a = torch.zeros(40, 2); a[20:, 0] = 1.0
        >>> cfg = SegmentationConfig(epochs=5, plateau_tol=0.0)  # the fixed schedule
        >>> res = segment_episodes([a], cfg, progress=False)
        >>> len(res.cut_points), res.distances[0].shape, len(res.losses)
        (1, torch.Size([40]), 5)
    """

    cut_points: list[list[int]]
    distances: list[Tensor]
    losses: list[float] = field(default_factory=list)
    train_seconds: float = 0.0
    batch_size: int = 256
    config: SegmentationConfig = field(default_factory=SegmentationConfig)
    scale_distances: dict[int, list[Tensor]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Plain-typed summary (cut points, settings, timings) for a JSON file."""
        return {
            "cut_points": [list(map(int, c)) for c in self.cut_points],
            "n_cuts": [len(c) for c in self.cut_points],
            "episode_lengths": [int(d.shape[0]) for d in self.distances],
            "final_loss": self.losses[-1] if self.losses else None,
            "train_seconds": self.train_seconds,
            "batch_size": self.batch_size,
            "config": asdict(self.config),
        }


def _windows(ep: Tensor, w: int) -> Tensor:
    """``[T, A]`` -> ``[T - w + 1, w * A]`` (stride 1)."""
    return ep.unfold(0, w, 1).transpose(1, 2).reshape(ep.shape[0] - w + 1, -1)


def _pad(ep: Tensor, w: int) -> Tensor:
    return torch.cat([ep[:1].expand(w, -1), ep, ep[-1:].expand(w, -1)])


def _fit_scale(
    scaled: list[Tensor], w: int, cfg: SegmentationConfig, progress: bool
) -> tuple[list[Tensor], list[Tensor], list[float], float, int]:
    """Train the window autoencoder of window ``w`` on the normalised episodes; return the
    feature-distance curves ``[T + 1]``, the raw window-difference curves, the losses, the
    training time and the batch size."""
    # edge padding: w copies of the first / last action, so switches near the ends show too
    normed = [_pad(ep, w) for ep in scaled]
    windows = [_windows(ep, w) for ep in normed]
    allw = torch.cat(windows)
    n = allw.shape[0]

    gen = torch.Generator().manual_seed(int(cfg.seed))
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(cfg.seed))
        model = WindowAutoencoder(allw.shape[1], cfg.n_features, cfg.hidden)
    trainer = AdamTrainer(model, float(cfg.lr))
    batch = int(cfg.batch_size)
    if cfg.max_updates is not None and not cfg.plateau_tol > 0:
        batch = max(batch, math.ceil(n * cfg.epochs / cfg.max_updates))
    batch = min(batch, n)
    n_batches = math.ceil(n / batch)
    max_updates = cfg.epochs * n_batches
    if cfg.max_updates is not None and cfg.plateau_tol > 0:
        max_updates = min(max_updates, int(cfg.max_updates))
    # one round: an epoch, or plateau_updates optimiser steps when an epoch is shorter
    per_round = n_batches if not cfg.plateau_tol > 0 else max(n_batches, cfg.plateau_updates)

    losses: list[float] = []
    start = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        desc = "segmentation AE" if w == int(cfg.window) else f"segmentation AE (window {w})"
        bar = tqdm(total=max_updates, desc=desc, leave=False)
    updates, best, stale = 0, math.inf, 0
    order = torch.randperm(n, generator=gen)
    cursor = 0
    while updates < max_updates:
        total, seen = 0.0, 0
        for _ in range(min(per_round, max_updates - updates)):
            if cursor >= n:
                order, cursor = torch.randperm(n, generator=gen), 0
            xb = allw[order[cursor : cursor + batch]]
            cursor += batch
            total += trainer.step(xb) * xb.shape[0]
            seen += xb.shape[0]
            updates += 1
        losses.append(total / seen)
        if bar is not None:
            bar.update(updates - bar.n)
            bar.set_postfix(loss=f"{losses[-1]:.4f}")
        if cfg.plateau_tol > 0:
            # stop on a plateau: plateau_patience rounds in a row without a relative
            # improvement of plateau_tol over the best round so far
            # (the windows have unit variance: a loss under 1e-5 has nothing left to learn)
            if losses[-1] < best * (1.0 - cfg.plateau_tol) - 1e-5:
                best, stale = losses[-1], 0
            else:
                stale += 1
                if stale >= cfg.plateau_patience:
                    break
    if bar is not None:
        bar.close()
    trainer.write_back()
    train_seconds = time.perf_counter() - start

    distances: list[Tensor] = []
    raw: list[Tensor] = []
    with torch.no_grad():
        feats = model.encode(allw).split([x.shape[0] for x in windows])
        for f, x in zip(feats, windows):
            # padded window k covers original steps k - w .. k - 1: the window ending at t is
            # k = t, the one starting at t is k = t + w; t in [0, T]
            distances.append((f[w:] - f[:-w]).norm(dim=-1))
            raw.append((x[w:] - x[:-w]).norm(dim=-1))
    return distances, raw, losses, train_seconds, batch


def _scale_cuts(
    distances: list[Tensor], raw: list[Tensor], w: int, cfg: SegmentationConfig
) -> list[list[int]]:
    """The refined cut points of one window length's distance curves (``cfg.peak_rule``)."""
    maxima = torch.stack([d.max() for d in distances])
    ref = float(torch.quantile(maxima, 0.95))
    onset_window = int(cfg.onset_window) if cfg.onset_window is not None else 3 * w
    cut_points = []
    for d, r in zip(distances, raw):
        if cfg.peak_rule == "onset":
            height = cfg.min_peak_height * ref
            peaks = pick_onsets(
                d, height, cfg.min_distance, cfg.onset_rise, onset_window, w, cfg.onset_since_peak
            )
        else:
            height = max(cfg.peak_height * float(d.max()), cfg.min_peak_height * ref)
            peaks = pick_peaks(d, height, cfg.min_distance)
        cut_points.append(_refine(peaks, r, cfg.refine_radius))
    return cut_points


def segment_episodes(
    episodes: Sequence[Tensor], cfg: SegmentationConfig | None = None, progress: bool = True
) -> SegmentationResult:
    """Segment demos into macro actions (train the window autoencoder, find the peaks).

    Args:
        episodes: ``[T_i, A]`` action sequences (any action size, all the same). Each needs
            at least ``window`` steps (the longest of ``window`` and ``extra_windows``).
        cfg: settings (default :class:`SegmentationConfig`).
        progress: show a tqdm bar over epochs.

    Returns:
        A :class:`SegmentationResult` (cut points and distance curves per episode).

    It runs on one torch thread (the windows' matrices are too small for more to help) and
    restores the caller's thread count afterwards.

    Raises:
        DatasetError: see :func:`check_episodes`.

    Examples:
        >>> import torch
        >>> ramp = 1 - 0.9 ** torch.arange(1.0, 41.0)  # a proportional ramp from step 20
        >>> a = torch.cat([torch.zeros(20), ramp, torch.full((20,), -1.0)]).unsqueeze(-1)
        >>> segment_episodes([a], SegmentationConfig(command_span=0), progress=False).cut_points
        [[20, 60]]
        >>> segment_episodes([a], progress=False).cut_points  # see below
        [[60]]

    The command-change filter (``command_span``, on by default) keeps a cut only where a
    command changes by half a standard deviation within ``±command_span`` steps: this slow
    ramp's start (0.27 in 3 steps, the channel's std 0.75) does not, and is dropped.
    """
    cfg = cfg or SegmentationConfig()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny matrices: more threads only add overhead
    try:
        return _segment(episodes, cfg, progress)
    finally:
        torch.set_num_threads(threads)


def _segment(
    episodes: Sequence[Tensor], cfg: SegmentationConfig, progress: bool
) -> SegmentationResult:
    """:func:`segment_episodes`' work, on one torch thread."""
    w = int(cfg.window)
    scales = sorted({w, *cfg.extra_windows})
    episodes = check_episodes(episodes, min_length=max(scales))
    if cfg.smooth_width > 1:
        episodes = smooth_jittery_channels(episodes, int(cfg.smooth_width), cfg.smooth_jitter)
    flat = torch.cat(episodes)
    mean, std = flat.mean(0), flat.std(0, unbiased=False).clamp_min(1e-6)
    scaled = [(ep - mean) / std for ep in episodes]

    curves: dict[int, list[Tensor]] = {}
    per_scale: list[list[list[int]]] = []
    train_seconds = 0.0
    losses: list[float] = []
    batch = int(cfg.batch_size)
    for scale in scales:
        distances, raw, scale_losses, seconds, scale_batch = _fit_scale(
            scaled, scale, cfg, progress
        )
        train_seconds += seconds
        if scale == w:
            losses, batch = scale_losses, scale_batch
        per_scale.append(_scale_cuts(distances, raw, scale, cfg))
        curves[scale] = [d[:-1].clone() for d in distances]  # t in [0, T - 1], one per step
    cut_points = per_scale[0] if len(scales) == 1 else _merge_scales(per_scale, cfg.merge_distance)
    if cfg.settle_radius > 0:
        cut_points = drop_settling_cuts(
            cut_points,
            episodes,
            int(cfg.settle_radius),
            float(cfg.settle_tolerance),
            cfg.settle_skip_binary,
        )
    if cfg.command_span > 0:
        cut_points = drop_decay_cuts(cut_points, episodes, int(cfg.command_span))
    return SegmentationResult(
        cut_points,
        curves[w],
        losses,
        train_seconds,
        batch,
        cfg,
        scale_distances=curves if len(scales) > 1 else {},
    )


def load_demos(
    path: str, min_length: int = 1
) -> tuple[list[Tensor], list[Tensor] | None, list[float] | float, list[float] | float]:
    """Read demos for segmentation: ``(episodes, phases or None, action_low, action_high)``.

    ``path`` is a demo folder written by :meth:`~easrl.demos.dataset.DemoDataset.save` (phases, the
    action bounds come from it) or a user's ``.npz`` / ``.pt`` file of ``(T, A)`` episodes
    (no phases; bounds default to ``-1, 1``). Loading and validation are
    :func:`easrl.demos.dataset.load_action_episodes`'s.
    """
    import os

    from easrl.demos.dataset import load_action_episodes

    episodes = load_action_episodes(path, min_length=min_length)
    phases, low, high = None, -1.0, 1.0
    if os.path.isdir(path):
        from easrl.demos.dataset import DemoDataset

        ds = DemoDataset.load(path)
        phases = ds.phase_episodes()
        meta = dict(getattr(ds, "meta", {}) or {})
        spec = meta.get("action_spec") or {}
        low = meta.get("action_low", spec.get("low", low))
        high = meta.get("action_high", spec.get("high", high))
    return episodes, phases, low, high
