"""Reading a TensorDict memmap folder (a saved :class:`~easrl.demos.dataset.DemoDataset`)
without unpickling anything, every file's size checked against ``meta.json`` first.

``TensorDict.load_memmap`` would unpickle ``other.pickle`` and grow a truncated file back
with zeros; :func:`load_memmap_without_pickle` maps the files read-only after
:func:`check_memmap_files` has checked them, and refuses anything else in one line.
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase

from easrl.errors import DatasetError

MAX_MEMMAP_META_BYTES = 16 * 2**20
"""Largest ``meta.json`` of a TensorDict memmap folder that is read."""


def _read_memmap_meta(folder: Path) -> dict[str, Any]:
    meta_file = folder / "meta.json"
    try:
        info = meta_file.stat()
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_MEMMAP_META_BYTES:
            raise DatasetError(
                f"{meta_file}: not a regular file of at most {MAX_MEMMAP_META_BYTES} bytes; "
                "re-save the demos with DemoDataset.save or td.memmap"
            )
        meta = json.loads(meta_file.read_bytes())
    except (OSError, ValueError) as err:
        raise DatasetError(
            f"{meta_file}: unreadable TensorDict metadata ({type(err).__name__}); re-save the "
            "demos with DemoDataset.save or td.memmap"
        ) from err
    if not isinstance(meta, dict):
        raise DatasetError(f"{meta_file}: not a TensorDict's metadata; re-save the demos")
    return meta


def _memmap_dtype(entry: dict[str, Any], where: Path) -> torch.dtype:
    name = str(entry.get("dtype", ""))
    dtype = getattr(torch, name.removeprefix("torch."), None)
    if not name.startswith("torch.") or not isinstance(dtype, torch.dtype):
        raise DatasetError(f"{where}: unknown dtype {name!r} in meta.json; re-save the demos")
    return dtype


def check_memmap_files(folder: str | os.PathLike) -> list[tuple[str, Path, torch.dtype, list]]:
    """Check every tensor file of a TensorDict memmap folder against its ``meta.json``.

    Each ``<key>.memmap`` must be a regular file of exactly ``numel * itemsize`` bytes, so a
    truncated file is refused instead of being mapped (which zero-fills it and grows it on
    disk). Returns ``(key path, file, dtype, shape)`` of each tensor, nested keys joined
    with ``/``.

    Raises:
        DatasetError: a file is missing, not a regular file, or of another size than its
            metadata says; the message names the file, both sizes and the fix.

    Examples:
        >>> import tempfile, torch
        >>> from tensordict import TensorDict
        >>> folder = tempfile.mkdtemp() + "/td"
        >>> _ = TensorDict({"action": torch.zeros(4, 2)}, [4]).memmap(folder)
        >>> [(key, shape) for key, _, _, shape in check_memmap_files(folder)]
        [('action', [4, 2])]
    """
    folder = Path(folder)
    out: list[tuple[str, Path, torch.dtype, list]] = []

    def walk(sub: Path, prefix: str) -> None:
        for key, entry in _read_memmap_meta(sub).items():
            if not isinstance(entry, dict):
                continue  # the folder's own shape, device and type
            if "type" in entry:  # a nested TensorDict or a non-tensor entry: its own folder
                if (sub / key / "meta.json").is_file() and entry["type"] == "TensorDict":
                    walk(sub / key, f"{prefix}{key}/")
                continue
            file = sub / f"{key}.memmap"
            if entry.get("is_nested"):
                raise DatasetError(
                    f"{file}: a nested tensor, which demo folders do not hold; store padded "
                    "[T, ...] tensors (re-save with DemoDataset.save)"
                )
            dtype, shape = _memmap_dtype(entry, file), entry.get("shape")
            if not isinstance(shape, list) or not all(
                isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in shape
            ):
                raise DatasetError(f"{file}: bad shape {shape!r} in meta.json; re-save the demos")
            expected = math.prod(shape) * dtype.itemsize
            try:
                info = file.stat()
            except OSError as err:
                raise DatasetError(
                    f"{file}: missing ({err.strerror}); the demo folder is incomplete, "
                    "re-collect or re-save it (or delete it to have it rebuilt)"
                ) from err
            if not stat.S_ISREG(info.st_mode) or info.st_size != expected:
                what = f"{info.st_size} bytes" if stat.S_ISREG(info.st_mode) else "not a file"
                raise DatasetError(
                    f"{file}: {what}, but meta.json says {tuple(shape)} {dtype} = {expected} "
                    "bytes (truncated or damaged); re-collect or re-save the demos (or delete "
                    "the folder to have it rebuilt)"
                )
            out.append((prefix + key, file, dtype, shape))

    walk(folder, "")
    return out


def _plain_tensor_folder(folder: Path) -> bool:
    """Whether the memmap folder holds only tensors and nested TensorDicts."""
    meta = _read_memmap_meta(folder)
    if "tensordict._td.TensorDict" not in str(meta.get("_type", "")):
        return False
    for key, entry in meta.items():
        if isinstance(entry, dict) and "type" in entry:
            if entry["type"] != "TensorDict" or not _plain_tensor_folder(folder / key):
                return False
    return True


def _map_read_only(folder: Path, files: list[tuple[str, Path, torch.dtype, list]]) -> TensorDict:
    """The folder's tensors as private (copy-on-write) maps: writes never reach the disk."""

    def empty(sub: Path) -> TensorDict:
        meta = _read_memmap_meta(sub)
        device = "cpu" if meta.get("device") == "cpu" else None
        return TensorDict({}, batch_size=list(meta.get("shape") or []), device=device)

    td = empty(folder)
    for key, file, dtype, shape in files:
        *parents, leaf = key.split("/")
        node, sub = td, folder
        for name in parents:
            sub = sub / name
            if name not in node.keys():
                node.set(name, empty(sub))
            node = node.get(name)
        n = math.prod(shape)
        tensor = (
            torch.from_file(str(file), shared=False, size=n, dtype=dtype).view(shape)
            if n
            else torch.empty(shape, dtype=dtype)
        )
        node.set(leaf, tensor)
    return td


def load_memmap_without_pickle(folder: Path) -> TensorDictBase:
    """A TensorDict memmap folder, read without unpickling and without writing to it.

    Every tensor file's size is checked against ``meta.json`` first
    (:func:`check_memmap_files`); a folder of plain tensors is then mapped read-only
    (copy-on-write), others are read with ``TensorDict.load_memmap(allow_pickle=False)``.
    """
    pickled = sorted(folder.rglob("other.pickle"))
    if pickled:
        raise DatasetError(
            f"{folder}: holds pickled Python objects ({pickled[0].relative_to(folder)}), "
            "which easrl never loads (unpickling can run arbitrary code); re-save the demos "
            "with tensors only (DemoDataset.save, or td.memmap of a TensorDict without "
            "Python-object entries)"
        )
    files = check_memmap_files(folder)
    try:
        if _plain_tensor_folder(folder):
            return _map_read_only(folder, files)
        return TensorDict.load_memmap(folder, allow_pickle=False)
    except DatasetError:
        raise
    except Exception as err:  # any failure means a damaged or foreign folder
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise DatasetError(
            f"{folder}: cannot read the TensorDict ({first}); re-save it with "
            "DemoDataset.save or td.memmap"
        ) from err
