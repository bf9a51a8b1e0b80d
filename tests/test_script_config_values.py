"""Missing, broken and over-long config values end a script with one line naming the key
(issue 46, item 6): before, each printed a traceback and "(the traceback is above)"."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LONG = "/tmp/" + "a" * 300  # one name over the file system's 255 bytes


def _last_stderr_line(script: str, *overrides: str, cwd: Path) -> tuple[int, str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "WANDB_MODE": "disabled"}
    cmd = [sys.executable, str(ROOT / "scripts" / script), *overrides]
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=300)
    return run.returncode, run.stderr.strip().splitlines()[-1], run.stderr


@pytest.mark.parametrize(
    "script, overrides, message",
    [
        ("segment.py", [], "error: demos is required (its value is ???): pass demos=VALUE"),
        ("fit_decoder.py", [], "error: demos is required (its value is ???): pass demos=VALUE"),
        (
            "segment.py",
            ["demos=demos.npz", "decoder.segmentation.window=0"],
            "error: decoder.segmentation: SegmentationConfig.window must be >= 1, got 0",
        ),
        ("segment.py", ["demos=${oops}"], "error: demos='${oops}': Interpolation key 'oops'"),
        ("train.py", ["seed=${nope}"], "error: seed='${nope}': Interpolation key 'nope'"),
        ("segment.py", [f"demos={LONG}"], "longer than the file system allows"),
        ("fit_decoder.py", [f"demos={LONG}"], "longer than the file system allows"),
    ],
)
def test_bad_config_value_ends_with_one_line_naming_the_key(tmp_path, script, overrides, message):
    extra = [f"hydra.run.dir={tmp_path / 'run'}"]
    rc, last, stderr = _last_stderr_line(script, *overrides, *extra, cwd=tmp_path)
    assert rc == 1
    assert last.startswith("error: ") and message in last, stderr[-2000:]
    assert "Traceback" not in stderr and "traceback is above" not in stderr
    if "longer" in message:
        assert last.startswith("error: demos='/tmp/aaa") and "choose a shorter demos" in last
