"""Leftovers of killed runs never block a later run, and are cleaned up."""

from __future__ import annotations

import os
import time
from pathlib import Path

from easrl.checkpoint import STALE_TEMP_AGE_S
from easrl.decoders.build import PIPELINE_VERSION, config_hash, ensure_demos

ENV = "ContinuousWorld-DownOnly"


def _cache_path(artifacts: Path, n: int = 3, seed: int = 0) -> Path:
    key = {"v": PIPELINE_VERSION, "env": ENV, "n_episodes": n, "seed": seed, "expert": {}}
    return artifacts / "demos" / f"{ENV}-{config_hash(key)}"


def test_stale_partial_demo_folder_neither_blocks_nor_stays(tmp_path):
    path = _cache_path(tmp_path)
    partial = path.with_name(path.name + ".partial")  # what a run killed mid-save left
    (partial / "td").mkdir(parents=True)
    old = time.time() - 2 * STALE_TEMP_AGE_S
    os.utime(partial, (old, old))
    demos, got = ensure_demos(ENV, 3, 0, tmp_path, progress=False)
    assert got == path and len(demos) == 3
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]


def test_recent_partial_does_not_block(tmp_path):
    """A partial folder that may belong to a run still writing is left, and ignored."""
    path = _cache_path(tmp_path)
    partial = path.with_name(path.name + ".partial")
    partial.mkdir(parents=True)
    demos, got = ensure_demos(ENV, 3, 0, tmp_path, progress=False)
    assert got == path and len(demos) == 3 and partial.exists()
    again, _ = ensure_demos(ENV, 3, 0, tmp_path, progress=False)  # cache hit
    assert again.td.shape == demos.td.shape
