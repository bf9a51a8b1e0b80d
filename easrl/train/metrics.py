"""A run's ``metrics.json``: written atomically (temp file + fsync + rename), read bounded.

A finished run's summary is the file the sweeps, ``evaluate.py`` and ``paper/`` read, so a
crash while writing it must never leave it truncated, and a damaged or foreign file (a
symlink to ``/dev/zero``, an empty or cut file) must give one line naming it and the fix.
Reading imports no torch (``paper/`` reads run folders without it).

Examples:
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> path = write_metrics(folder, {"status": "ok", "env_steps": 32})
    >>> read_metrics(path)["env_steps"]
    32
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from easrl.errors import CheckpointError

METRICS_NAME = "metrics.json"
MAX_METRICS_BYTES = 64 * 2**20
"""Largest ``metrics.json`` :func:`read_metrics` reads (a long run's history is a few MB)."""

_FIX = (
    "delete it and rerun the same command in that folder (a finished run rewrites it from "
    "its checkpoint), or rerun the run"
)


def write_metrics(run_dir: str | os.PathLike, metrics: dict[str, Any]) -> Path:
    """Write ``metrics.json`` in ``run_dir`` atomically (temp file, fsync, rename).

    Examples:
        >>> import tempfile
        >>> write_metrics(tempfile.mkdtemp(), {"status": "ok"}).name
        'metrics.json'
    """
    from easrl.checkpoint import atomic_write_text  # torch: readers of runs stay light

    path = Path(run_dir) / METRICS_NAME
    return atomic_write_text(path, json.dumps(metrics, indent=2, default=str))


def read_metrics(path: str | os.PathLike, max_bytes: int = MAX_METRICS_BYTES) -> dict[str, Any]:
    """Read a ``metrics.json`` (or the one in a run folder), at most ``max_bytes`` of it.

    Raises:
        FileNotFoundError: there is no such file.
        CheckpointError: the path is not a regular file (a symlink to a device, a folder,
            a pipe), is larger than ``max_bytes``, or is empty, truncated or not a JSON
            object; the message names the file and the fix.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> bad = Path(tempfile.mkdtemp()) / "metrics.json"
        >>> _ = bad.write_text('{"status": "o')
        >>> try:
        ...     read_metrics(bad)
        ... except CheckpointError as err:
        ...     print("not valid JSON" in str(err), str(bad) in str(err))
        True True
    """
    path = Path(path)
    if path.is_dir() and not (path / METRICS_NAME).is_symlink():
        path = path / METRICS_NAME
    try:
        info = path.stat()
    except FileNotFoundError:
        raise
    except OSError as err:
        raise CheckpointError(f"{path}: cannot be read ({err.strerror or err}); {_FIX}") from err
    if not stat.S_ISREG(info.st_mode):
        raise CheckpointError(
            f"{path}: not a regular file (a device, pipe or folder, or a link to one); {_FIX}"
        )
    if info.st_size > max_bytes:
        raise CheckpointError(
            f"{path}: {info.st_size} bytes, more than the {max_bytes} a metrics.json may "
            f"hold; it is not a run's summary: {_FIX}"
        )
    try:
        with open(path, "rb") as fh:  # read at most the limit, whatever the file does
            data = fh.read(max_bytes + 1)
    except OSError as err:
        raise CheckpointError(f"{path}: cannot be read ({err.strerror or err}); {_FIX}") from err
    if len(data) > max_bytes:
        raise CheckpointError(f"{path}: grew past {max_bytes} bytes while read; {_FIX}")
    if not data.strip():
        raise CheckpointError(f"{path}: is empty (the run was stopped while writing it); {_FIX}")
    try:
        metrics = json.loads(data)
    except (ValueError, UnicodeDecodeError) as err:
        raise CheckpointError(
            f"{path}: not valid JSON ({type(err).__name__} at {getattr(err, 'pos', '?')}: "
            f"truncated or damaged); {_FIX}"
        ) from err
    if not isinstance(metrics, dict):
        raise CheckpointError(
            f"{path}: holds a JSON {type(metrics).__name__}, not a run summary object; {_FIX}"
        )
    return metrics
