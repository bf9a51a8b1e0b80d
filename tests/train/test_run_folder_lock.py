"""One run per run folder (the second fails at once, naming the first's PID); one builder per
cache entry (the second waits, then reuses what the first built)."""

import json
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from config_helpers import ppo_config
from tiny_runs import tiny_decoder, tiny_sac_config

from easrl.config import ActionSpaceConfig, EnvConfig, LoggerConfig, TrainConfig
from easrl.decoders.build import ensure_demos
from easrl.locks import (
    RUN_LOCK_NAME,
    RunFolderInUseError,
    cache_entry_lock,
    cache_lock_file,
    run_folder_lock,
)
from easrl.train.builders import make_run
from easrl.train.loop import train
from easrl.train.run import run_from_config

ROOT = Path(__file__).resolve().parents[2]
HOLD = (
    "import sys; from easrl.locks import run_folder_lock\n"
    "with run_folder_lock(sys.argv[1]):\n"
    "    print('held', flush=True); sys.stdin.read()\n"
)


@pytest.fixture
def holder(tmp_path):
    """Another process holding the lock of ``tmp_path / 'run'`` until the test ends."""
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(run_dir)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path])},
    )
    assert proc.stdout.readline().strip() == "held"
    yield run_dir, proc.pid
    proc.stdin.close()
    proc.wait(timeout=60)


def _ppo_cfg() -> TrainConfig:
    return TrainConfig(
        env=EnvConfig(name="ContinuousWorld-DownOnly", goal_conditioned=False, num_envs=2),
        algo=ppo_config(hidden=[8], frames_per_batch=16, epochs=1, minibatch_size=16),
        action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
        logger=LoggerConfig(wandb=False),
        total_env_steps=32,
        eval_every=0,
        eval_episodes=1,
        checkpoint_every=16,
        progress=False,
        plot=False,
    )


def test_a_second_run_in_a_held_folder_fails_at_once_and_writes_nothing(holder):
    run_dir, pid = holder
    with pytest.raises(RunFolderInUseError) as err:
        run_from_config(_ppo_cfg(), run_dir)
    msg = str(err.value)
    assert f"in use by process {pid}" in msg and "hydra.run.dir" in msg and "\n" not in msg
    with pytest.raises(RunFolderInUseError):  # the loop itself takes the lock too
        train(make_run(tiny_sac_config(steps=48), run_dir, tiny_decoder()))
    summary = run_from_config(_ppo_cfg(), run_dir, catch_errors=True)  # a sweep's job
    assert summary["status"] == "error" and "in use by process" in summary["error"]
    assert sorted(p.name for p in run_dir.iterdir()) == [RUN_LOCK_NAME]  # nothing written


def test_the_folder_is_free_again_once_its_run_ends(tmp_path):
    run_dir = tmp_path / "run"
    first = run_from_config(_ppo_cfg(), run_dir)
    assert first["status"] == "ok"
    with run_folder_lock(run_dir):  # taken and released by the run: free now
        pass
    second = run_from_config(_ppo_cfg(), run_dir)
    assert second["already_finished"] and second["env_steps"] == first["env_steps"]


def test_train_script_names_the_holder_in_one_line(holder, tmp_path):
    run_dir, pid = holder
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), "env=ContinuousWorld-DownOnly",
         "algo=ppo", "action_space=primitive", "total_env_steps=64", "logger=csv",
         "progress=false", "plot=false", f"hydra.run.dir={run_dir}"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    last = out.stderr.strip().splitlines()[-1]
    assert out.returncode == 1 and last.startswith("error: run folder") and str(pid) in last
    assert sorted(p.name for p in run_dir.iterdir()) == [RUN_LOCK_NAME]  # not even .hydra/


def _waiting_on(lock_file: Path) -> bool:
    """Whether some process or thread waits for ``lock_file``'s flock (``/proc/locks``)."""
    inode = f":{lock_file.stat().st_ino} "
    return any(
        "->" in line and inode in line for line in Path("/proc/locks").read_text().splitlines()
    )


def test_a_second_builder_of_a_cache_entry_waits_then_reuses_it(tmp_path):
    env, n, seed = "ContinuousWorld-DownOnly", 2, 0
    _, built = ensure_demos(env, n, seed, tmp_path / "first", progress=False)
    entry = tmp_path / "shared" / "demos" / built.name
    result: dict = {}

    def second_builder():
        result["demos"], result["path"] = ensure_demos(env, n, seed, tmp_path / "shared", False)

    with cache_entry_lock(entry):  # the first builder is at work
        thread = threading.Thread(target=second_builder)
        thread.start()
        lock_file = cache_lock_file(entry)
        waited = threading.Event()
        for _ in range(600):  # until the second builder blocks on the lock (or 60 s)
            if _waiting_on(lock_file):
                waited.set()
                break
            waited.wait(0.1)
        assert waited.is_set(), "the second builder did not wait for the entry's lock"
        shutil.copytree(built, entry)  # the first builder's result lands
        meta = json.loads((entry / "meta.json").read_text())
        (entry / "meta.json").write_text(json.dumps({**meta, "built_by": "first"}))
    thread.join(timeout=120)
    assert result["path"] == entry and result["demos"].meta.get("built_by") == "first"
