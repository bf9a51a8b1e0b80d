"""``metrics.json``: written atomically with fsync, read bounded, damaged files in one line."""

import json
import os
import sys
from pathlib import Path

import pytest
from tiny_runs import tiny_decoder, tiny_sac_config

from easrl.errors import CheckpointError
from easrl.train.builders import make_run
from easrl.train.loop import train
from easrl.train.metrics import read_metrics, write_metrics

ROOT = Path(__file__).resolve().parents[2]


def test_write_metrics_fsyncs_a_temp_file_then_renames_it(tmp_path, monkeypatch):
    synced: list[str] = []
    real_fsync = os.fsync

    def fsync(fd):  # records which file was flushed to disk, then really flushes it
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    write_metrics(tmp_path, {"status": "ok", "old": True})
    path = write_metrics(tmp_path, {"status": "ok", "env_steps": 7})
    assert json.loads(path.read_text())["env_steps"] == 7
    assert len(synced) == 2 and all(Path(s).name.startswith(".metrics.json.") for s in synced)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]  # no temp left


@pytest.mark.parametrize(
    "content, words",
    [
        (b"", "is empty"),
        (b'{"status": "ok", "env_st', "not valid JSON"),
        (b"[1, 2]", "a JSON list"),
    ],
)
def test_a_damaged_metrics_file_is_one_line_naming_it(tmp_path, content, words):
    path = tmp_path / "metrics.json"
    path.write_bytes(content)
    with pytest.raises(CheckpointError) as err:
        read_metrics(tmp_path)
    msg = str(err.value)
    assert words in msg and str(path) in msg and "rerun" in msg and "\n" not in msg


def test_a_link_to_dev_zero_is_refused_without_reading(tmp_path):
    (tmp_path / "metrics.json").symlink_to("/dev/zero")
    with pytest.raises(CheckpointError, match="not a regular file"):
        read_metrics(tmp_path / "metrics.json")


def test_a_huge_metrics_file_is_refused(tmp_path):
    path = tmp_path / "metrics.json"
    with open(path, "wb") as fh:
        fh.truncate(2048)  # sparse: costs no disk
    with pytest.raises(CheckpointError, match="more than the 1024"):
        read_metrics(path, max_bytes=1024)


def test_rerunning_a_finished_run_with_a_cut_metrics_file_is_one_clear_error(tmp_path):
    run_dir = tmp_path / "run"
    train(make_run(tiny_sac_config(steps=48), run_dir, tiny_decoder()))
    (run_dir / "metrics.json").write_text('{"status": "ok", "succ')
    with pytest.raises(CheckpointError, match="metrics.json: not valid JSON"):
        train(make_run(tiny_sac_config(steps=48), run_dir, tiny_decoder()))
    # the fix the message gives: delete it and rerun: rewritten from the checkpoint
    (run_dir / "metrics.json").unlink()
    summary = train(make_run(tiny_sac_config(steps=48), run_dir, tiny_decoder()))
    assert summary["already_finished"] and read_metrics(run_dir)["env_steps"] == 48


def test_sweep_report_names_an_unreadable_metrics_file(tmp_path):
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from train import sweep_failures
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    job = tmp_path / "0"
    (job / ".hydra").mkdir(parents=True)
    (job / "metrics.json").symlink_to("/dev/zero")
    [(folder, why)] = sweep_failures(tmp_path, since=0.0)
    assert folder == str(job) and "not a regular file" in why


def test_rerunning_a_copied_finished_folder_prints_its_own_paths(tmp_path):
    """issue 46, item 6: the copy printed the original folder's run folder and checkpoint."""
    import shutil

    from easrl.train.run import format_summary, run_from_config

    cfg = tiny_sac_config(steps=48)
    run_from_config(cfg, tmp_path / "a", catch_errors=False)
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    again = run_from_config(tiny_sac_config(steps=48), tmp_path / "b")
    assert again["already_finished"] and again["run_dir"] == str(tmp_path / "b")
    assert again["checkpoint"] == str(tmp_path / "b" / "checkpoint.pt")
    text = format_summary(again)
    assert str(tmp_path / "b") in text and str(tmp_path / "a") not in text
