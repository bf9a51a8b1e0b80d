"""What the wheel ships (LICENSE, py.typed) and the mode of the files easrl writes."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import torch

from easrl.checkpoint import atomic_save, atomic_write_text
from easrl.decoders import RawChunkDecoder, save_decoder

ROOT = Path(__file__).resolve().parents[1]


def test_the_wheel_ships_the_license_and_py_typed(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("setup.cfg", "pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "easrl", src / "easrl", ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation",
         "-q", "-w", str(tmp_path / "dist")],
        check=True, cwd=src, capture_output=True,
    )  # fmt: skip
    [wheel] = (tmp_path / "dist").glob("easrl-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "easrl/py.typed" in names
    [license_file] = [n for n in names if n.endswith("/LICENSE")]
    text = zipfile.ZipFile(wheel).read(license_file).decode()
    assert text.startswith("MIT License") and "2026 easrl authors" in text


def test_checkpoints_are_readable_by_the_group_and_others(tmp_path):
    old = os.umask(0o022)
    try:
        ckpt = atomic_save({"w": torch.ones(2)}, tmp_path / "checkpoint.pt")
        save_decoder(RawChunkDecoder(action_dim=2, chunk_length=3), tmp_path / "decoder.pt")
        text = atomic_write_text(tmp_path / "rows.json", "[]")
        os.umask(0o077)  # a private umask is respected
        private = atomic_save({"w": torch.ones(2)}, tmp_path / "private.pt")
    finally:
        os.umask(old)
    for path in (ckpt, tmp_path / "decoder.pt", text):
        assert path.stat().st_mode & 0o777 == 0o644, path
    assert private.stat().st_mode & 0o777 == 0o600
