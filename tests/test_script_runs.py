"""The scripts: a bad input ends them before any work with one line naming the fix (the
last line on stderr, after Hydra's own), a sweep with a failed job exits 1 listing it, and
fit_decoder.py names its file after the demos and settings and never overwrites silently."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(script: str, *overrides: str, cwd: Path, timeout: int = 300):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "WANDB_MODE": "disabled"}
    cmd = [sys.executable, str(ROOT / "scripts" / script), *overrides]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)


def _read_only_dir(tmp_path: Path) -> Path:
    if os.geteuid() == 0:  # root writes anywhere chmod allows nothing: use sysfs
        return Path("/sys/easrl-read-only-test")
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    return folder


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["seed=-1"], "error: seed=-1 must be >= 0"),
        (["algo.gamma=1.5"], "error: algo.gamma=1.5 must be > 0 and <= 1"),
        (["her=true", "algo=ppo"], "error: her=true needs algo=sac"),
        (["decoder.model.lr=abc"], "error: decoder.model.lr='abc' must be float"),
        (["algo.lrr=1"], "error: Could not override 'algo.lrr'; To append"),
        (["algo.lr=fast"], "could not be converted to Float (python scripts/train.py --help"),
        (["env=FetchRech"], "Could not find 'env/FetchRech'; Available options in 'env': "),
    ],
)
def test_train_bad_input_ends_with_one_line(tmp_path, overrides, message):
    run = _run("train.py", *overrides, f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert run.returncode == 1
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and message in last, run.stderr[-2000:]
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "run" / "metrics.json").exists()


def test_train_read_only_folders_are_refused_first(tmp_path):
    ro = _read_only_dir(tmp_path)
    run = _run(
        "train.py", f"artifacts_dir={ro / 'a'}", f"hydra.run.dir={tmp_path / 'r'}", cwd=tmp_path
    )
    assert run.returncode == 1
    assert "artifacts folder (artifacts_dir)" in run.stderr.strip().splitlines()[-1]
    run = _run("train.py", f"hydra.run.dir={ro / 'run'}", cwd=tmp_path)
    assert run.returncode == 1
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "point hydra.run.dir" in last


def test_sweep_with_a_failed_job_finishes_the_others_and_exits_1(tmp_path):
    sweep = tmp_path / "sweep"
    run = _run(
        "train.py",
        "-m",
        "env=ContinuousWorld-DownOnly",
        "algo=ppo",
        "action_space=primitive",
        "total_env_steps=512",
        "eval_episodes=2",
        "logger=csv",
        "progress=false",
        "plot=false",
        "seed=-1,0",
        f"hydra.sweep.dir={sweep}",
        cwd=tmp_path,
    )
    assert run.returncode == 1, run.stderr[-3000:]
    lines = run.stderr.strip().splitlines()
    assert lines[-1].startswith("error: 1 run(s) of the sweep failed")
    assert any("failed:" in ln and "seed-1" in ln and "seed=-1 must be" in ln for ln in lines)
    (good,) = sweep.glob("1-*seed0")
    assert json.loads((good / "metrics.json").read_text())["status"] == "ok"


@pytest.mark.parametrize(
    "override, message",
    [
        ("n_episodes=0", "error: n_episodes=0 must be a whole number >= 1"),
        ("n_episodes=abc", "error: n_episodes='abc' must be a whole number >= 1"),
        ("noise=-1", "error: noise=-1 must be >= 0"),
    ],
)
def test_collect_demos_bad_input(tmp_path, override, message):
    run = _run(
        "collect_demos.py", override, f"out={tmp_path / 'd'}", "hydra.run.dir=h", cwd=tmp_path
    )
    assert run.returncode == 1 and run.stderr.strip().splitlines()[-1].startswith(message)
    assert not (tmp_path / "d").exists()


@pytest.mark.slow  # two decoder fits in subprocesses: ~30 s
def test_fit_decoder_names_its_file_and_refuses_to_overwrite(tmp_path):
    rng = np.random.default_rng(0)
    np.savez(
        tmp_path / "pushes.npz", *[np.clip(rng.normal(0, 0.5, (30, 3)), -1, 1) for _ in range(6)]
    )
    fast = [
        "decoder.segmentation.epochs=5",
        "decoder.model.epochs=2",
        "decoder.model.channels=8",
        "progress=false",
        f"out_dir={tmp_path / 'dec'}",
        f"log_dir={tmp_path / 'logs'}",
        "hydra.run.dir=h",
    ]
    first = _run("fit_decoder.py", "demos=pushes.npz", *fast, cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    (ckpt,) = (tmp_path / "dec").glob("*.pt")
    assert ckpt.name.startswith("favae-pushes-")
    assert ckpt.with_name(ckpt.stem + "_traversal.png").exists()
    from easrl.decoders.base import load_decoder  # the cut points a skill prior needs

    assert len(load_decoder(ckpt).checkpoint_meta["cut_points"]) == 6
    again = _run("fit_decoder.py", "demos=pushes.npz", *fast, cwd=tmp_path)
    assert again.returncode == 1
    last = again.stderr.strip().splitlines()[-1]
    assert "already exists" in last and "overwrite=true" in last
    other = _run(
        "fit_decoder.py", "demos=pushes.npz", "decoder.model.hidden=16", *fast, cwd=tmp_path
    )
    assert other.returncode == 0, other.stderr[-3000:]
    assert len(list((tmp_path / "dec").glob("*.pt"))) == 2, "other settings, another file"


def test_fit_decoder_refuses_demos_in_other_units_before_fitting(tmp_path):
    rng = np.random.default_rng(0)
    np.savez(tmp_path / "wide.npz", *[rng.normal(0, 5, (30, 3)) for _ in range(6)])
    run = _run(
        "fit_decoder.py", "demos=wide.npz", f"out_dir={tmp_path}", "hydra.run.dir=h", cwd=tmp_path
    )
    assert run.returncode == 1
    last = run.stderr.strip().splitlines()[-1]
    assert "of the demo action entries lie outside" in last and "rescale" in last
    assert not list(tmp_path.glob("*.pt"))
