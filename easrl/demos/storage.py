"""Demonstration datasets in memory and on disk: :class:`DemoDataset` and its folder format.

A :class:`DemoDataset` is a flat TensorDict ``[T_total]`` of transitions in TorchRL's
rollout layout (``"observation"``, ``"action"``, ``"expert_phase"``, ... at the root,
``("next", "reward")``, ``("next", "done")``, ... under ``"next"``) plus ``"episode"``
(int64, the episode index, episodes stored one after the other) and ``"step"`` (int64,
the time step inside the episode), and a ``meta`` dict (env, action spec, expert, seed,
success rate, ...).

On disk a dataset is a folder::

    <path>/meta.json   the metadata (format "easrl.demos/1")
    <path>/td/         the TensorDict, memory-mapped (TensorDict.memmap)

:meth:`DemoDataset.load` never unpickles: the ``td/`` folder is read with
:func:`~easrl.demos.memmap.load_memmap_without_pickle`, which refuses a folder holding
pickled Python objects (tensordict's ``other.pickle``).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase

import easrl
from easrl.checkpoint import explain_write_failure, remove_stale_temps, temp_path
from easrl.demos.memmap import load_memmap_without_pickle
from easrl.errors import DatasetError

__all__ = ["FORMAT", "DemoDataset"]

FORMAT = "easrl.demos/1"
"""The ``"format"`` entry of a dataset folder's ``meta.json``."""

_META = "meta.json"
_TD = "td"


class DemoDataset:
    """Demonstrations as one flat TensorDict ``[T_total]`` plus metadata.

    Args:
        td: transitions with at least ``"action"`` ``[T, A]`` and ``"episode"`` ``[T]``
            (int64, non-decreasing: episodes stored one after the other).
        meta: metadata (JSON-serialisable). ``created`` and ``easrl_version`` are added
            if missing.

    Examples:
        >>> import tempfile, torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict({"action": torch.randn(6, 2),
        ...                  "episode": torch.tensor([0, 0, 0, 1, 1, 1])}, [6])
        >>> ds = DemoDataset(td, {"env": "toy", "seed": 0})
        >>> path = ds.save(tempfile.mkdtemp() + "/toy")
        >>> back = DemoDataset.load(path)
        >>> [e.shape for e in back.action_episodes()], back.meta["n_episodes"]
        ([torch.Size([3, 2]), torch.Size([3, 2])], 2)
    """

    def __init__(self, td: TensorDictBase, meta: dict[str, Any] | None = None) -> None:
        _check_td(td, "<in memory>")
        self.td = td
        self.meta: dict[str, Any] = dict(meta or {})
        self.meta.setdefault("n_episodes", len(self.episode_lengths))
        self.meta.setdefault("created", _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
        self.meta.setdefault("easrl_version", easrl.__version__)

    # -- views
    @property
    def episode_lengths(self) -> list[int]:
        """Number of transitions of each episode."""
        _, counts = torch.unique_consecutive(self.td.get("episode"), return_counts=True)
        return counts.tolist()

    def __len__(self) -> int:
        return len(self.episode_lengths)

    def __repr__(self) -> str:
        return (
            f"DemoDataset(env={self.meta.get('env')!r}, n_episodes={len(self)}, "
            f"n_steps={self.td.shape[0]}, success_rate={self.meta.get('success_rate')})"
        )

    def episodes(self) -> list[TensorDictBase]:
        """Each episode's transitions as a TensorDict ``[T_i]``."""
        return list(self.td.split(self.episode_lengths, 0))

    def action_episodes(self) -> list[torch.Tensor]:
        """Each episode's actions, ``[T_i, A]`` float tensors."""
        return [a.clone() for a in torch.split(self.td.get("action"), self.episode_lengths)]

    def phase_episodes(self) -> list[torch.Tensor] | None:
        """Each episode's ground-truth ``"expert_phase"`` ``[T_i]`` (``None`` if absent)."""
        if "expert_phase" not in self.td.keys():
            return None
        phases = self.td.get("expert_phase").reshape(self.td.shape[0])
        return [p.clone() for p in torch.split(phases, self.episode_lengths)]

    # -- disk
    def save(self, path: str | os.PathLike, overwrite: bool = False) -> Path:
        """Write the dataset to folder ``path`` (``meta.json`` + memory-mapped ``td/``).

        The data are written to a temporary folder beside ``path`` and renamed into
        place, so an interrupted save never leaves a half-written dataset and never
        destroys an existing one; temporary folders left by a killed save are removed.

        Raises:
            DatasetError: ``path`` exists and ``overwrite`` is False, or the disk is full
                or the folder not writable.
        """
        path = self.check_writable(path, overwrite)
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temps(path)
        tmp = temp_path(path)
        try:
            tmp.mkdir()
            self.td.memmap(tmp / _TD)
            meta = {"format": FORMAT, **self.meta}
            with open(tmp / _META, "w") as fh:
                json.dump(meta, fh, indent=2, default=_json_default)
                fh.flush()
                os.fsync(fh.fileno())
            old = None
            if path.exists():
                old = temp_path(path)
                os.replace(path, old)
            os.replace(tmp, path)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        except (OSError, RuntimeError) as err:
            msg = explain_write_failure(path, err)
            if msg is None:
                raise
            raise DatasetError(msg) from err
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        return path

    @staticmethod
    def check_writable(path: str | os.PathLike, overwrite: bool = False) -> Path:
        """Raise :class:`DatasetError` if :meth:`save` would refuse ``path``; return it.

        Call it before a long collection to fail early.
        """
        path = Path(path)
        if path.exists() and not overwrite:
            raise DatasetError(
                f"{path}: already exists; choose another path or pass overwrite=True "
                "(scripts/collect_demos.py: overwrite=true)"
            )
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> DemoDataset:
        """Read a dataset folder written by :meth:`save` (memory-mapped, read lazily).

        Raises:
            DatasetError: missing folder / files, wrong format, or bad contents.
        """
        path = Path(path)
        if not path.is_dir():
            raise DatasetError(
                f"{path}: no such dataset folder; write one with scripts/collect_demos.py "
                "or DemoDataset.save"
            )
        meta_file = path / _META
        if not meta_file.is_file() or not (path / _TD).is_dir():
            raise DatasetError(
                f"{path}: not an easrl demo folder (needs meta.json and td/); "
                "write one with DemoDataset.save, or use load_action_episodes for other files"
            )
        try:
            meta = json.loads(meta_file.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise DatasetError(
                f"{meta_file}: unreadable metadata ({err}); re-save the dataset"
            ) from err
        if meta.get("format") != FORMAT:
            raise DatasetError(
                f"{meta_file}: format {meta.get('format')!r}, expected {FORMAT!r}; "
                "re-create the dataset with this easrl version"
            )
        td = load_memmap_without_pickle(path / _TD)
        _check_td(td, str(path))
        return cls(td, meta)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, torch.Tensor):
        return obj.tolist()
    if isinstance(obj, np.generic | np.ndarray):
        return obj.tolist()
    return str(obj)


def _check_td(td: TensorDictBase, where: str) -> None:
    for key in ("action", "episode"):
        if key not in td.keys():
            raise DatasetError(
                f"{where}: the TensorDict has no {key!r} entry (keys: {list(td.keys())}); "
                "a demo dataset needs 'action' [T, A] and 'episode' [T]"
            )
    if len(td.batch_size) != 1:
        raise DatasetError(
            f"{where}: expected a flat TensorDict [T_total], got batch size {td.batch_size}; "
            "reshape it with td.reshape(-1)"
        )
    ep = td.get("episode")
    if ep.ndim != 1 or ep.numel() == 0:
        raise DatasetError(f"{where}: 'episode' must be a non-empty [T] tensor, got {ep.shape}")
    if bool((ep[1:] < ep[:-1]).any()):
        raise DatasetError(
            f"{where}: 'episode' must be non-decreasing (episodes stored one after the "
            "other); sort the transitions by episode"
        )
