"""Atomic, safe, verified checkpoint files.

Writes go to a temporary file in the same folder, are flushed to disk and then renamed
over the target, so a crash (even SIGKILL) never leaves a half-written checkpoint and never
destroys the previous one; a temporary file left by a killed writer is removed by the next
write to the same path. Reads use ``torch.load(..., weights_only=True)``: a checkpoint
from elsewhere is untrusted input and may hold only tensors, numbers, strings, lists and
dicts.

A dict saved with :func:`atomic_save` also carries a SHA-256 of its content (every
tensor's dtype, shape and bytes, every key and plain value, in order) under
:data:`CONTENT_HASH_KEY`; :func:`safe_load` recomputes it and refuses a file whose bytes
changed after it was written, then drops the entry, so callers see exactly the dict that
was saved. Files written without the entry load unchecked.

Examples:
    >>> import tempfile, torch
    >>> from easrl.checkpoint import atomic_save, safe_load
    >>> path = tempfile.mkdtemp() + "/ckpt.pt"
    >>> _ = atomic_save({"step": 3, "w": torch.ones(2)}, path)
    >>> safe_load(path)["step"]
    3
"""

from __future__ import annotations

import errno
import hashlib
import math
import os
import shutil
import socket
import tempfile
import time
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, BinaryIO

import torch

from easrl.errors import CheckpointError, NotWritableError

CONTENT_HASH_KEY = "easrl_content_hash"
"""The entry :func:`atomic_save` adds to a saved dict: ``"sha256:<hex>"`` of the rest."""

STALE_TEMP_AGE_S = 600.0
"""A temporary file whose writer cannot be identified is removed once this old (seconds
since its last write); one whose writer ran on this host and has exited, at once."""

_HOST = socket.gethostname().replace(".", "_") or "host"
_FULL_DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


# ----------------------------------------------------------------------------- hashing
def _feed(h: Any, obj: Any) -> None:
    """Feed a canonical, type-tagged serialisation of ``obj`` to the hash ``h``."""
    if isinstance(obj, torch.Tensor):
        t = obj.detach()
        if t.layout != torch.strided:
            t = t.to_dense()
        h.update(f"T{str(t.dtype)}{tuple(t.shape)};".encode())
        if t.numel() == 0:
            return
        t = t.resolve_conj().resolve_neg().cpu().contiguous().reshape(-1)
        try:
            h.update(t.view(torch.uint8).numpy().data)
        except (RuntimeError, TypeError):  # dtypes without a byte view (e.g. quantized)
            h.update(repr(t.tolist()).encode())
    elif isinstance(obj, Mapping):
        h.update(f"{{{len(obj)};".encode())
        for key, value in obj.items():
            _feed(h, key)
            _feed(h, value)
    elif isinstance(obj, list | tuple):
        h.update(f"{'l' if isinstance(obj, list) else 't'}{len(obj)};".encode())
        for value in obj:
            _feed(h, value)
    elif isinstance(obj, str):
        data = obj.encode("utf-8", "surrogatepass")
        h.update(f"s{len(data)};".encode() + data)
    elif isinstance(obj, bytes | bytearray):
        h.update(f"y{len(obj)};".encode() + bytes(obj))
    elif obj is None or isinstance(obj, bool):
        h.update(f"{obj};".encode())
    elif isinstance(obj, int):
        h.update(f"i{obj};".encode())
    elif isinstance(obj, float):
        h.update(f"f{obj.hex() if math.isfinite(obj) else obj};".encode())
    elif isinstance(obj, set | frozenset):
        digests = sorted(_digest(v) for v in obj)
        h.update(f"S{len(digests)};{''.join(digests)}".encode())
    else:  # torch.dtype, torch.device, complex, ...
        h.update(f"o{type(obj).__qualname__}:{obj!r};".encode())


def _digest(obj: Any) -> str:
    h = hashlib.sha256()
    _feed(h, obj)
    return h.hexdigest()


def content_hash(obj: Any) -> str:
    """``"sha256:<hex>"`` of ``obj``'s content: tensors by dtype, shape and bytes; dicts,
    lists and tuples in order; plain values exactly (floats by their hex form).

    The same content always gives the same hash (on any device, in any process), so a
    checkpoint's hash computed before saving matches the one computed after loading.

    Examples:
        >>> import torch
        >>> a = content_hash({"w": torch.zeros(3), "step": 1})
        >>> a == content_hash({"w": torch.zeros(3), "step": 1}), a.startswith("sha256:")
        (True, True)
        >>> a == content_hash({"w": torch.tensor([0.0, 0.0, 1e-9]), "step": 1})
        False
    """
    return "sha256:" + _digest(obj)


# ----------------------------------------------------------------------------- writing
def check_writable_dir(
    path: str | os.PathLike, what: str = "output folder", create: bool = True
) -> Path:
    """Check a file can be written in folder ``path`` (created if ``create``); return it.

    Call it before expensive work whose result goes there. With ``create=False`` nothing
    is created: the folder, or the nearest existing folder above it, is tested.

    Raises:
        NotWritableError: the folder cannot be created or written (read-only, no
            permission, a file in the way), naming it and the fix.

    Examples:
        >>> import tempfile
        >>> check_writable_dir(tempfile.mkdtemp() + "/new/sub").is_dir()
        True
    """
    path = Path(path)
    probe_dir = path
    try:
        if create:
            path.mkdir(parents=True, exist_ok=True)
        else:
            while not probe_dir.exists() and probe_dir != probe_dir.parent:
                probe_dir = probe_dir.parent
            if not probe_dir.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, "a file is in the way", str(probe_dir))
        fd, probe = tempfile.mkstemp(prefix=".easrl-write-test.", dir=probe_dir)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise NotWritableError(
            f"{what} {str(path)!r} is not writable ({err.strerror or err}); choose a "
            "writable location or fix its permissions"
        ) from err
    return path


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _temp_prefix(name: str) -> str:
    return f".{name}.{_HOST}.{os.getpid()}."


def _is_stale_temp(tmp: Path, name: str, now: float) -> bool:
    """A temp file of ``name`` whose writer is gone (this host, dead pid) or that has
    not been written for :data:`STALE_TEMP_AGE_S`."""
    try:
        if tmp.is_dir():  # a folder being written is as recent as its newest entry
            stamps = [tmp.stat().st_mtime]
            for root, dirs, files in os.walk(tmp):
                stamps += [os.stat(os.path.join(root, f)).st_mtime for f in dirs + files]
            age = now - max(stamps)
        else:
            age = now - tmp.stat().st_mtime
    except OSError:
        return False
    middle = tmp.name[len(name) + 2 : -len(".tmp")]
    parts = middle.rsplit(".", 2)  # <host>.<pid>.<random>
    if len(parts) == 3 and parts[0] == _HOST and parts[1].isdigit():
        pid = int(parts[1])
        if pid != os.getpid() and not _pid_alive(pid):
            return True
    return age > STALE_TEMP_AGE_S


def remove_stale_temps(path: str | os.PathLike) -> list[Path]:
    """Delete the temporary files (or folders) a killed writer of ``path`` left beside it.

    Temporary names are ``.<name>.<host>.<pid>.<random>.tmp`` (see :func:`temp_path`). A
    writer that is still running is left alone (its process on this host is alive, or its
    temp file was written less than :data:`STALE_TEMP_AGE_S` ago). Returns what was removed.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> folder = Path(tempfile.mkdtemp())
        >>> _ = (folder / ".ckpt.pt.otherhost.1.abc.tmp").write_bytes(b"")
        >>> os.utime(folder / ".ckpt.pt.otherhost.1.abc.tmp", (0, 0))
        >>> [p.name for p in remove_stale_temps(folder / "ckpt.pt")]
        ['.ckpt.pt.otherhost.1.abc.tmp']
    """
    path = Path(path)
    removed = []
    now = time.time()
    try:
        candidates = list(path.parent.glob(f".{path.name}.*.tmp"))
    except OSError:
        return removed
    for tmp in candidates:
        if _is_stale_temp(tmp, path.name, now):
            try:
                if tmp.is_dir() and not tmp.is_symlink():
                    shutil.rmtree(tmp)
                else:
                    tmp.unlink()
                removed.append(tmp)
            except OSError:
                pass
    return removed


def temp_path(path: str | os.PathLike) -> Path:
    """A fresh temporary name beside ``path`` that :func:`remove_stale_temps` recognises.

    Write there, then ``os.replace`` it over ``path``.

    Examples:
        >>> temp_path("runs/demos").name.startswith(".demos.")
        True
    """
    path = Path(path)
    return path.parent / f"{_temp_prefix(path.name)}{uuid.uuid4().hex[:8]}.tmp"


_FULL_DISK_TEXTS = (
    "inline_container",  # torch.save's writer: "enforce fail at inline_container.cc"
    "file write failed",
    "No space left",
    "Disk quota exceeded",
    "File too large",
    "unable to resize file",  # memory-mapped tensors
)


def explain_write_failure(path: str | os.PathLike, err: BaseException) -> str | None:
    """One line for a write of ``path`` that failed because the disk is full or the folder
    read-only (``None`` for other failures).

    Examples:
        >>> import errno
        >>> full = OSError(errno.ENOSPC, "No space left on device")
        >>> explain_write_failure("/tmp/x.pt", full)[:45]
        "could not write '/tmp/x.pt': the disk refused"
    """
    path = Path(path)
    text = str(err)
    code = getattr(err, "errno", None)
    if code in _FULL_DISK_ERRNOS or any(s in text for s in _FULL_DISK_TEXTS):
        try:
            free = f"{shutil.disk_usage(path.parent).free / 2**20:.0f} MiB free there"
        except OSError:
            free = "free space unknown"
        return (
            f"could not write {str(path)!r}: the disk refused the data ({free}: the disk "
            "is full, or a quota or file-size limit was hit); free some space or write to "
            "another disk"
        )
    if isinstance(err, PermissionError) or code in (errno.EROFS, errno.EACCES, errno.EPERM):
        return (
            f"could not write {str(path)!r}: its folder is not writable "
            f"({getattr(err, 'strerror', None) or text}); choose a writable location"
        )
    return None


def current_umask() -> int:
    """The process's file-creation mask (read without changing it for long).

    Examples:
        >>> 0 <= current_umask() <= 0o777
        True
    """
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> Path:
    """Call ``write`` on a temp file beside ``path``, fsync it, rename it over ``path``.

    The file gets the mode a plain ``open(path, "w")`` would give (``0666`` less the
    umask, usually ``0644``), so a shared results folder can read it."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temps(path)
        fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path.name), suffix=".tmp", dir=path.parent)
    except OSError as err:
        msg = explain_write_failure(path, err)
        raise (CheckpointError(msg) if msg else err) from err
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), 0o666 & ~current_umask())  # mkstemp's 0600 is private
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        if os.path.exists(tmp):
            os.unlink(tmp)
        msg = explain_write_failure(path, err) if isinstance(err, OSError | RuntimeError) else None
        if msg is not None:
            raise CheckpointError(msg) from err
        raise
    return path


def atomic_save(obj: Any, path: str | os.PathLike) -> Path:
    """Save ``obj`` with :func:`torch.save` to ``path`` atomically (temp file + rename).

    A dict gets a :data:`CONTENT_HASH_KEY` entry (its :func:`content_hash`) that
    :func:`safe_load` verifies; ``obj`` itself is not modified.

    Raises:
        CheckpointError: the disk is full or the folder is not writable.
    """
    if isinstance(obj, dict):
        body = {k: v for k, v in obj.items() if k != CONTENT_HASH_KEY}
        obj = {**body, CONTENT_HASH_KEY: content_hash(body)}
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


MAX_EXPANDED_BYTES = 64 * 2**20
"""Most bytes a loaded file's tensors may hold beyond their stored data: a stride-0 or
overlapping view (a broadcast) costs nothing on disk but its full size once copied,
hashed or loaded into a module, so a few KB could otherwise ask for gigabytes."""


def _tensors_in(obj: Any, depth: int = 0) -> Any:
    """Every tensor in ``obj`` (dicts, lists and tuples, depth-first)."""
    if isinstance(obj, torch.Tensor):
        yield obj
    elif depth < 64 and isinstance(obj, Mapping):
        for value in obj.values():
            yield from _tensors_in(value, depth + 1)
    elif depth < 64 and isinstance(obj, list | tuple):
        for value in obj:
            yield from _tensors_in(value, depth + 1)


def check_tensor_sizes(obj: Any, where: str, max_expanded_bytes: int = MAX_EXPANDED_BYTES) -> int:
    """Refuse tensors whose logical size is far beyond the bytes stored for them.

    Sums, over the tensors in ``obj``, how much bigger each one is than its storage (a
    stride-0 broadcast of one value, a sparse tensor's dense size); returns the sum.

    Raises:
        CheckpointError: the sum exceeds ``max_expanded_bytes`` (one line naming
            ``where``, the largest such tensor and the fix).

    Examples:
        >>> import torch
        >>> check_tensor_sizes({"w": torch.ones(3), "b": torch.zeros(1).expand(4)}, "f.pt")
        12
        >>> try:
        ...     check_tensor_sizes([torch.zeros(1).expand(2**30)], "f.pt")
        ... except CheckpointError as err:
        ...     print(str(err)[:52])
        f.pt: its tensors would take 4294967292 bytes beyond
    """
    excess, worst = 0, None
    for t in _tensors_in(obj):
        logical = t.numel() * t.element_size()
        if t.layout == torch.strided:
            stored = t.untyped_storage().nbytes()
        else:  # sparse and other layouts: their dense form is what hashing reads
            stored = 0
        if logical > stored:
            excess += logical - stored
            if worst is None or logical > worst[0]:
                worst = (logical, tuple(t.shape), t.dtype)
    if excess > max_expanded_bytes and worst is not None:
        raise CheckpointError(
            f"{where}: its tensors would take {excess} bytes beyond the data the file holds "
            f"(e.g. a {worst[1]} {worst[2]} view of {worst[0]} bytes over a tiny storage; "
            f"limit {max_expanded_bytes}); the file is corrupt or crafted, rebuild it"
        )
    return excess


def load_tensors(path: str | os.PathLike, map_location: Any = "cpu") -> Any:
    """``torch.load(path, weights_only=True, mmap=True)``, its tensor sizes checked.

    Memory-mapped, so no storage is read into memory before :func:`check_tensor_sizes`
    has checked what the file's tensors would take (files in the legacy, non-zip format
    are read whole). Errors propagate as ``torch.load`` raises them.
    """
    try:
        obj = torch.load(path, map_location=map_location, weights_only=True, mmap=True)
    except RuntimeError as err:
        if "mmap" not in str(err):
            raise
        obj = torch.load(path, map_location=map_location, weights_only=True)
    check_tensor_sizes(obj, str(path))
    return obj


def safe_load(
    path: str | os.PathLike,
    map_location: str | torch.device | None = "cpu",
    expected_format: str | None = None,
    verify: bool = True,
) -> dict[str, Any]:
    """Load a checkpoint dict written by :func:`atomic_save`, with ``weights_only=True``.

    Args:
        path: the file to read.
        map_location: where tensors go (default CPU).
        expected_format: if given, the dict's ``"format"`` entry must start with it
            (e.g. ``"easrl.decoders.base"``); otherwise a :class:`CheckpointError` says what the
            file is instead.
        verify: check the stored content hash (files written without one load unchecked).
            The entry is removed from the returned dict either way.

    Raises:
        CheckpointError: the file is missing (or a folder), truncated/corrupt, changed after
            it was written (content hash mismatch), asks for far more memory than it
            stores (:func:`check_tensor_sizes`, checked before hashing), holds objects that
            are not allowed
            under ``weights_only``, is not a dict, or has the wrong format.
    """
    path = Path(path)
    if path.is_dir():
        raise CheckpointError(
            f"checkpoint {str(path)!r} is a folder, not a checkpoint file; pass the file "
            "inside it (e.g. a run folder's checkpoint.pt or a decoder's .pt)"
        )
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
        obj = load_tensors(path, map_location=map_location)
    except CheckpointError as err:
        raise CheckpointError(f"checkpoint {err}") from err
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
    stored = obj.pop(CONTENT_HASH_KEY, None)
    if verify and stored is not None:
        computed = content_hash(obj)
        if stored != computed:
            raise CheckpointError(
                f"checkpoint {str(path)!r} is corrupt: its content does not match the hash "
                f"stored when it was written ({str(stored)[:19]}... vs {computed[:19]}...); "
                "restore the file from a copy or rebuild it"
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
