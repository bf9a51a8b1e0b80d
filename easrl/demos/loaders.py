"""Reading users' demonstration files: their action episodes, checked, for segmentation.

:func:`load_action_episodes` reads the action sequences of a demonstration file for the
segmentation stage. It accepts

* a folder written by :meth:`~easrl.demos.storage.DemoDataset.save`
  (``scripts/collect_demos.py``);
* a folder written by ``TensorDict.memmap`` / ``TensorDict.save`` (not ``torch.save(td)``,
  which ``weights_only=True`` refuses) holding ``"action"``
  ``[T_total, A]`` and ``"episode"`` ``[T_total]`` (or ``"action"`` ``[E, T, A]``: ``E``
  equal-length episodes);
* a ``.npz`` file with one ``(T_i, A)`` array per episode (``np.savez(f, *episodes)``;
  arrays are taken in the order ``arr_0, arr_1, ...`` / natural order of their names), or
  with the two arrays ``action`` ``(T_total, A)`` and ``episode`` ``(T_total,)``;
* a ``.pt`` file (untrusted input: loaded with ``weights_only=True``, so it may hold only
  tensors, lists, dicts, numbers and strings) holding one of: a dict
  ``{"action": Tensor[T_total, A], "episode": Tensor[T_total]}``; a dict
  ``{"episodes": [Tensor[T_i, A], ...]}``; a list/tuple of ``Tensor[T_i, A]``; a tensor
  ``[E, T, A]`` (``E`` equal-length episodes) or ``[T, A]`` (one episode).

Anything unusable raises :class:`~easrl.errors.DatasetError` naming the file, the
episode and the fix. Nothing is ever unpickled: ``.pt`` files load with
``weights_only=True``, ``.npz`` with ``allow_pickle=False``, and memmap folders with
``allow_pickle=False``, so a folder holding pickled Python objects (tensordict's
``other.pickle``, which unpickling would execute) is refused.

:func:`check_action_bounds` then measures the share of the demos' action entries that lie
outside the env's action bounds (demos in other units are refused).

Examples:
    >>> import tempfile, torch
    >>> from easrl.demos.loaders import load_action_episodes
    >>> path = tempfile.mkdtemp() + "/demos.pt"
    >>> torch.save([torch.zeros(5, 2), torch.ones(7, 2)], path)
    >>> [e.shape[0] for e in load_action_episodes(path, min_length=4)]
    [5, 7]
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from easrl.action_bounds import as_bound
from easrl.checkpoint import load_tensors
from easrl.demos.memmap import load_memmap_without_pickle
from easrl.demos.storage import _META, _TD, DemoDataset
from easrl.errors import CheckpointError, DatasetError

__all__ = ["check_action_bounds", "load_action_episodes"]


def _natural_key(name: str) -> list[Any]:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def _split_flat(action: Any, episode: Any, src: str) -> list[Any]:
    action = torch.as_tensor(np.asarray(action)) if not isinstance(action, torch.Tensor) else action
    if not isinstance(episode, torch.Tensor):
        episode = torch.as_tensor(np.asarray(episode))
    if action.ndim != 2:
        raise DatasetError(
            f"{src}: 'action' must be [T_total, A] (rank 2), got shape {tuple(action.shape)}; "
            "store all episodes' actions stacked along time with an 'episode' index"
        )
    if episode.ndim != 1 or episode.shape[0] != action.shape[0]:
        raise DatasetError(
            f"{src}: 'episode' must be [T_total] = [{action.shape[0]}] like 'action', got "
            f"shape {tuple(episode.shape)}; give one episode index per action row"
        )
    if episode.is_floating_point() or episode.dtype == torch.bool:
        raise DatasetError(f"{src}: 'episode' must hold integers, got {episode.dtype}")
    if episode.numel() == 0:
        return []
    _, counts = torch.unique_consecutive(episode, return_counts=True)
    if len(torch.unique(episode)) != len(counts):
        raise DatasetError(
            f"{src}: the rows of one episode are not contiguous in 'episode'; sort the "
            "transitions by episode"
        )
    return list(torch.split(action, counts.tolist()))


def _from_tensor_or_list(obj: Any, src: str) -> list[Any]:
    if isinstance(obj, torch.Tensor):
        if obj.ndim == 3:
            return list(obj.unbind(0))
        if obj.ndim == 2:
            return [obj]
        raise DatasetError(
            f"{src}: a tensor of demos must be [E, T, A] or [T, A], got shape {tuple(obj.shape)}"
        )
    if isinstance(obj, list | tuple):
        return list(obj)
    raise DatasetError(
        f"{src}: unsupported content {type(obj).__name__}; save a dict "
        "{'action': [T_total, A], 'episode': [T_total]} or a list of [T_i, A] tensors"
    )


def _read_pt(path: Path) -> list[Any]:
    try:
        obj = load_tensors(path)  # memory-mapped, sizes checked before any copy
    except CheckpointError as err:
        raise DatasetError(str(err)) from err
    except Exception as err:  # pickle errors come in many types
        raise DatasetError(
            f"{path}: cannot be loaded with torch.load(weights_only=True) ({err}); a .pt demo "
            "file may hold only tensors, lists and dicts: torch.save({'action': actions, "
            "'episode': episode_index}, path) or torch.save([ep0_actions, ...], path)"
        ) from err
    if isinstance(obj, dict):
        if "episodes" in obj:
            return _from_tensor_or_list(obj["episodes"], str(path))
        missing = [k for k in ("action", "episode") if k not in obj]
        if missing:
            raise DatasetError(
                f"{path}: missing key(s) {missing} (has {sorted(map(str, obj))}); a .pt dict "
                "needs 'action' [T_total, A] and 'episode' [T_total], or 'episodes' "
                "(a list of [T_i, A] tensors)"
            )
        return _split_flat(obj["action"], obj["episode"], str(path))
    return _from_tensor_or_list(obj, str(path))


def _read_npz(path: Path) -> list[Any]:
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = list(npz.files)
            if {"action", "episode"} <= set(names):
                return _split_flat(npz["action"], npz["episode"], str(path))
            return [npz[n] for n in sorted(names, key=_natural_key)]
    except DatasetError:
        raise
    except Exception as err:  # corrupt zip, pickled objects, ...
        raise DatasetError(
            f"{path}: not a readable .npz of plain arrays ({err}); write it with "
            "np.savez(path, *episodes), one (T, A) float array per episode"
        ) from err


def _read_folder(path: Path) -> list[Any]:
    if (path / _META).is_file() and (path / _TD).is_dir():
        return DemoDataset.load(path).action_episodes()
    if not (path / _META).is_file():
        raise DatasetError(
            f"{path}: a folder that is neither an easrl demo folder (meta.json + td/) nor a "
            "TensorDict memmap folder (meta.json); write it with DemoDataset.save or td.memmap"
        )
    td = load_memmap_without_pickle(path)
    if "action" not in td.keys():
        raise DatasetError(
            f"{path}: the TensorDict has no 'action' entry (keys: {list(td.keys())}); store "
            "the demos' actions under 'action'"
        )
    action = td.get("action").clone()
    if "episode" in td.keys():
        return _split_flat(action, td.get("episode").clone().reshape(-1), str(path))
    return _from_tensor_or_list(action, str(path))


def load_action_episodes(
    path: str | os.PathLike, min_length: int = 1, action_dim: int | None = None
) -> list[torch.Tensor]:
    """Read the per-episode action sequences of a demonstration file or folder.

    See the module docstring for the accepted formats.

    Args:
        path: a dataset folder, a TensorDict memmap folder, a ``.npz`` or a ``.pt`` file.
        min_length: the shortest acceptable episode (use the segmentation window).
        action_dim: if given, every episode must have this many action channels.

    Returns:
        ``[T_i, A]`` float32 tensors, one per episode.

    Raises:
        DatasetError: missing file or keys, wrong rank, mismatched action sizes,
            NaN/inf, no episodes, or an episode shorter than ``min_length``; the message
            names the file, the episode and the fix.

    Examples:
        >>> import tempfile, numpy as np
        >>> path = tempfile.mkdtemp() + "/demos.npz"
        >>> np.savez(path, np.zeros((6, 4)), np.ones((5, 4)))
        >>> [tuple(e.shape) for e in load_action_episodes(path, min_length=4)]
        [(6, 4), (5, 4)]
    """
    path = Path(path)
    if not path.exists():
        raise DatasetError(
            f"{path}: no such file or folder; pass a folder from scripts/collect_demos.py "
            "(DemoDataset.save), a .npz or a .pt demo file"
        )
    if path.is_dir():
        raw = _read_folder(path)
    elif path.suffix == ".npz":
        raw = _read_npz(path)
    elif path.suffix in (".pt", ".pth"):
        raw = _read_pt(path)
    else:
        raise DatasetError(
            f"{path}: unsupported file type {path.suffix!r}; use a demo folder, .npz or .pt"
        )
    if len(raw) == 0:
        raise DatasetError(f"{path}: holds no episodes; record some demonstrations first")
    episodes: list[torch.Tensor] = []
    width: int | None = action_dim
    for i, ep in enumerate(raw):
        if isinstance(ep, np.ndarray):
            if ep.dtype == object:
                raise DatasetError(f"{path}: episode {i} is an object array; store float arrays")
            ep = torch.from_numpy(np.ascontiguousarray(ep))
        if not isinstance(ep, torch.Tensor):
            raise DatasetError(
                f"{path}: episode {i} is a {type(ep).__name__}, not a tensor/array; store "
                "each episode as a [T, A] float tensor"
            )
        if ep.ndim != 2:
            raise DatasetError(
                f"{path}: episode {i} has shape {tuple(ep.shape)} (rank {ep.ndim}); each "
                "episode must be [T, A] (time, action channels): reshape it, e.g. "
                "a[:, None] for a 1-D action"
            )
        if ep.dtype == torch.bool or ep.is_complex():
            raise DatasetError(f"{path}: episode {i} has dtype {ep.dtype}; store real numbers")
        if width is None:
            width = ep.shape[1]
        if ep.shape[1] != width:
            what = "action_dim" if action_dim is not None else "episode 0"
            raise DatasetError(
                f"{path}: episode {i} has {ep.shape[1]} action channels but {what} has "
                f"{width}; all episodes must come from the same action space"
            )
        if ep.shape[0] == 0:
            raise DatasetError(f"{path}: episode {i} is empty; drop it or re-record it")
        if ep.shape[0] < min_length:
            raise DatasetError(
                f"{path}: episode {i} has {ep.shape[0]} steps, fewer than min_length="
                f"{min_length} (the segmentation window); drop the episode or use a smaller "
                "window"
            )
        ep = ep.to(torch.float32)
        if not bool(torch.isfinite(ep).all()):
            bad = (~torch.isfinite(ep)).any(-1).nonzero().flatten()[:5].tolist()
            raise DatasetError(
                f"{path}: episode {i} holds NaN/inf actions (at steps {bad}...); clean or "
                "drop the episode"
            )
        episodes.append(ep.clone())
    return episodes


def check_action_bounds(
    episodes: Sequence[torch.Tensor],
    low: float | Sequence[float] | torch.Tensor,
    high: float | Sequence[float] | torch.Tensor,
    source: str,
    refuse_above: float = 0.5,
) -> float:
    """Share of demo action entries outside ``[low, high]`` (the env's action bounds).

    Such entries are clipped when macro actions are built; a few (an expert that
    saturates) are harmless, many mean the demos are in other units. Warns with the
    share when any entry is outside; raises above ``refuse_above``.

    Raises:
        DatasetError: more than ``refuse_above`` of the entries are outside the bounds.

    Examples:
        >>> import torch
        >>> check_action_bounds([torch.zeros(5, 2), torch.ones(3, 2)], -1.0, 1.0, "demos")
        0.0
    """
    if not episodes:
        return 0.0
    width = episodes[0].shape[-1]
    actions = torch.cat(
        [torch.as_tensor(e, dtype=torch.float32).reshape(-1, width) for e in episodes]
    )
    lo, hi = as_bound(low, width, "action_low"), as_bound(high, width, "action_high")
    tol = 1e-6 * max(1.0, float((hi - lo).abs().max()))
    outside = (actions < lo - tol) | (actions > hi + tol)
    share = float(outside.float().mean())
    if share == 0.0:
        return 0.0
    bounds = (
        f"[{float(lo[0]):g}, {float(hi[0]):g}]"
        if bool((lo == lo[0]).all() and (hi == hi[0]).all())
        else f"[{lo.tolist()}, {hi.tolist()}]"
    )
    what = (
        f"{source}: {share:.1%} of the demo action entries lie outside the env's action "
        f"bounds {bounds} (extremes {float(actions.min()):.3g} .. {float(actions.max()):.3g})"
    )
    if share > refuse_above:
        raise DatasetError(
            f"{what}: the demos are in other units than the env's actions; rescale them to "
            "the env's action bounds (or record them with that env's action space)"
        )
    warnings.warn(
        f"{what}; they are clipped to the bounds before fitting. Rescale the demos if that "
        "is not intended",
        stacklevel=2,
    )
    return share
