"""Atomic checkpoint writes and safe (weights_only) loads."""

import os
import pickle
import signal
import socket
import subprocess
import sys
import time

import pytest
import torch

from easrl.checkpoint import (
    CONTENT_HASH_KEY,
    STALE_TEMP_AGE_S,
    atomic_save,
    check_writable_dir,
    content_hash,
    safe_load,
)
from easrl.errors import CheckpointError, NotWritableError


def test_round_trip(tmp_path):
    path = tmp_path / "sub" / "ckpt.pt"
    atomic_save({"step": 7, "w": torch.arange(3.0), "nested": {"a": [1, 2]}}, path)
    obj = safe_load(path)
    assert obj["step"] == 7
    assert torch.equal(obj["w"], torch.arange(3.0))
    assert obj["nested"] == {"a": [1, 2]}
    assert [p.name for p in path.parent.iterdir()] == ["ckpt.pt"], "temp files left behind"


def test_failed_write_keeps_previous_file(tmp_path):
    path = tmp_path / "ckpt.pt"
    atomic_save({"step": 1}, path)

    class Unpicklable:
        def __reduce__(self):
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        atomic_save({"step": 2, "bad": Unpicklable()}, path)
    assert safe_load(path)["step"] == 1
    assert sorted(os.listdir(tmp_path)) == ["ckpt.pt"]


def test_missing_empty_truncated_files(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        safe_load(tmp_path / "nope.pt")
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    with pytest.raises(CheckpointError, match="empty"):
        safe_load(empty)
    good = tmp_path / "good.pt"
    atomic_save({"w": torch.randn(100)}, good)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:50])
    with pytest.raises(CheckpointError, match="corrupt"):
        safe_load(truncated)


class _Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def test_arbitrary_objects_are_refused(tmp_path):
    path = tmp_path / "evil.pt"
    with open(path, "wb") as fh:
        torch.save({"x": _Evil()}, fh, pickle_module=pickle)
    with pytest.raises(CheckpointError, match="refuses to unpickle"):
        safe_load(path)


def test_format_check(tmp_path):
    path = tmp_path / "ckpt.pt"
    atomic_save({"format": "easrl.train/1"}, path)
    with pytest.raises(CheckpointError, match="expected 'easrl.decoders.base'"):
        safe_load(path, expected_format="easrl.decoders.base")
    atomic_save([1, 2], path)
    with pytest.raises(CheckpointError, match="expected a dict"):
        safe_load(path)


# -- content hash -------------------------------------------------------------------------
def _flip_bytes_inside(path, needle: bytes, n: int = 64) -> None:
    """Flip ``n`` bytes of the file inside the first occurrence of ``needle``."""
    data = bytearray(path.read_bytes())
    start = data.index(needle) + 16
    for i in range(start, start + n):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def test_hash_is_stored_verified_and_hidden(tmp_path):
    path = tmp_path / "ckpt.pt"
    saved = {"format": "easrl.train/1", "w": torch.arange(10.0), "cfg": {"lr": 0.1}}
    atomic_save(saved, path)
    raw = torch.load(path, weights_only=True)
    assert raw[CONTENT_HASH_KEY].startswith("sha256:")
    assert CONTENT_HASH_KEY not in saved, "atomic_save must not modify its argument"
    back = safe_load(path)
    assert list(back) == ["format", "w", "cfg"]
    assert torch.equal(back["w"], saved["w"]) and back["cfg"] == {"lr": 0.1}


def test_flipped_weight_bytes_are_refused(tmp_path):
    weights = torch.randn(4096, generator=torch.Generator().manual_seed(0))
    path = tmp_path / "decoder.pt"
    atomic_save({"format": "easrl.decoder/1", "state_dict": {"w": weights}}, path)
    _flip_bytes_inside(path, weights.numpy().tobytes()[:64])
    tampered = torch.load(path, weights_only=True)  # torch itself notices nothing
    assert not torch.equal(tampered["state_dict"]["w"], weights)
    with pytest.raises(CheckpointError, match=r"decoder\.pt.* is corrupt: its content does not"):
        safe_load(path)
    assert safe_load(path, verify=False)["state_dict"]["w"].shape == (4096,)


def test_changed_metadata_is_refused(tmp_path):
    path = tmp_path / "ckpt.pt"
    atomic_save({"config": {"name": "favae-run-aaaa"}, "w": torch.ones(3)}, path)
    data = path.read_bytes().replace(b"favae-run-aaaa", b"favae-run-bbbb")
    path.write_bytes(data)
    with pytest.raises(CheckpointError, match="is corrupt"):
        safe_load(path)


def test_files_without_a_hash_still_load(tmp_path):
    path = tmp_path / "old.pt"
    torch.save({"step": 5, "w": torch.ones(2)}, path)  # written before hashes existed
    assert safe_load(path)["step"] == 5


def test_content_hash_is_the_same_in_another_process(tmp_path):
    obj = {"w": torch.arange(6.0).reshape(2, 3), "s": {"b", "a"}, "t": (1, 2.5, None, True)}
    script = (
        "import torch; from easrl.checkpoint import content_hash; "
        "print(content_hash({'w': torch.arange(6.0).reshape(2, 3), 's': {'b', 'a'}, "
        "'t': (1, 2.5, None, True)}))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env)
    assert out.stdout.strip() == content_hash(obj)
    assert content_hash(obj) != content_hash({**obj, "t": (1, 2.5, None, 1)})
    assert content_hash({"a": 1, "b": 2}) != content_hash({"b": 2, "a": 1})


# -- paths, leftovers, full disks ---------------------------------------------------------
def test_folder_is_not_called_missing(tmp_path):
    with pytest.raises(CheckpointError, match="is a folder, not a checkpoint file"):
        safe_load(tmp_path)


def test_temp_file_of_a_killed_writer_is_removed(tmp_path):
    path = tmp_path / "checkpoint.pt"
    script = (
        "import os, signal, sys; from easrl.checkpoint import _atomic_write; "
        "_atomic_write(sys.argv[1], lambda fh: os.kill(os.getpid(), signal.SIGKILL))"
    )
    out = subprocess.run([sys.executable, "-c", script, str(path)])
    assert out.returncode == -signal.SIGKILL
    (left,) = tmp_path.glob(".checkpoint.pt.*.tmp")
    assert left.stat().st_size == 0
    atomic_save({"step": 1}, path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.pt"]


def test_temp_file_of_a_running_writer_is_kept(tmp_path):
    path = tmp_path / "checkpoint.pt"
    alive = (
        tmp_path / f".checkpoint.pt.{socket.gethostname().replace('.', '_')}.{os.getppid()}.x.tmp"
    )
    unknown_recent = tmp_path / ".checkpoint.pt.abcd1234.tmp"  # no owner in the name
    unknown_old = tmp_path / ".checkpoint.pt.efgh5678.tmp"
    for p in (alive, unknown_recent, unknown_old):
        p.write_bytes(b"")
    os.utime(unknown_old, (time.time() - 2 * STALE_TEMP_AGE_S,) * 2)
    atomic_save({"step": 1}, path)
    assert alive.exists() and unknown_recent.exists() and not unknown_old.exists()


def test_full_disk_gives_one_line(tmp_path):
    path = tmp_path / "checkpoint.pt"
    script = (
        "import resource, signal, sys, torch\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))\n"
        "from easrl.checkpoint import atomic_save\n"
        "atomic_save({'w': torch.zeros(1_000_000)}, sys.argv[1])\n"
    )
    out = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True, text=True)
    assert out.returncode == 1
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("easrl.errors.CheckpointError: could not write")
    assert "the disk is full" in last and "inline_container" not in last
    assert list(tmp_path.iterdir()) == []


def test_check_writable_dir(tmp_path):
    assert check_writable_dir(tmp_path / "a" / "b").is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(NotWritableError, match="is not writable"):
        check_writable_dir(blocker / "sub", "artifacts folder")
