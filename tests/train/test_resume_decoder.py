"""A resumed run loads the decoder its checkpoint recorded (issue 46, item 6).

With a relative ``artifacts_dir``, a run resumed from another working directory looked
up the cache there, missed, and fitted the decoder again (55 s on FetchReach); it now
loads the absolute path the checkpoint stored.
"""

from __future__ import annotations

from pathlib import Path

from config_helpers import ppo_config

from easrl.config import (
    ActionSpaceConfig,
    DemosConfig,
    EnvConfig,
    LoggerConfig,
    TrainConfig,
)
from easrl.train.checkpointing import saved_decoder_path
from easrl.train.run import run_from_config

TINY_DECODER = {
    "kind": "favae",
    "segmentation": {"epochs": 2, "max_updates": 20, "window": 4, "n_features": 2, "hidden": 8},
    "model": {
        "units": [2, 1],
        "channels": 8,
        "hidden": 16,
        "epochs": 2,
        "batch_size": 16,
        "capacity": None,
        "log_every": 1,
    },
    "max_length": 8,
    "window": 6,
}


def _cfg(total: int, run_dir: Path) -> TrainConfig:
    return TrainConfig(
        env=EnvConfig(
            name="ContinuousWorld-DownOnly",
            max_episode_steps=30,
            goal_conditioned=False,
            demo_env="ContinuousWorld-DownOnly",
            num_envs=2,
        ),
        algo=ppo_config(hidden=[8], frames_per_batch=8, minibatch_size=8, epochs=1),
        action_space=ActionSpaceConfig(name="latent", kind="latent"),
        decoder=dict(TINY_DECODER),
        demos=DemosConfig(n_episodes=3),
        artifacts_dir="art",  # relative: resolved against the working directory
        logger=LoggerConfig(wandb=False),
        total_env_steps=total,
        eval_every=0,
        eval_episodes=1,
        checkpoint_every=0,
        progress=False,
        plot=False,
    )


def test_resume_from_another_directory_loads_the_stored_decoder(tmp_path, monkeypatch):
    first, second, run_dir = tmp_path / "first", tmp_path / "second", tmp_path / "run"
    first.mkdir()
    second.mkdir()
    monkeypatch.chdir(first)
    done = run_from_config(_cfg(16, run_dir), run_dir)
    assert done["status"] == "ok" and not done["decoder"]["cached"]
    stored = done["decoder"]["path"]
    assert Path(stored).is_absolute() and Path(stored).is_relative_to(first / "art")

    monkeypatch.chdir(second)  # another working directory: "art" is not there
    assert saved_decoder_path(_cfg(32, run_dir), run_dir) == stored
    more = run_from_config(_cfg(32, run_dir), run_dir)  # continues the finished run
    assert more["status"] == "ok" and more["resumed"] == 1 and more["env_steps"] >= 32
    assert more["decoder"]["path"] == stored and more["decoder"]["cached"]
    assert more["decoder"]["fingerprint"] == done["decoder"]["fingerprint"]
    assert not (second / "art").exists()  # nothing fitted or cached again


def test_run_folder_keeps_its_decoder_when_artifacts_move(tmp_path, monkeypatch):
    """issue 46, item 11: restore_run (evaluate.py run=...) failed once artifacts/ moved."""
    import os

    import pytest

    from easrl.errors import CheckpointError
    from easrl.train.checkpointing import RUN_DECODER_NAME, restore_run

    monkeypatch.chdir(tmp_path)
    run_dir = tmp_path / "run"
    done = run_from_config(_cfg(16, run_dir), run_dir)
    stored = Path(done["decoder"]["path"])
    local = run_dir / RUN_DECODER_NAME
    assert os.path.samefile(stored, local)  # a hard link: no second copy on disk
    (tmp_path / "art").rename(tmp_path / "moved")
    run = restore_run(run_dir)
    assert run.decoder_info["fingerprint"] == done["decoder"]["fingerprint"]
    assert run.decoder is not None and run.progress.env_steps == done["env_steps"]
    local.unlink()  # neither left: one line naming the stored path
    with pytest.raises(CheckpointError, match=f"the decoder '{stored}'.*is gone"):
        restore_run(run_dir)
