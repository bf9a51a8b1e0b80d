"""Atomic checkpoint writes and safe (weights_only) loads."""

import os
import pickle

import pytest
import torch

from easrl.checkpoint import atomic_save, safe_load
from easrl.errors import CheckpointError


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
