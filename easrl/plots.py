"""Figures like the paper's supplement: a segmentation plot and a latent traversal plot.

Uses matplotlib's non-interactive Agg backend (works headless); every function returns the
``Figure`` and, with ``path``, also saves it (PNG, small: modest DPI).

Examples:
    >>> import torch
    >>> from easrl.plots import plot_segmentation
    >>> a = torch.zeros(30, 2); a[15:, 0] = 1.0
    >>> fig = plot_segmentation(a, torch.rand(30), [15], true_switches=[15])
    >>> len(fig.axes)
    2
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from torch import Tensor  # noqa: E402

from easrl.decoders.base import ActionSequenceDecoder  # noqa: E402

__all__ = ["plot_segmentation", "plot_traversal", "plot_traversal_grid", "ladder_slices"]


def _save(fig: Figure, path: str | os.PathLike | None, dpi: int) -> None:
    if path is not None:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        fig.savefig(path, dpi=dpi, bbox_inches="tight")


def plot_segmentation(
    actions: Tensor,
    distance: Tensor,
    cut_points: Sequence[int],
    true_switches: Sequence[int] | None = None,
    channel_names: Sequence[str] | None = None,
    title: str | None = None,
    path: str | os.PathLike | None = None,
    dpi: int = 80,
) -> Figure:
    """One episode: the action channels over time (top), the distance curve (bottom), cut
    points as red dashed lines, true phase switches (if known) as grey bands.

    Args:
        actions: ``[T, A]`` actions.
        distance: ``[T]`` distance curve (:attr:`SegmentationResult.distances`).
        cut_points: found cut points.
        true_switches: ground-truth switch steps (e.g. from ``expert_phase``).
        channel_names: legend labels (default ``a0, a1, ...``).
        title: figure title.
        path: save the PNG there.
    """
    actions = torch.as_tensor(actions).detach().cpu()
    distance = torch.as_tensor(distance).detach().cpu()
    T, A = actions.shape
    names = list(channel_names) if channel_names is not None else [f"a{i}" for i in range(A)]
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(7, 3.6), sharex=True)
    for c in range(A):
        ax0.plot(range(T), actions[:, c].numpy(), lw=1.2, label=names[c])
    ax1.plot(range(T), distance.numpy(), color="k", lw=1.0)
    for ax in (ax0, ax1):
        for s in true_switches or []:
            ax.axvspan(s - 0.5, s + 0.5, color="0.75", lw=0)
        for c in cut_points:
            ax.axvline(c, color="tab:red", ls="--", lw=1.0)
    ax0.set_ylabel("action")
    ax0.legend(loc="upper right", fontsize=7, ncol=min(A, 4), frameon=False)
    ax1.set_ylabel("feature distance")
    ax1.set_xlabel("step (red dashed: cut points; grey: true phase switches)")
    if title:
        ax0.set_title(title, fontsize=9)
    fig.tight_layout()
    _save(fig, path, dpi)
    return fig


def ladder_slices(units: Sequence[int]) -> list[slice]:
    """The latent coordinates of each ladder in the concatenated ``z``.

    Examples:
        >>> ladder_slices([4, 2, 1])
        [slice(0, 4, None), slice(4, 6, None), slice(6, 7, None)]
    """
    out, start = [], 0
    for u in units:
        out.append(slice(start, start + u))
        start += u
    return out


@torch.no_grad()
def plot_traversal(
    decoder: ActionSequenceDecoder,
    ladder: int = 0,
    unit: int = 0,
    values: Sequence[float] | Tensor | None = None,
    base_z: Tensor | None = None,
    channel_names: Sequence[str] | None = None,
    path: str | os.PathLike | None = None,
    dpi: int = 80,
) -> Figure:
    """Latent traversal: decoded macro actions as one latent unit sweeps ``values``
    (default ``-2..2``, 9 steps) with the others fixed at ``base_z`` (default 0).

    One panel per action channel; curves coloured from blue (low value) to red (high), each
    drawn for its decoded length (a dot marks the end).

    Args:
        decoder: a decoder with ``units`` (FAVAE kinds) or any decoder (``ladder`` ignored,
            ``unit`` indexes ``z`` directly).
        ladder, unit: which latent to sweep.
    """
    units = getattr(decoder, "units", [decoder.latent_dim])
    if not 0 <= ladder < len(units) or not 0 <= unit < units[ladder]:
        raise ValueError(f"ladder {ladder} / unit {unit} out of range for units {list(units)}")
    index = ladder_slices(units)[ladder].start + unit
    values = torch.linspace(-2, 2, 9) if values is None else torch.as_tensor(values).float()
    z = torch.zeros(decoder.latent_dim) if base_z is None else torch.as_tensor(base_z).float()
    z = z.expand(len(values), -1).clone()
    z[:, index] = values
    actions, length = decoder.decode(z.to(decoder.action_low.device))
    actions, length = actions.cpu(), length.cpu()
    A = decoder.action_dim
    names = list(channel_names) if channel_names is not None else [f"a{i}" for i in range(A)]
    fig, axes = plt.subplots(1, A, figsize=(2.3 * A + 0.8, 2.4), squeeze=False)
    cmap = plt.get_cmap("coolwarm")
    for c in range(A):
        ax = axes[0, c]
        for i, v in enumerate(values.tolist()):
            n = int(length[i])
            col = cmap(i / max(len(values) - 1, 1))
            ax.plot(range(n), actions[i, :n, c].numpy(), color=col, lw=1.2, label=f"{v:+.1f}")
            ax.plot([n - 1], [float(actions[i, n - 1, c])], "o", color=col, ms=3)
        ax.set_title(names[c], fontsize=9)
        ax.set_xlabel("step", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0, -1].legend(fontsize=6, frameon=False, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle(f"{decoder.kind}: ladder {ladder + 1}, unit {unit} swept", fontsize=9)
    fig.tight_layout()
    _save(fig, path, dpi)
    return fig


@torch.no_grad()
def plot_traversal_grid(
    decoder: ActionSequenceDecoder,
    values: Sequence[float] | Tensor | None = None,
    base_z: Tensor | None = None,
    channel_names: Sequence[str] | None = None,
    path: str | os.PathLike | None = None,
    dpi: int = 70,
) -> Figure:
    """Every latent unit's traversal at once: one row per (ladder, unit), one column per
    action channel (as :func:`plot_traversal`), to see which unit changes what (an unused
    unit changes nothing; a length unit moves the end dots).

    Examples:
        >>> from easrl.decoders.favae import FAVAEDecoder
        >>> fig = plot_traversal_grid(FAVAEDecoder(2, 6, [2, 1]), values=[-1.0, 1.0])
        >>> len(fig.axes)
        6
    """
    units = list(getattr(decoder, "units", [decoder.latent_dim]))
    rows = [(lad, u) for lad, n in enumerate(units) for u in range(n)]
    values = torch.linspace(-2, 2, 5) if values is None else torch.as_tensor(values).float()
    A = decoder.action_dim
    names = list(channel_names) if channel_names is not None else [f"a{i}" for i in range(A)]
    fig, axes = plt.subplots(
        len(rows), A, figsize=(1.9 * A + 0.6, 0.95 * len(rows) + 0.5), squeeze=False, sharex=True
    )
    cmap = plt.get_cmap("coolwarm")
    base = torch.zeros(decoder.latent_dim) if base_z is None else torch.as_tensor(base_z).float()
    for r, (lad, u) in enumerate(rows):
        z = base.expand(len(values), -1).clone()
        z[:, ladder_slices(units)[lad].start + u] = values
        actions, length = decoder.decode(z.to(decoder.action_low.device))
        actions, length = actions.cpu(), length.cpu()
        for c in range(A):
            ax = axes[r, c]
            for i in range(len(values)):
                n, col = int(length[i]), cmap(i / max(len(values) - 1, 1))
                ax.plot(range(n), actions[i, :n, c].numpy(), color=col, lw=1.0)
                ax.plot([n - 1], [float(actions[i, n - 1, c])], "o", color=col, ms=2.5)
            lo, hi = float(decoder.action_low[c]), float(decoder.action_high[c])
            pad = 0.05 * (hi - lo)
            ax.set_ylim(lo - pad, hi + pad)  # the action range: a unit that changes nothing is flat
            ax.tick_params(labelsize=6)
            if r == 0:
                ax.set_title(names[c], fontsize=8)
            if c == 0:
                ax.set_ylabel(f"L{lad + 1} u{u}", fontsize=7)
    fig.suptitle(
        f"{decoder.kind} latent traversal ({float(values[0]):+.0f} blue .. "
        f"{float(values[-1]):+.0f} red; dot = decoded end)",
        fontsize=8,
    )
    fig.tight_layout()
    _save(fig, path, dpi)
    return fig
