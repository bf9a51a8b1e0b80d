"""SIGINT / SIGTERM during training: stop at the next checkpoint, say how to resume, exit
130 / 143; the resumed run ends exactly as an uninterrupted one."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from tiny_runs import tiny_ppo_config

from easrl.checkpoint import safe_load
from easrl.config import TrainConfig
from easrl.errors import RunStopped
from easrl.train.builders import make_run
from easrl.train.loop import train

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _interactive_sigint():
    """SIGINT as an interactive shell leaves it (Python's KeyboardInterrupt handler), also when
    pytest was started in the background, where the shell sets it to SIG_IGN."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def _cfg(checkpoint_every: int = 96) -> TrainConfig:
    """A tiny ContinuousWorld PPO run: 32 env steps per batch, 288 in all."""
    return tiny_ppo_config(
        288,
        hidden=16,
        frames_per_batch=32,
        minibatch_size=16,
        epochs=2,
        eval_every=96,
        checkpoint_every=checkpoint_every,
    )


def _signal_during_update(run, signum: int, at_call: int):
    """Make the run's own update deliver ``signum`` to this process on its ``at_call``-th
    batch (a real signal, caught by the loop's handler)."""
    update, calls = run.update, []

    def update_then_signal(*args):
        out = update(*args)
        calls.append(1)
        if len(calls) == at_call:
            signal.raise_signal(signum)
        return out

    run.update = update_then_signal
    return run


def _final(run_dir: Path) -> dict:
    ckpt = safe_load(run_dir / "checkpoint.pt")
    counts = {k: ckpt["state"][k] for k in ("env_steps", "policy_steps", "updates", "episodes")}
    return {"modules": ckpt["modules"], "optimizers": ckpt["optimizers"]} | {
        "history": ckpt["history"], "counts": counts, "rng": ckpt["rng"]["torch"]
    }  # fmt: skip


def _assert_equal(a, b, where=""):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _assert_equal(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    else:
        assert a == b, where


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_stopped_and_resumed_run_ends_as_an_uninterrupted_one(tmp_path, capsys, signum, code):
    train(make_run(_cfg(), tmp_path / "whole"))
    run = _signal_during_update(make_run(_cfg(), tmp_path / "stopped"), signum, at_call=4)
    with pytest.raises(RunStopped) as stop:
        train(run, resume_command="python scripts/train.py hydra.run.dir=X")
    assert stop.value.code == code
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        f"[easrl] stopped by {signal.Signals(signum).name} at env step 192, checkpoint "
        f"{tmp_path / 'stopped' / 'checkpoint.pt'}; resume: python scripts/train.py "
        "hydra.run.dir=X"
    )  # the signal came at env step 128: the run went on to its next checkpoint
    assert "stopping at the next checkpoint (env step 192)" in err[-2]
    assert safe_load(tmp_path / "stopped" / "checkpoint.pt")["state"]["env_steps"] == 192
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handlers restored
    summary = train(make_run(_cfg(), tmp_path / "stopped"))
    assert summary["resumed"] == 1 and summary["env_steps"] == 288
    _assert_equal(_final(tmp_path / "whole"), _final(tmp_path / "stopped"))


def test_without_periodic_checkpoints_it_stops_after_the_current_batch(tmp_path):
    run = _signal_during_update(make_run(_cfg(0), tmp_path / "run"), signal.SIGTERM, 2)
    with pytest.raises(RunStopped) as stop:
        train(run)
    assert stop.value.code == 143 and "at env step 64" in str(stop.value)
    assert safe_load(tmp_path / "run" / "checkpoint.pt")["state"]["env_steps"] == 64
    assert train(make_run(_cfg(0), tmp_path / "run"))["env_steps"] == 288


def test_train_script_sigint_exits_130_with_the_resume_command(tmp_path):
    run_dir = tmp_path / "run"
    args = ["env=ContinuousWorld-DownOnly", "algo=ppo", "action_space=primitive",
            "total_env_steps=20000", "algo.frames_per_batch=64", "checkpoint_every=256",
            "eval_every=0", "eval_episodes=1", "logger=csv", "progress=false",
            "plot=false"]  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "train.py"), *args, f"hydra.run.dir={run_dir}"],
        stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    try:
        for _ in range(6000):  # wait (up to 10 min) for the first checkpoint: training runs
            if (run_dir / "checkpoint.pt").exists() or proc.poll() is not None:
                break
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=300)
    finally:
        proc.kill()
    last = stderr.strip().splitlines()[-1]
    assert proc.returncode == 130, stderr[-2000:]
    assert last.startswith("[easrl] stopped by SIGINT at env step ") and "Traceback" not in stderr
    command = last.split("resume: ", 1)[1]
    assert command == (f"python scripts/train.py {' '.join(args)} hydra.run.dir={run_dir}")
    steps = int(last.split("at env step ", 1)[1].split(",")[0])
    ckpt = safe_load(run_dir / "checkpoint.pt")  # the stop's checkpoint, a restart point
    assert ckpt["state"]["env_steps"] == steps and steps % 256 == 0
    assert not ckpt["state"].get("finished")


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_outside_training_ends_a_script_in_one_line(capsys, signum, code):
    from easrl.errors import run_script

    def main():  # e.g. while the decoder is being built, before the loop
        signal.raise_signal(signum)

    with pytest.raises(SystemExit) as exit_:
        run_script(main, "scripts/train.py")
    assert exit_.value.code == code
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: stopped by {signal.Signals(signum).name}; rerun the same command "
                   "(a training run continues from its last checkpoint)"]  # fmt: skip
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
