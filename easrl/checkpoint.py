"""Atomic, safe checkpoint files.

Writes go to a temporary file in the same folder, are flushed to disk and then renamed
over the target, so a crash (even SIGKILL) never leaves a half-written checkpoint and never
destroys the previous one. Reads use ``torch.load(..., weights_only=True)``: a checkpoint
from elsewhere is untrusted input and may hold only tensors, numbers, strings, lists and
dicts.

Examples:
    >>> import tempfile, torch
    >>> from easrl.checkpoint import atomic_save, safe_load
    >>> path = tempfile.mkdtemp() + "/ckpt.pt"
    >>> _ = atomic_save({"step": 3, "w": torch.ones(2)}, path)
    >>> safe_load(path)["step"]
    3
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

import torch

from easrl.errors import CheckpointError


def _atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> Path:
    """Call ``write`` on a temp file beside ``path``, fsync it, rename it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_save(obj: Any, path: str | os.PathLike) -> Path:
    """Save ``obj`` with :func:`torch.save` to ``path`` atomically (temp file + rename)."""
    return _atomic_write(path, lambda fh: torch.save(obj, fh))


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically: the old file survives any crash.

    Examples:
        >>> import tempfile
        >>> path = atomic_write_text(tempfile.mkdtemp() + "/rows.json", "[1, 2]")
        >>> path.read_text()
        '[1, 2]'
    """
    return _atomic_write(path, lambda fh: fh.write(text.encode("utf-8")))


def safe_load(
    path: str | os.PathLike,
    map_location: str | torch.device | None = "cpu",
    expected_format: str | None = None,
) -> dict[str, Any]:
    """Load a checkpoint dict written by :func:`atomic_save`, with ``weights_only=True``.

    Args:
        path: the file to read.
        map_location: where tensors go (default CPU).
        expected_format: if given, the dict's ``"format"`` entry must start with it
            (e.g. ``"easrl.decoders.base"``); otherwise a :class:`CheckpointError` says what the
            file is instead.

    Raises:
        CheckpointError: the file is missing, truncated/corrupt, holds objects that are
            not allowed under ``weights_only``, is not a dict, or has the wrong format.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(
            f"checkpoint {str(path)!r} does not exist; check the path "
            "(relative paths are resolved from the current directory)"
        )
    if path.stat().st_size == 0:
        raise CheckpointError(
            f"checkpoint {str(path)!r} is empty (0 bytes); it is corrupt, rebuild it"
        )
    try:
        obj = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # noqa: BLE001 - re-raised with context
        raise CheckpointError(
            f"checkpoint {str(path)!r} could not be read safely ({type(err).__name__}: "
            f"{str(err).splitlines()[0] if str(err) else ''}). It is corrupt, truncated, or "
            "holds arbitrary Python objects, which easrl refuses to unpickle; rebuild it with "
            "easrl or re-save it as plain tensors and dicts."
        ) from err
    if not isinstance(obj, dict):
        raise CheckpointError(
            f"checkpoint {str(path)!r} holds a {type(obj).__name__}, "
            "expected a dict written by easrl"
        )
    if expected_format is not None:
        fmt = obj.get("format")
        if not isinstance(fmt, str) or not fmt.startswith(expected_format):
            raise CheckpointError(
                f"checkpoint {str(path)!r} has format {fmt!r}, expected {expected_format!r}; "
                "pass a file of the right kind "
                "(e.g. a decoder checkpoint from scripts/fit_decoder.py)"
            )
    return obj
