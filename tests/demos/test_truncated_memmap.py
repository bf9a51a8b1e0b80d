"""A cached demo folder whose memmap files were cut or replaced: refused, never grown on disk."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from easrl.demos.dataset import DemoDataset, load_action_episodes
from easrl.demos.memmap import check_memmap_files
from easrl.demos.segmentation import load_demos
from easrl.errors import DatasetError

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def demos(tmp_path):
    episode = torch.arange(4).repeat_interleave(10)
    td = TensorDict(
        {"action": torch.rand(40, 2) * 2 - 1, "episode": episode, "obs": {"x": torch.zeros(40, 3)}},
        [40],
    )
    return DemoDataset(td, {"env": "toy"}).save(tmp_path / "demos")


def _cut(file: Path, keep: float = 0.25) -> int:
    size = int(file.stat().st_size * keep)
    os.truncate(file, size)
    return size


@pytest.mark.parametrize("key", ["action.memmap", "obs/x.memmap"])
def test_a_truncated_memmap_is_refused_and_left_as_it_is(demos, key):
    file = demos / "td" / key
    size = _cut(file)
    for load in (DemoDataset.load, load_action_episodes, lambda p: load_demos(str(p))):
        with pytest.raises(DatasetError) as err:
            load(demos)
        msg = str(err.value)
        assert str(file) in msg and f"{size} bytes" in msg and "re-collect" in msg
        assert "\n" not in msg
    assert file.stat().st_size == size  # not zero-filled back to its full size


def test_a_memmap_replaced_by_a_device_is_refused(demos):
    file = demos / "td" / "action.memmap"
    file.unlink()
    file.symlink_to("/dev/zero")
    with pytest.raises(DatasetError, match="not a file"):
        DemoDataset.load(demos)


def test_a_loaded_dataset_is_read_only_on_disk(demos):
    before = (demos / "td" / "action.memmap").read_bytes()
    ds = DemoDataset.load(demos)
    ds.td.get("action").zero_()  # copy-on-write: changes the loaded copy only
    assert (demos / "td" / "action.memmap").read_bytes() == before
    again = DemoDataset.load(demos)
    assert again.td.get("action").abs().sum() > 0 and again.td["obs", "x"].shape == (40, 3)
    assert [tuple(e.shape) for e in again.action_episodes()] == [(10, 2)] * 4


def test_check_memmap_files_lists_every_tensor(demos):
    listed = {key: shape for key, _, _, shape in check_memmap_files(demos / "td")}
    assert listed == {"action": [40, 2], "episode": [40], "obs/x": [40, 3]}


def test_segment_script_refuses_a_truncated_folder_in_one_line(demos, tmp_path):
    _cut(demos / "td" / "action.memmap")
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "segment.py"), f"demos={demos}",
         f"out_dir={tmp_path / 'seg'}", f"hydra.run.dir={tmp_path / 'hydra'}"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    last = out.stderr.strip().splitlines()[-1]
    assert out.returncode == 1 and last.startswith("error: ") and "action.memmap" in last
    assert "bytes, but meta.json says" in last
