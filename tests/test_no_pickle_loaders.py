"""No load path unpickles: a crafted demo folder is refused and its payload never runs.

The crafted folder is what tensordict itself writes for a ``NonTensorData`` entry holding
a Python object: an ``other.pickle`` beside the memmaps. Its payload creates a marker file
when unpickled (``open(marker, "w")``), so the tests see whether it ran.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict import NonTensorData, TensorDict

from easrl.decoders.build import PIPELINE_VERSION, config_hash, ensure_demos
from easrl.demos.dataset import DemoDataset, load_action_episodes
from easrl.demos.segmentation import load_demos
from easrl.errors import DatasetError

ROOT = Path(__file__).resolve().parents[1]


class _Payload:
    """Unpickling this object creates ``marker`` (``open(marker, "w")``)."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _crafted_td(marker: Path) -> TensorDict:
    episode = torch.repeat_interleave(torch.arange(3), 8)
    return TensorDict(
        {
            "action": torch.rand(24, 2) * 2 - 1,
            "episode": episode,
            "payload": NonTensorData(_Payload(marker), batch_size=[24]),
        },
        [24],
    )


def crafted_demo_folder(path: Path, marker: Path) -> Path:
    """A demo folder (meta.json + td/) whose td/ carries a pickled payload."""
    honest = DemoDataset(
        _crafted_td(marker).exclude("payload"), {"env": "ContinuousWorld-DownOnly"}
    )
    honest.save(path)
    _crafted_td(marker).memmap(path / "td", existsok=True)
    assert list((path / "td").rglob("other.pickle")), "the crafted folder must hold a pickle"
    return path


def crafted_memmap_folder(path: Path, marker: Path) -> Path:
    _crafted_td(marker).memmap(path)
    return path


@pytest.fixture
def marker(tmp_path) -> Path:
    return tmp_path / "PAYLOAD_RAN"


def test_tensordict_would_run_the_payload(tmp_path, marker):
    """The threat is real: tensordict's default load unpickles (with a FutureWarning)."""
    folder = crafted_memmap_folder(tmp_path / "raw", marker)
    with pytest.warns(FutureWarning):
        TensorDict.load_memmap(folder)
    assert marker.exists()


def test_demo_dataset_load_refuses(tmp_path, marker):
    folder = crafted_demo_folder(tmp_path / "demos", marker)
    with pytest.raises(DatasetError, match=r"holds pickled Python objects .*never loads"):
        DemoDataset.load(folder)
    with pytest.raises(DatasetError, match="pickled"):
        load_action_episodes(folder)
    with pytest.raises(DatasetError, match="pickled"):
        load_demos(str(folder))
    assert not marker.exists()


def test_plain_memmap_folder_refuses(tmp_path, marker):
    folder = crafted_memmap_folder(tmp_path / "raw", marker)
    with pytest.raises(DatasetError, match="pickled"):
        load_action_episodes(folder)
    assert not marker.exists()


def test_artifacts_cache_refuses(tmp_path, marker):
    """train.py reads cached demos through ensure_demos: a crafted cache entry is refused."""
    key = {
        "v": PIPELINE_VERSION,
        "env": "ContinuousWorld-DownOnly",
        "n_episodes": 3,
        "seed": 0,
        "expert": {},
    }
    cached = tmp_path / "demos" / f"ContinuousWorld-DownOnly-{config_hash(key)}"
    crafted_demo_folder(cached, marker)
    with pytest.raises(DatasetError, match="pickled"):
        ensure_demos("ContinuousWorld-DownOnly", 3, 0, tmp_path, progress=False)
    assert not marker.exists()


def _script(name: str, *overrides: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "WANDB_MODE": "disabled"}
    cmd = [sys.executable, str(ROOT / "scripts" / name), *overrides, f"hydra.run.dir={cwd}/h"]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


@pytest.mark.parametrize("script", ["segment.py", "fit_decoder.py"])
def test_scripts_refuse_with_one_line(tmp_path, marker, script):
    folder = crafted_demo_folder(tmp_path / "demos", marker)
    run = _script(script, f"demos={folder}", "progress=false", cwd=tmp_path)
    assert run.returncode == 1, run.stdout[-2000:] + run.stderr[-2000:]
    last = run.stderr.strip().splitlines()[-1]
    assert "pickled Python objects" in last and "Traceback" not in run.stderr
    assert not marker.exists()
