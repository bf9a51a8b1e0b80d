"""Checkpoints: exact state restore, continuing a run, corrupt files, SIGKILL + resume."""

import json
import os
import signal
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest
import torch
from config_helpers import sac_config
from tiny_runs import tiny_decoder as _decoder
from tiny_runs import tiny_sac_config as _cfg

from easrl.checkpoint import safe_load
from easrl.config import LoggerConfig
from easrl.errors import CheckpointError
from easrl.train.builders import make_run
from easrl.train.checkpointing import load, state_dict
from easrl.train.loop import train

ROOT = Path(__file__).resolve().parents[2]


def _flat(sd, prefix=""):
    out = {}
    for k, v in sd.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _assert_same(a, b):
    fa, fb = _flat(a), _flat(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        if isinstance(fa[k], torch.Tensor):
            assert torch.equal(fa[k], fb[k]), k
        else:
            assert fa[k] == fb[k], k


def _train(cfg, run_dir):
    """A real run of ``cfg`` in ``run_dir`` (the tiny raw-chunk decoder): its summary."""
    return train(make_run(cfg, run_dir, _decoder()))


def test_resume_restores_state_exactly(tmp_path):
    run = make_run(_cfg(), tmp_path / "run", _decoder())
    train(run)
    saved = safe_load(tmp_path / "run" / "checkpoint.pt")
    fresh = make_run(_cfg(), tmp_path / "other", _decoder())
    load(fresh, tmp_path / "run" / "checkpoint.pt")
    again = state_dict(fresh)
    for key in ("modules", "optimizers"):
        _assert_same(saved[key], again[key])
    n = len(run.replay)
    stored_a = run.replay.storage[:n]
    stored_b = fresh.replay.storage[:n]
    assert (stored_a == stored_b).all()
    assert again["state"]["env_steps"] == saved["state"]["env_steps"] >= 96
    assert again["state"]["resumed"] == saved["state"]["resumed"] + 1
    assert again["history"] == saved["history"] and len(again["history"]) == 1
    # RNG streams continue from where they were
    assert torch.equal(torch.get_rng_state(), saved["rng"]["torch"])
    assert len(fresh.replay) == len(run.replay) > 0


def test_rerun_in_same_folder_continues(tmp_path):
    run = tmp_path / "run"
    first = _train(_cfg(steps=96), run)
    second = _train(_cfg(steps=192), run)  # resume=None: auto
    assert second["resumed"] == 1
    assert second["env_steps"] >= 192 and second["policy_steps"] > first["policy_steps"]
    # explicit resume from a path, and resume=false starts over
    third = _train(_cfg(steps=240, resume=str(run)), tmp_path / "elsewhere")
    assert third["resumed"] == 2 and third["env_steps"] >= 240
    fresh = _train(_cfg(steps=48, resume=False), run)
    assert fresh["resumed"] == 0 and fresh["env_steps"] < 96


def _train_log_steps(run: Path) -> dict[str, list[float]]:
    files = sorted((run / "logs").glob("*/scalars/train/*.csv"))
    assert files, "the run wrote no CSV training logs"
    return {
        f.name: [float(line.split(",")[0]) for line in f.read_text().splitlines()] for f in files
    }


def test_resume_after_a_crash_logs_each_step_once(tmp_path):
    """A run that dies after its last checkpoint logged rows it will redo; the resumed run
    drops them, so every CSV curve has strictly increasing steps (no overlapping stretch)."""
    run = tmp_path / "run"
    _train(_cfg(steps=96), run)
    at_checkpoint = safe_load(run / "checkpoint.pt")["state"]["env_steps"]
    (run / "checkpoint.pt").rename(tmp_path / "kept.pt")
    _train(_cfg(steps=192, resume=str(tmp_path / "kept.pt")), run)
    (tmp_path / "kept.pt").rename(run / "checkpoint.pt")  # as if it died before checkpointing
    before = _train_log_steps(run)
    assert max(before["loss_actor.csv"]) > at_checkpoint
    summary = _train(_cfg(steps=192), run)
    assert summary["resumed"] == 1
    for name, steps in _train_log_steps(run).items():
        assert steps == sorted(set(steps)), f"{name} logs some steps twice: {steps}"
        assert steps[-1] <= summary["env_steps"]
    # starting over in the same folder (resume=false) keeps none of the old rows
    fresh = _train(_cfg(steps=48, resume=False), run)
    assert all(s <= fresh["env_steps"] for steps in _train_log_steps(run).values() for s in steps)


def _tensorboard_steps(run: Path, tag: str) -> list[int]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (log_dir,) = (run / "tensorboard").iterdir()
    events = EventAccumulator(str(log_dir))
    events.Reload()  # as TensorBoard reads it: restarts hide what they redo
    return [e.step for e in events.Scalars(tag)]


def test_resume_after_a_crash_hides_redone_tensorboard_events(tmp_path):
    """The TensorBoard curves of a resumed run show each step once, as the CSV logs do."""
    pytest.importorskip("tensorboard")
    cfg = partial(_cfg, logger=LoggerConfig(wandb=False, tensorboard=True))
    run = tmp_path / "run"
    _train(cfg(steps=96), run)
    (run / "checkpoint.pt").rename(tmp_path / "kept.pt")
    _train(cfg(steps=192, resume=str(tmp_path / "kept.pt")), run)
    (tmp_path / "kept.pt").rename(run / "checkpoint.pt")  # as if it died before checkpointing
    _train(cfg(steps=192), run)
    csv_steps = [int(s) for s in _train_log_steps(run)["loss_actor.csv"]]
    assert len(list((run / "tensorboard").rglob("events.out.tfevents.*"))) == 3
    assert _tensorboard_steps(run, "train/loss_actor") == csv_steps


def test_corrupt_checkpoint_is_a_clear_error_and_is_kept(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    ckpt = run / "checkpoint.pt"
    ckpt.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="corrupt"):
        _train(_cfg(), run)
    assert ckpt.read_bytes() == b"not a checkpoint at all"  # nothing overwritten
    # a checkpoint of another kind is refused by its format
    torch.save({"format": "easrl.decoder/1"}, ckpt)
    with pytest.raises(CheckpointError, match="format"):
        _train(_cfg(), run)


def test_checkpoint_of_another_config_is_refused(tmp_path):
    _train(_cfg(), tmp_path / "run")
    other = _cfg()
    other.algo.hidden = [8]
    with pytest.raises(CheckpointError, match="does not fit"):
        _train(other, tmp_path / "run")


def test_resume_with_other_settings_names_them(tmp_path):
    """A same-shaped but differently configured run must not silently continue a checkpoint."""
    _train(_cfg(), tmp_path / "run")
    before = (tmp_path / "run" / "checkpoint.pt").read_bytes()
    other = _cfg(steps=192, seed=3)
    other.algo.lr = 1e-2
    with pytest.raises(CheckpointError, match=r"algo\.lr: 0\.001 -> 0\.01; seed: 0 -> 3"):
        _train(other, tmp_path / "run")
    assert (tmp_path / "run" / "checkpoint.pt").read_bytes() == before  # nothing lost


CLI = [
    "env=ContinuousWorld-DownOnly",
    "action_space=primitive",
    "algo=sac",
    "logger=csv",
    "env.max_episode_steps=50",
    "env.num_envs=2",
    "algo.hidden=[32]",
    "eval_episodes=2",
    "eval_every=0",
    "checkpoint_every=100",
    "plot=false",
    "progress=false",
    "algo.frames_per_batch=8",
    "algo.schedule.init_random_frames=16",
    "algo.batch_size=32",
]


@pytest.mark.slow
def test_sigkill_then_rerun_continues(tmp_path):
    """A SIGKILLed run loses at most one checkpoint interval; rerunning resumes it."""
    run = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    args = [sys.executable, str(ROOT / "scripts" / "train.py"), *CLI, f"hydra.run.dir={run}"]
    proc = subprocess.Popen(
        [*args, "total_env_steps=100000"],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ckpt = run / "checkpoint.pt"
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not ckpt.exists():
            time.sleep(0.2)
        assert ckpt.exists(), "no checkpoint was written"
        time.sleep(1.0)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    saved = safe_load(ckpt)["state"]["env_steps"]
    assert saved >= 100
    target = saved + 60
    out = subprocess.run(
        [*args, f"total_env_steps={target}"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["resumed"] == 1 and metrics["env_steps"] >= target
    assert "resumed" in out.stdout


def test_resume_with_sub_macro_relabelling_restores_buffer_and_draws(tmp_path):
    """The macro critic's sub-macro data (and its random draws) survive a resume."""
    cfg = _cfg()
    cfg.env.position_control = True  # critic_input auto -> macro: sub-macro pieces on
    run = make_run(cfg, tmp_path / "run", _decoder())
    assert run.relabel.sub_macro is not None
    train(run)
    n = len(run.replay)
    stored = run.replay.storage[:n]
    assert "macro_features" in stored.keys()
    # more stored transitions than policy steps: the pieces were added
    assert n > run.progress.policy_steps
    fresh = make_run(cfg, tmp_path / "other", _decoder())
    load(fresh, tmp_path / "run" / "checkpoint.pt")
    assert (fresh.replay.storage[:n] == stored).all()
    draws = fresh.relabel.sub_macro.generator.get_state()
    assert torch.equal(draws, run.relabel.sub_macro.generator.get_state())


class _Killed(Exception):
    """Stands for a SIGKILL right after a checkpoint was written."""


def _final_state(run_dir: Path) -> dict:
    ckpt = safe_load(run_dir / "checkpoint.pt")
    return {k: ckpt[k] for k in ("modules", "optimizers", "history", "buffer")} | {
        "counts": {k: ckpt["state"][k] for k in ("env_steps", "policy_steps", "updates")}
    }


def _stored(buffer_state: dict) -> dict:
    """A replay buffer's state with only the rows written (the rest is uninitialised)."""
    n = int(buffer_state["_storage"]["_len"])
    flat = _flat(buffer_state)
    return {k: v[:n] if k.startswith("_storage._storage.") else v for k, v in flat.items()}


def _assert_same_run(a: dict, b: dict) -> None:
    assert a["counts"] == b["counts"] and a["history"] == b["history"]
    _assert_same(a["modules"], b["modules"])
    _assert_same(a["optimizers"], b["optimizers"])
    _assert_same(_stored(a["buffer"]), _stored(b["buffer"]))


# sub-macro pieces off / on; a delayed actor (its phase must survive the restart)
@pytest.mark.parametrize("position_control, actor_every", [(False, 1), (True, 1), (False, 3)])
def test_a_killed_and_resumed_run_ends_as_an_uninterrupted_one(
    tmp_path, monkeypatch, position_control, actor_every
):
    import easrl.train.loop as loop

    def cfg():
        c = _cfg(steps=240, checkpoint_every=48)
        c.eval_every = 96
        c.env.position_control = position_control
        c.algo.schedule.actor_every = actor_every
        return c

    _train(cfg(), tmp_path / "whole")
    real_save, calls = loop.save, []

    def save_then_die(run, *args):
        path = real_save(run, *args)
        calls.append(path)
        if len(calls) == 2:  # the second checkpoint: die right after writing it
            raise _Killed
        return path

    monkeypatch.setattr(loop, "save", save_then_die)
    with pytest.raises(_Killed):
        _train(cfg(), tmp_path / "killed")
    monkeypatch.setattr(loop, "save", real_save)
    summary = _train(cfg(), tmp_path / "killed")  # rerun in the folder: resumes
    assert summary["resumed"] == 1
    _assert_same_run(_final_state(tmp_path / "whole"), _final_state(tmp_path / "killed"))


# plain SAC+HER; with demo replay on primitive actions; with demo macro windows (raw chunks),
# and with Q-filtered behaviour cloning on them
@pytest.mark.parametrize("space, demo_fraction, bc_weight", [
    ("primitive", 0.0, 0.0), ("primitive", 0.5, 0.0), ("raw_chunk", 0.5, 0.0),
    ("raw_chunk", 0.5, 1.0)])  # fmt: skip
def test_a_killed_and_resumed_her_run_ends_as_an_uninterrupted_one(
    tmp_path, monkeypatch, space, demo_fraction, bc_weight
):
    """Fetch with hindsight relabelling: unfinished episodes at a checkpoint are relabelled
    the same way whether the run goes on or dies there and is resumed; demo replay's
    transitions and draws are the same after a resume too."""
    import easrl.train.loop as loop
    from easrl.config import ActionSpaceConfig, DemosConfig, EnvConfig, TrainConfig

    def cfg():
        return TrainConfig(
            env=EnvConfig(
                name="FetchReach",
                max_episode_steps=20,
                position_control=True,
                demo_env="FetchReach",
            ),
            algo=sac_config(
                hidden=[16],
                init_random_frames=10,
                batch_size=16,
                buffer_size=2000,
                demo_fraction=demo_fraction,
                bc_weight=bc_weight,
            ),
            action_space=ActionSpaceConfig(
                name=space, kind=space, chunk_length=3, latent_low=-1.0, latent_high=1.0
            ),
            demos=DemosConfig(n_episodes=2),
            artifacts_dir=str(tmp_path / "artifacts"),
            logger=LoggerConfig(wandb=False),
            total_env_steps=90,
            eval_every=0,
            eval_episodes=1,
            checkpoint_every=30,  # 30 steps: checkpoints fall inside episodes of 20
            progress=False,
            plot=False,
        )

    def decoder():
        if space == "primitive":
            return None
        from easrl.decoders.simple import RawChunkDecoder

        return RawChunkDecoder(action_dim=4, chunk_length=3)

    whole = make_run(cfg(), tmp_path / "whole", decoder())
    assert (whole.demo_replay is None) == (demo_fraction == 0)
    assert (whole.agent.bc is None) == (bc_weight == 0)
    train(whole)
    real_save, calls = loop.save, []

    def save_then_die(run, *args):
        calls.append(real_save(run, *args))
        if len(calls) == 2:
            raise _Killed
        return calls[-1]

    monkeypatch.setattr(loop, "save", save_then_die)
    with pytest.raises(_Killed):
        train(make_run(cfg(), tmp_path / "killed", decoder()))
    monkeypatch.setattr(loop, "save", real_save)
    train(make_run(cfg(), tmp_path / "killed", decoder()))
    _assert_same_run(_final_state(tmp_path / "whole"), _final_state(tmp_path / "killed"))


def test_rerunning_a_finished_run_changes_nothing(tmp_path, capsys):
    run = tmp_path / "run"
    from easrl.train.run import write_metrics

    first = _train(_cfg(), run)
    write_metrics(run, first)
    before = {p.name: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    for _ in range(3):
        again = _train(_cfg(), run)
        assert again["already_finished"] and again["history"] == first["history"]
    assert "already finished" in capsys.readouterr().out
    after = {p.name: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert after == before


@pytest.mark.slow
def test_three_sigkills_then_resume_end_as_an_uninterrupted_run(tmp_path):
    """SIGKILLs at random points (three, between and during checkpoints), each followed by
    a rerun, end with the same metrics and weights as a run never killed."""
    import random

    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    base = [sys.executable, str(ROOT / "scripts" / "train.py"), *CLI, "total_env_steps=1200"]
    base += ["checkpoint_every=120", "eval_every=300"]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    kw = {"env": env, "cwd": tmp_path, "capture_output": True, "text": True, "timeout": 600}
    out = subprocess.run([*base, f"hydra.run.dir={whole}"], **kw)
    assert out.returncode == 0, out.stderr[-3000:]
    pick = random.Random(0)
    for _ in range(3):
        proc = subprocess.Popen(
            [*base, f"hydra.run.dir={killed}"],
            env=env,
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(pick.uniform(4.0, 12.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    out = subprocess.run([*base, f"hydra.run.dir={killed}"], **kw)
    assert out.returncode == 0, out.stderr[-3000:]
    a = json.loads((whole / "metrics.json").read_text())
    b = json.loads((killed / "metrics.json").read_text())
    for key in ("history", "success_rate", "return_mean", "env_steps", "policy_steps", "updates"):
        assert a[key] == b[key], key
    _assert_same_run(_final_state(whole), _final_state(killed))


def test_resume_with_a_learned_prior_restores_the_prior_it_trained_with(tmp_path):
    from easrl.decoders.build import prior_cache_path
    from easrl.decoders.skill_prior import LearnedPrior, prior_fingerprint, save_prior
    from easrl.train.checkpointing import prior_record, restore_run

    cfg = _cfg(artifacts_dir=str(tmp_path / "artifacts"))
    cfg.algo.prior.kind, cfg.demos.n_episodes = "learned", 4
    decoder = _decoder()
    cached = prior_cache_path(decoder, cfg.env.demo_env, 4, 0, tmp_path / "artifacts")
    cached.parent.mkdir(parents=True)
    torch.manual_seed(1)
    trained_with = LearnedPrior(6, decoder.latent_dim, [8])  # DownOnly: 6-d observations
    save_prior(trained_with, cached)
    run = make_run(cfg, tmp_path / "run", decoder)
    summary = train(run)
    assert summary["env_steps"] >= 96
    saved = safe_load(tmp_path / "run" / "checkpoint.pt")
    assert saved["prior"] == prior_record(run.agent)
    assert saved["prior"]["fingerprint"] == prior_fingerprint(trained_with)
    # the cache now holds another prior: the resumed run still regularises toward its own
    torch.manual_seed(2)
    save_prior(LearnedPrior(6, decoder.latent_dim, [8]), cached)
    fresh = make_run(cfg, tmp_path / "other", decoder)
    assert prior_fingerprint(fresh.agent.prior) != saved["prior"]["fingerprint"]
    load(fresh, tmp_path / "run" / "checkpoint.pt")
    assert prior_fingerprint(fresh.agent.prior) == prior_fingerprint(trained_with)
    again = state_dict(fresh)
    for key in ("modules", "optimizers"):
        _assert_same(saved[key], again[key])
    obs = run.env.reset()
    torch.testing.assert_close(
        run.agent.actor(obs)["prior_loc"], fresh.agent.actor(obs)["prior_loc"]
    )
    # restore_run rebuilds the same run from the folder alone
    restored = restore_run(tmp_path / "run", run_dir=tmp_path / "restored")
    assert prior_fingerprint(restored.agent.prior) == prior_fingerprint(trained_with)
    # and a run without the prior refuses the checkpoint
    plain_cfg = _cfg(artifacts_dir=str(tmp_path / "artifacts"))
    plain_cfg.demos.n_episodes = 4
    plain = make_run(plain_cfg, tmp_path / "p", decoder)
    with pytest.raises(CheckpointError, match="algo.prior"):
        load(plain, tmp_path / "run" / "checkpoint.pt")


def test_resume_with_the_standard_prior_continues_the_run(tmp_path):
    cfg = _cfg(steps=96)
    cfg.algo.prior.kind, cfg.algo.prior.target_kl = "standard", 2.0
    first = _train(cfg, tmp_path / "run")
    longer = _cfg(steps=192)
    longer.algo.prior.kind, longer.algo.prior.target_kl = "standard", 2.0
    second = _train(longer, tmp_path / "run")
    assert second["resumed"] == 1 and second["policy_steps"] > first["policy_steps"]
    logs = (tmp_path / "run" / "logs").rglob("*.csv")
    assert any("kl_prior" in p.name or "kl_prior" in p.read_text() for p in logs)


def test_resume_with_another_decoder_is_refused_by_name(tmp_path):
    from easrl.decoders import RawChunkDecoder
    from easrl.train.decoder_builder import identified

    first = _decoder()
    train(make_run(_cfg(), tmp_path / "run", first, identified(first, {"kind": "raw_chunk"})))
    other = RawChunkDecoder(action_dim=2, chunk_length=3)
    other.register_buffer("marker", torch.ones(1))  # other weights, same action space
    info = identified(other, {"kind": "raw_chunk", "path": str(tmp_path / "other.pt")})
    with pytest.raises(CheckpointError, match=r"trained with the decoder .*other\.pt"):
        train(make_run(_cfg(steps=192), tmp_path / "run", other, info))
    same = identified(_decoder(), {"kind": "raw_chunk"})
    assert train(make_run(_cfg(steps=192), tmp_path / "run", _decoder(), same))["resumed"] == 1
