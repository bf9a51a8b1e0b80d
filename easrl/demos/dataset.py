"""Demonstration datasets: collect them from a scripted expert, save, load, validate.

A :class:`DemoDataset` is a flat TensorDict ``[T_total]`` of transitions in TorchRL's
rollout layout (``"observation"``, ``"action"``, ``"expert_phase"``, ... at the root,
``("next", "reward")``, ``("next", "done")``, ... under ``"next"``) plus ``"episode"``
(int64, the episode index, episodes stored one after the other) and ``"step"`` (int64,
the time step inside the episode), and a ``meta`` dict (env, action spec, expert, seed,
success rate, ...).

On disk a dataset is a folder::

    <path>/meta.json   the metadata (format "easrl.demos/1")
    <path>/td/         the TensorDict, memory-mapped (TensorDict.memmap)

:func:`load_action_episodes` reads the action sequences of a demonstration file for the
segmentation stage. It accepts

* a folder written by :meth:`DemoDataset.save` (``scripts/collect_demos.py``);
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

Examples:
    >>> import tempfile, torch
    >>> from easrl.demos.dataset import load_action_episodes
    >>> path = tempfile.mkdtemp() + "/demos.pt"
    >>> torch.save([torch.zeros(5, 2), torch.ones(7, 2)], path)
    >>> [e.shape[0] for e in load_action_episodes(path, min_length=4)]
    [5, 7]
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import re
import shutil
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase, GymLikeEnv, TransformedEnv
from torchrl.envs.batched_envs import BatchedEnvBase

import easrl
from easrl.action_bounds import as_bound
from easrl.checkpoint import explain_write_failure, load_tensors, remove_stale_temps, temp_path
from easrl.demos.memmap import load_memmap_without_pickle
from easrl.errors import CheckpointError, DatasetError

FORMAT = "easrl.demos/1"
"""The ``"format"`` entry of a dataset folder's ``meta.json``."""

_META = "meta.json"
_TD = "td"


# ----------------------------------------------------------------------------- collection
def _env_name(env: EnvBase) -> str:
    """Best-effort name of an env (gymnasium id, or class + variant)."""
    while isinstance(env, TransformedEnv):
        env = env.base_env
    if isinstance(env, BatchedEnvBase):
        fns = env.create_env_fn
        fn = fns[0] if isinstance(fns, Sequence) else fns
        args = getattr(fn, "args", ())
        if args and isinstance(args[0], str):  # make_fetch_env's partial(_make_single, id, ...)
            return args[0]
        return type(env).__name__
    if isinstance(env, GymLikeEnv):
        spec = getattr(getattr(env, "_env", None), "spec", None)
        if spec is not None:
            return str(spec.id)
    variant = getattr(env, "variant", None)
    return type(env).__name__ + (f"-{variant}" if variant else "")


def _action_spec_meta(env: EnvBase) -> dict[str, Any]:
    spec = getattr(env, "action_spec_unbatched", None)
    if spec is None:  # pragma: no cover - older torchrl
        spec = env.action_spec
        for _ in env.batch_size:
            spec = spec[0]
    meta: dict[str, Any] = {"shape": list(spec.shape), "dtype": str(spec.dtype).split(".")[-1]}
    space = getattr(spec, "space", None)
    low = getattr(space, "low", None)
    high = getattr(space, "high", None)
    meta["low"] = None if low is None else low.reshape(-1).tolist()
    meta["high"] = None if high is None else high.reshape(-1).tolist()
    return meta


def _default_success(env_name: str) -> Callable[[TensorDictBase], torch.Tensor]:
    def success(last: TensorDictBase) -> torch.Tensor:
        nxt = last.get("next")
        if "is_success" in nxt.keys():
            return nxt.get("is_success").reshape(last.batch_size).bool()
        if "Fetch" in env_name and "achieved_goal" in nxt.keys():
            from easrl.envs.fetch import fetch_is_success

            return fetch_is_success(nxt.get("achieved_goal"), nxt.get("desired_goal"))
        term = nxt.get("terminated").reshape(last.batch_size)
        trunc = nxt.get("truncated", torch.zeros_like(term)).reshape(last.batch_size)
        return term & ~trunc

    return success


def collect_demos(
    env: EnvBase,
    expert: Callable[[TensorDictBase], TensorDictBase],
    n_episodes: int,
    seed: int | None,
    progress: bool = True,
    env_name: str | None = None,
    expert_name: str | None = None,
    max_steps: int = 100_000,
    success_fn: Callable[[TensorDictBase], torch.Tensor] | None = None,
) -> DemoDataset:
    """Run ``expert`` in ``env`` for ``n_episodes`` whole episodes and record them.

    A batched env (``batch_size [N]``, e.g. ContinuousWorld or a ``SerialEnv``) runs N
    episodes at once; a world that finishes starts the next episode (partial reset).
    Exactly the first ``n_episodes`` episodes *started* are kept (in start order), so
    short episodes are not favoured; worlds with nothing left to do idle, unrecorded.

    Args:
        env: a TorchRL env with no batch dims or one (``[N]``).
        expert: a TensorDict-in/out policy writing ``"action"`` (and ideally
            ``"expert_phase"``).
        n_episodes: how many episodes to record.
        seed: seeds the env (``env.set_seed``) and torch; ``None`` leaves them.
        progress: show a tqdm bar (in a log that is not a terminal, at most one update
            every 30 s).
        env_name: recorded in the metadata (default: read from the env).
        expert_name: recorded in the metadata (default: the expert's class name).
        max_steps: safety limit on env steps (an episode that never ends is an error).
        success_fn: ``f(last_step_td) -> bool [B]`` scoring each episode's last
            transition. Default: ``("next", "is_success")`` if present; for Fetch, the
            final achieved goal within 5 cm of the goal; otherwise terminated and not
            truncated.

    Examples:
        >>> from easrl.envs.fetch import make_fetch_env
        >>> from easrl.envs.fetch_experts import make_fetch_expert
        >>> env = make_fetch_env("FetchReach-v4", max_episode_steps=10)
        >>> demos = collect_demos(env, make_fetch_expert("FetchReach-v4"), 2, seed=0,
        ...                       progress=False)
        >>> demos.td.batch_size, demos.meta["success_rate"]
        (torch.Size([20]), 1.0)
    """
    if int(n_episodes) < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    if len(env.batch_size) > 1:
        raise ValueError(
            f"collect_demos supports envs with at most one batch dim, got {env.batch_size}; "
            "flatten the batch (e.g. one SerialEnv of all workers)"
        )
    n_episodes = int(n_episodes)
    env_name = env_name or _env_name(env)
    if seed is not None:
        torch.manual_seed(int(seed))
        env.set_seed(int(seed))
    batched = len(env.batch_size) == 1
    n_worlds = env.batch_size[0] if batched else 1

    bar = None
    if progress:
        from tqdm.auto import tqdm

        interactive = sys.stderr.isatty()
        bar = tqdm(
            total=n_episodes,
            desc=f"demos {env_name}",
            unit="ep",
            mininterval=0.1 if interactive else 30.0,
        )

    current = torch.arange(n_worlds)  # episode id each world is running
    next_id = n_worlds
    finished = torch.zeros(n_episodes + n_worlds, dtype=torch.bool)
    steps: list[TensorDictBase] = []
    ep_ids: list[torch.Tensor] = []
    td = env.reset()
    t = 0
    with torch.no_grad():
        while not bool(finished[:n_episodes].all()):
            if t >= max_steps:
                raise RuntimeError(
                    f"collect_demos: {t} steps ran without finishing {n_episodes} episodes "
                    f"of {env_name}; episodes must end (set max_episode_steps) or raise "
                    "max_steps"
                )
            td = expert(td)
            td_step, td = env.step_and_maybe_reset(td)
            steps.append(td_step.clone() if batched else td_step.clone().unsqueeze(0))
            ep_ids.append(current.clone())
            done = td_step.get(("next", "done")).reshape(n_worlds)
            if done.any():
                for w in done.nonzero().flatten().tolist():
                    ep = int(current[w])
                    if ep < len(finished):
                        finished[ep] = True
                        if bar is not None and ep < n_episodes:
                            bar.update(1)
                    current[w] = next_id
                    next_id += 1
            t += 1
    if bar is not None:
        bar.close()

    stacked = torch.stack(steps, 0)  # [T, N]
    ids = torch.stack(ep_ids, 0)  # [T, N]
    n_t = ids.shape[0]
    flat = stacked.reshape(-1)
    ids_flat = ids.reshape(-1)
    time_flat = torch.arange(n_t).repeat_interleave(n_worlds)
    keep = ids_flat < n_episodes
    order = torch.argsort(ids_flat[keep] * (n_t + 1) + time_flat[keep])
    idx = keep.nonzero().flatten()[order]
    data = flat[idx]
    episode = ids_flat[idx]
    start = torch.zeros(n_episodes, dtype=torch.int64)
    counts = torch.bincount(episode, minlength=n_episodes)
    start[1:] = counts.cumsum(0)[:-1]
    data.set("episode", episode)
    data.set("step", torch.arange(len(idx)) - start[episode])

    last = data[start + counts - 1]
    score = (success_fn or _default_success(env_name))(last)
    meta = {
        "env": env_name,
        "action_spec": _action_spec_meta(env),
        "expert": expert_name or type(expert).__name__,
        "expert_phase_names": list(getattr(expert, "phase_names", []) or []),
        "expert_noise": getattr(expert, "noise", None),
        "seed": seed,
        "n_episodes": n_episodes,
        "n_steps": int(len(idx)),
        "episode_length_mean": float(counts.float().mean()),
        "success_rate": float(score.float().mean()),
        "episode_success": score.bool().tolist(),
    }
    return DemoDataset(data, meta)


# ----------------------------------------------------------------------------- dataset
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


# ----------------------------------------------------------------------------- loaders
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
