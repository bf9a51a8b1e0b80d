"""Cut points: picking them from a segmentation's distance curves, filtering them, and
scoring them against ground-truth phase switches.

The rules of :func:`~easrl.demos.segmentation.segment_episodes` (explained in
:mod:`easrl.demos.segmentation`): :func:`pick_peaks` (the height rule), :func:`pick_onsets`
(the onset rule), the refinement of each cut to the step where the raw windows differ most,
the merge of several window lengths' cuts, the settle filter (:func:`drop_settling_cuts`)
and the command-change filter (:func:`drop_decay_cuts`). Then :func:`switch_points` reads
the true switches from an expert's phase labels and :func:`cut_point_scores` scores
predicted cuts against them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from scipy.signal import find_peaks
from torch import Tensor

from easrl.demos.episodes import check_episodes

__all__ = [
    "drop_decay_cuts",
    "pick_peaks",
    "pick_onsets",
    "drop_settling_cuts",
    "switch_points",
    "cut_point_scores",
]


def _refine(peaks: list[int], raw: Tensor, radius: int) -> list[int]:
    """Move each peak to the step within ``±radius`` where the raw (normalised) windows
    before / after differ most; drop duplicates and the ends."""
    T = raw.shape[0] - 1
    out: list[int] = []
    for p in peaks:
        lo, hi = max(1, p - radius), min(T - 1, p + radius)
        if lo > hi:
            continue
        t = lo + int(raw[lo : hi + 1].argmax()) if radius > 0 else p
        if 0 < t < T and t not in out:
            out.append(t)
    return sorted(out)


def pick_peaks(distance: Tensor, height: float, min_distance: int) -> list[int]:
    """Cut points of one distance curve: peaks ``>= height``, at least ``min_distance`` apart.

    Examples:
        >>> import torch
        >>> pick_peaks(torch.tensor([0., 1., 3., 1., 0., 0., 2., 0.]), 1.5, 2)
        [2, 6]
    """
    d = distance.detach().cpu().numpy().astype(np.float64)
    if d.size < 3 or not np.isfinite(d).all():
        return []
    peaks, _ = find_peaks(d, height=max(height, 1e-12), distance=max(int(min_distance), 1))
    return [int(p) for p in peaks if 0 < p < d.size]


def pick_onsets(
    distance: Tensor,
    height: float,
    min_distance: int,
    rise: float,
    window: int,
    first: int = 0,
    since_peak: bool = False,
) -> list[int]:
    """Cut points of one distance curve by the onset rule: peaks ``>= height``, at least
    ``min_distance`` apart, that gained ``>= rise`` of their height within the last
    ``window`` steps (``d[p] - min(d[s : p + 1]) >= rise * d[p]``, ``s = max(first,
    p - window)``; a peak with no step before it from ``first`` on is dropped).

    ``first`` is the first step whose distance is free of the edge padding (the segmentation
    window): a rise measured against the padding would turn a demo that starts mid-ramp into
    a switch at its first steps. ``since_peak``: ``s`` is also at least the step after the
    previous peak (of :func:`~scipy.signal.find_peaks`): a peak right after another one
    must rise from the dip between them, not from the quiet before the first.

    Examples:
        >>> import torch
        >>> sharp = [0., 0., 0., 2., 0., 0.]        # a jump: kept
        >>> slow = [0.5, 1., 1.5, 2., 1.5, 1.]      # a slow bend: dropped
        >>> pick_onsets(torch.tensor(sharp + slow), 0.5, 2, 0.8, 3)
        [3]
    """
    d = distance.detach().cpu().numpy().astype(np.float64)
    if d.size < 3 or not np.isfinite(d).all():
        return []
    peaks, _ = find_peaks(d, height=max(height, 1e-12), distance=max(int(min_distance), 1))
    window, first = max(int(window), 1), max(int(first), 0)
    out = []
    previous = None
    for p in peaks:
        start = max(first, p - window)
        if since_peak and previous is not None:
            start = max(start, min(previous + 1, p - 1))
        previous = p
        if 0 < p < d.size and start < p and d[p] - d[start : p + 1].min() >= rise * d[p]:
            out.append(int(p))
    return out


def _merge_scales(per_scale: list[list[list[int]]], merge_distance: int) -> list[list[int]]:
    """Union of the cut points of several window lengths (shortest window first): a cut
    within ``merge_distance`` steps of one already kept is dropped."""
    merged = []
    for cuts in zip(*per_scale):
        kept: list[int] = []
        for scale in cuts:
            kept += [t for t in scale if all(abs(t - u) > merge_distance for u in kept)]
        merged.append(sorted(kept))
    return merged


def drop_settling_cuts(
    cut_points: Sequence[Sequence[int]],
    episodes: Sequence[Tensor],
    radius: int,
    tolerance: float = 0.5,
    skip_binary: bool = False,
) -> list[list[int]]:
    """Drop the cuts where channels only come to rest, within ``radius`` steps of a cut of
    another kind (the filter ``SegmentationConfig.settle_radius`` applies).

    At cut ``t`` the actions ``a[t - 1]`` and ``a[t + 1]`` are compared per channel in raw
    units, ``tolerance`` times the channel's standard deviation over all episodes saying what
    counts as a change and as moving: the cut *settles* when every changing channel moves
    towards 0 (same sign and smaller, or to about 0) while some channel still moves. A
    proportional controller's channels reach their targets one after another; a settling cut
    near a switch is that switch's tail. Assumes 0 means rest in the moving channels;
    ``skip_binary`` leaves binary channels (a gripper's open / close command held at +-1:
    at least 90% of the values within 5% of the channel's largest magnitude) out of "some
    channel still moves".

    Examples:
        >>> import torch
        >>> a = torch.zeros(12, 2)
        >>> a[2:, 0] = 1.0; a[4:, 1] = 1.0; a[6:, 0] = 0.0  # x starts, y starts, x stops
        >>> drop_settling_cuts([[2, 4, 6]], [a], radius=2)
        [[2, 4]]
    """
    episodes = check_episodes(episodes)
    if len(cut_points) != len(episodes):
        raise ValueError(
            f"cut_points has {len(cut_points)} episodes but episodes has {len(episodes)}"
        )
    flat = torch.cat(episodes)
    tol = tolerance * flat.std(0, unbiased=False).clamp_min(1e-6)
    magnitude = flat.abs().max(0).values
    binary = (flat.abs() >= 0.95 * magnitude).float().mean(0) >= 0.9
    can_move = ~binary if skip_binary else torch.ones_like(binary)
    out = []
    for cuts, ep in zip(cut_points, episodes):
        last = ep.shape[0] - 1
        settles = []
        for t in cuts:
            before, after = ep[max(t - 1, 0)], ep[min(t + 1, last)]
            changed = (after - before).abs() > tol
            towards_rest = (after.abs() < before.abs() - tol) & (
                (after.sign() == before.sign()) | (after.abs() <= tol)
            )
            starts = changed & ~towards_rest
            moving = (after.abs() > tol) & can_move
            settles.append(not bool(starts.any()) and bool(moving.any()))
        out.append(
            [
                int(t)
                for t, settling in zip(cuts, settles)
                if not settling
                or not any(
                    abs(t - u) <= radius and not other for u, other in zip(cuts, settles) if u != t
                )
            ]
        )
    return out


def drop_decay_cuts(
    cut_points: Sequence[Sequence[int]],
    episodes: Sequence[Tensor],
    span: int = 2,
    tolerance: float = 0.5,
    jump: float = 0.5,
) -> list[list[int]]:
    """Keep only the cuts where some channel's command *changes*: between ``a[t - span]`` and
    ``a[t + span]`` it rises in magnitude, flips sign or moves by more than ``tolerance``
    times the channel's standard deviation other than by decaying. A channel *decays* when it
    goes towards 0 (same sign, smaller; or to about 0) without any single step larger than
    ``jump`` times its largest magnitude: a proportional controller's decay, whose kinks
    (a gain that varies from step to step) an autoencoder's distance peaks on, is dropped; a
    bang-bang stop (a command that falls to 0 in one step) is kept. The default's last filter
    (``SegmentationConfig.command_span``, 2), after the median of jittery channels.

    Examples:
        >>> import torch
        >>> x = torch.tensor([0.0, 0.0, 1.0, 1.0, 0.6, 0.5, 0.2, 0.18, 0.1, -1.0, -1.0, -0.5])
        >>> a = torch.stack([x, torch.zeros_like(x)], -1)
        >>> drop_decay_cuts([[2, 4, 6, 9]], [a], span=1)  # 4 and 6 are kinks of the decay
        [[2, 9]]
        >>> stop = torch.tensor([[0.0], [1.0], [1.0], [1.0], [0.0], [0.0]])  # bang-bang
        >>> drop_decay_cuts([[1, 4]], [stop], span=1)
        [[1, 4]]
    """
    episodes = check_episodes(episodes)
    if len(cut_points) != len(episodes):
        raise ValueError(
            f"cut_points has {len(cut_points)} episodes but episodes has {len(episodes)}"
        )
    if span < 1:
        raise ValueError(f"span must be >= 1 step, got {span}")
    flat = torch.cat(episodes)
    tol = tolerance * flat.std(0, unbiased=False).clamp_min(1e-6)
    largest_step = jump * flat.abs().max(0).values.clamp_min(1e-6)
    out = []
    for cuts, ep in zip(cut_points, episodes):
        last = ep.shape[0] - 1
        kept = []
        for t in cuts:
            lo, hi = max(t - span, 0), min(t + span, last)
            before, after = ep[lo], ep[hi]
            changed = (after - before).abs() > tol
            steps = ep[lo : hi + 1].diff(dim=0).abs()
            gradual = (steps <= largest_step).all(0) if steps.shape[0] else changed
            decays = (
                gradual
                & (after.abs() < before.abs())
                & ((after.sign() == before.sign()) | (after.abs() <= tol))
            )
            if bool((changed & ~decays).any()):
                kept.append(int(t))
        out.append(kept)
    return out


def switch_points(phases: Tensor) -> list[int]:
    """Steps where a ground-truth phase label changes (``phase[t] != phase[t-1]``).

    Examples:
        >>> import torch
        >>> switch_points(torch.tensor([0, 0, 1, 1, 1, 2]))
        [2, 5]
    """
    p = torch.as_tensor(phases).flatten()
    return (torch.nonzero(p[1:] != p[:-1]).flatten() + 1).tolist()


def cut_point_scores(
    pred: Sequence[Sequence[int]] | Sequence[int],
    true: Sequence[Sequence[int]] | Sequence[int],
    tolerance: int = 3,
) -> dict[str, float]:
    """Precision / recall / F1 of predicted cut points against true switch points.

    A prediction matches a true point within ``±tolerance`` steps (one-to-one, closest
    pairs first). Accepts one episode (lists of ints) or many (lists of lists).

    Examples:
        >>> s = cut_point_scores([[10, 30, 52]], [[11, 50]], tolerance=3)
        >>> round(s["precision"], 3), s["recall"]
        (0.667, 1.0)
    """
    if len(pred) != len(true):
        raise ValueError(f"pred has {len(pred)} episodes but true has {len(true)}")
    if (
        len(pred)
        and not isinstance(pred[0], (list, tuple))
        and not isinstance(true[0], (list, tuple))
    ):
        pred, true = [list(pred)], [list(true)]
    tp = n_pred = n_true = 0
    for p, t in zip(pred, true):
        n_pred += len(p)
        n_true += len(t)
        pairs = sorted(
            (abs(a - b), i, j)
            for i, a in enumerate(p)
            for j, b in enumerate(t)
            if abs(a - b) <= tolerance
        )
        used_p: set[int] = set()
        used_t: set[int] = set()
        for _, i, j in pairs:
            if i not in used_p and j not in used_t:
                used_p.add(i)
                used_t.add(j)
                tp += 1
    precision = tp / n_pred if n_pred else float(n_true == 0)
    recall = tp / n_true if n_true else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {
        "precision": precision,
        "recall": recall,
        "f1": f1,
        "true_positives": float(tp),
        "n_pred": float(n_pred),
        "n_true": float(n_true),
        "mean_pred_per_episode": n_pred / max(len(pred), 1),
        "mean_true_per_episode": n_true / max(len(true), 1),
    }
