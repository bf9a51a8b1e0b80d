"""File locks: one run per run folder, one builder per cache entry.

Both are ``fcntl.flock`` locks on a small file, released by the kernel when the process
ends (even on SIGKILL), so a crash never leaves a stale lock behind. The lock files are
kept (never deleted: deleting one while another process waits on it would let two
holders in).

* :func:`run_folder_lock`: held for a run's life; a second run in the same folder fails at
  once with one line naming the holder's PID.
* :func:`cache_entry_lock`: held while a cache entry is checked and built; a second builder
  waits, then finds the entry built and reuses it.

Examples:
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> with run_folder_lock(folder):
    ...     with run_folder_lock(folder):  # re-entrant within one process
    ...         print(lock_holder(folder) == os.getpid())
    True
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import threading
from collections.abc import Iterator
from pathlib import Path

from easrl.errors import NotWritableError

RUN_LOCK_NAME = ".lock"
"""The lock file :func:`run_folder_lock` holds in a run folder (it records the PID)."""


class RunFolderInUseError(NotWritableError):
    """Another process holds the run folder's lock (a second run started in it).

    Examples:
        >>> issubclass(RunFolderInUseError, PermissionError)
        True
    """


_held: dict[str, list[int]] = {}  # run folder -> [fd, depth] of the locks this process holds
_held_guard = threading.Lock()


def lock_holder(run_dir: str | os.PathLike) -> int | None:
    """The PID recorded in a run folder's lock file (``None`` if none is recorded)."""
    try:
        text = (Path(run_dir) / RUN_LOCK_NAME).read_text()[:32].strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


@contextlib.contextmanager
def run_folder_lock(run_dir: str | os.PathLike) -> Iterator[Path]:
    """Hold the exclusive lock of run folder ``run_dir`` (created if needed).

    Re-entrant within one process (a run's builders and loop may each take it).

    Raises:
        RunFolderInUseError: another process holds the folder (one line: its PID and the
            fix).
    """
    run_dir = Path(run_dir)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise NotWritableError(
            f"run folder {str(run_dir)!r} cannot be created ({err.strerror or err}); point "
            "hydra.run.dir to a writable place"
        ) from err
    key = os.path.realpath(run_dir)
    with _held_guard:
        if key in _held:
            _held[key][1] += 1
            fd = None
        else:
            fd = _acquire_run_lock(run_dir)
            _held[key] = [fd, 1]
    try:
        yield run_dir
    finally:
        with _held_guard:
            _held[key][1] -= 1
            if _held[key][1] == 0:
                os.close(_held.pop(key)[0])  # closing releases the lock


def _acquire_run_lock(run_dir: Path) -> int:
    path = run_dir / RUN_LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise NotWritableError(
            f"run folder {str(run_dir)!r}: cannot create its lock file ({err.strerror or err}); "
            "choose a writable hydra.run.dir"
        ) from err
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        holder = lock_holder(run_dir)
        who = f"process {holder}" if holder else "another process"
        raise RunFolderInUseError(
            f"run folder {str(run_dir)!r} is in use by {who} (another run is training "
            "there); give this run another folder (hydra.run.dir=...) or wait until that "
            "run ends"
        ) from None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


@contextlib.contextmanager
def cache_entry_lock(entry: str | os.PathLike) -> Iterator[None]:
    """Hold the lock of cache entry ``entry`` (a file or folder path), waiting for it.

    The lock file is :func:`cache_lock_file` (in the cache's ``.locks/`` folder, so the
    entries' own folders hold only entries). Check for the entry and build it inside the
    lock: a second builder waits, then finds it built.

    Examples:
        >>> import tempfile
        >>> entry = Path(tempfile.mkdtemp()) / "decoders" / "abc.pt"
        >>> with cache_entry_lock(entry):
        ...     _ = entry.write_bytes(b"built")
        >>> [p.name for p in entry.parent.iterdir()], cache_lock_file(entry).name
        (['abc.pt'], 'decoders-abc.pt.lock')
    """
    lock = cache_lock_file(entry)
    lock.parent.mkdir(parents=True, exist_ok=True)
    Path(entry).parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def cache_lock_file(entry: str | os.PathLike) -> Path:
    """The lock file of cache entry ``artifacts/<kind>/<name>``:
    ``artifacts/.locks/<kind>-<name>.lock``.

    Examples:
        >>> cache_lock_file("artifacts/demos/FetchReach-abc").as_posix()
        'artifacts/.locks/demos-FetchReach-abc.lock'
    """
    entry = Path(entry)
    return entry.parent.parent / ".locks" / f"{entry.parent.name}-{entry.name}.lock"
