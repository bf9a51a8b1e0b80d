"""The loop's parts: builders, a run rebuilt from its checkpoint, reproducibility, the
evaluation script."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tiny_runs import tiny_decoder, tiny_ppo_config, tiny_sac_config

from easrl.errors import CheckpointError
from easrl.train.builders import make_collector, make_run
from easrl.train.checkpointing import restore_run, save, state_dict
from easrl.train.loop import train
from easrl.train.progress import Progress

ROOT = Path(__file__).resolve().parents[2]


def test_the_same_seed_gives_the_same_run(tmp_path):
    """Every number of the summary (each evaluation row too) repeats with the seed."""
    keys = ("history", "success_rate", "return_mean", "env_steps", "policy_steps", "updates")
    runs = [train(make_run(tiny_sac_config(), tmp_path / name, tiny_decoder())) for name in "ab"]
    assert [runs[0][k] for k in keys] == [runs[1][k] for k in keys]
    assert runs[0]["updates"] > 0
    other = train(make_run(tiny_sac_config(seed=1), tmp_path / "c", tiny_decoder()))
    assert other["history"] != runs[0]["history"]


def test_ppo_runs_through_the_same_loop(tmp_path):
    """On-policy: one update per batch, no replay buffer, no relabelling state saved."""
    run = make_run(tiny_ppo_config(), tmp_path / "run")
    summary = train(run)
    assert run.replay is None
    assert summary["updates"] == summary["policy_steps"] // 16 == 3
    assert [row["env_steps"] for row in summary["history"]] == [16, 32, 48]
    ckpt = state_dict(run)
    assert not {"buffer", "her_rng", "sub_macro_rng"} & ckpt.keys()
    assert ckpt["format"] == "easrl.train/1"


def test_a_run_without_a_progress_bar_prints_one_status_line_per_evaluation(tmp_path, capsys):
    """Sweep presets turn the bar off; each evaluation then prints where the run is, its
    eval success, its rate and the time left, so a background run's log is not silent."""
    summary = train(make_run(tiny_ppo_config(), tmp_path / "run"))
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("[easrl.train]")]
    # evaluations at 16 and 32 (the final one at 48 is the run's summary)
    assert len(lines) == 2, lines
    for line, row in zip(lines, summary["history"], strict=False):
        assert line.startswith("[easrl.train] ContinuousWorld-DownOnly seed 0: ")
        assert f"{row['env_steps']}/48 env steps" in line
        assert f"eval success {row['eval/success_rate']:.2f}" in line
        assert "env steps/h" in line and "left" in line


def test_the_status_line_times_only_this_processes_steps():
    """A resumed run's rate counts the steps it ran, not the ones it restored."""
    from easrl.train.status_line import StatusLine

    line = StatusLine("FetchPush", 1, total=200_000, start_steps=100_000, start_time=0.0)
    text = line.format(110_000, {"success_rate": 0.25}, now=600.0)  # 10k in 10 minutes
    assert "110,000/200,000 env steps (55%)" in text and "eval success 0.25" in text
    assert "60,000 env steps/h" in text and "about 1 h 30 min left" in text
    assert "env steps/h" not in line.format(100_000, {}, now=0.0)  # nothing run yet


def test_collector_rounds_batches_and_random_steps_to_whole_batches(tmp_path):
    cfg = tiny_sac_config()
    cfg.algo.frames_per_batch, cfg.algo.schedule.init_random_frames = 7, 8  # two envs: 6 per batch
    run = make_run(cfg, tmp_path / "run", tiny_decoder())
    collector = make_collector(cfg, run.choices, run.env, run.agent.actor, Progress())
    try:
        assert next(iter(collector)).shape == (2, 3)  # 6 policy steps, 3 per env
        assert collector.init_random_frames == 12
    finally:
        collector.shutdown()
    resumed = Progress(policy_steps=12)
    collector = make_collector(cfg, run.choices, run.env, run.agent.actor, resumed)
    try:
        assert not collector.init_random_frames  # the random steps were taken before
    finally:
        collector.shutdown()


def _store_and_update(run, transitions, env_steps, decisions):
    """What the loop does with a relabelled batch: store it in replay, then update."""
    for part in transitions:
        run.replay.extend(part)
    return run.update(transitions, env_steps, decisions)


def _run_and_first_batch(cfg, tmp_path):
    """The built run of ``cfg`` and the first batch its collector gathers."""
    run = make_run(cfg, tmp_path / "run", tiny_decoder())
    collector = make_collector(cfg, run.choices, run.env, run.agent.actor, run.progress)
    try:
        return run, next(iter(collector))
    finally:
        collector.shutdown()


def test_sac_update_stores_everything_and_waits_for_the_random_steps(tmp_path):
    cfg = tiny_sac_config()
    cfg.algo.schedule.utd_ratio = 0.5
    run, batch = _run_and_first_batch(cfg, tmp_path)
    steps = int(batch["next", "chunk_length"].sum())
    run.progress.policy_steps = 0  # still taking random steps: store only
    assert _store_and_update(run, run.relabel(batch), steps, batch.numel()) == {}
    assert len(run.replay) == batch.numel() and run.progress.updates == 0
    run.progress.policy_steps = cfg.algo.schedule.init_random_frames
    _store_and_update(
        run, run.relabel(batch), steps, batch.numel()
    )  # 0.5 gradient steps per env step
    _store_and_update(run, run.relabel(batch), 1, 1)
    assert run.progress.updates == int(0.5 * steps + 0.5)
    assert run.progress.update_carry == pytest.approx((0.5 * steps + 0.5) % 1)


@pytest.mark.parametrize("basis", ["decisions", "transitions"])
def test_sac_update_schedule_counts_decisions_or_stored_transitions(tmp_path, basis):
    cfg = tiny_sac_config()
    cfg.algo.schedule.utd_basis = basis
    cfg.algo.batch_size = 4  # updates start with the first batch in the buffer
    run, batch = _run_and_first_batch(cfg, tmp_path)
    steps = int(batch["next", "chunk_length"].sum())
    assert steps > batch.numel()  # 3-step chunks: fewer decisions than env steps
    run.progress.policy_steps = cfg.algo.schedule.init_random_frames
    transitions = run.relabel(batch)
    _store_and_update(run, transitions, steps, batch.numel())
    stored = sum(int(part.shape[0]) for part in transitions)
    assert run.progress.updates == (batch.numel() if basis == "decisions" else stored)


def test_a_delayed_actor_steps_on_every_nth_update(tmp_path):
    cfg = tiny_sac_config()
    cfg.algo.schedule.actor_every = 3
    cfg.algo.batch_size = 4
    run, batch = _run_and_first_batch(cfg, tmp_path)
    run.progress.policy_steps = cfg.algo.schedule.init_random_frames
    steps = int(batch["next", "chunk_length"].sum())
    _store_and_update(run, run.relabel(batch), steps, batch.numel())
    updates = run.progress.updates
    assert updates == steps >= 4

    def adam_steps(name):
        state = run.agent.optimizers[name].state_dict()["state"]
        return int(next(iter(state.values()))["step"])

    assert adam_steps("critic") == updates
    assert adam_steps("actor") == adam_steps("alpha") == (updates + 2) // 3  # updates 0, 3, ...


def test_prior_init_fits_the_actor_to_the_prior_once_before_the_first_update(tmp_path):
    from easrl.agents.prior_kl import pre_tanh_kl

    cfg = tiny_sac_config()
    cfg.algo.prior.kind = "standard"
    cfg.algo.prior.init_steps = 200
    cfg.algo.batch_size = 4
    run, batch = _run_and_first_batch(cfg, tmp_path)
    run.progress.policy_steps = cfg.algo.schedule.init_random_frames
    transitions = run.relabel(batch)
    before = float(pre_tanh_kl(run.agent.actor.get_dist(batch)).mean())
    critic = [p.detach().clone() for p in run.agent.loss.qvalue_network_params.values(True, True)]
    # no update due yet: the actor is not touched
    assert _store_and_update(run, transitions, 0, 0) == {} and run.progress.updates == 0
    assert float(pre_tanh_kl(run.agent.actor.get_dist(batch)).mean()) == before
    stats = _store_and_update(
        run, [], 1, 1
    )  # the first gradient update: fitted first, then one step
    assert run.progress.updates == 1
    assert stats["train/prior_init_kl"] < before / 4
    after = list(run.agent.loss.qvalue_network_params.values(True, True))
    assert any(not torch.equal(b, p) for b, p in zip(critic, after))  # the update ran too
    later = _store_and_update(run, [], 3, 3)  # three updates: the last one logs the KL's parts
    assert "train/prior_init_kl" not in later  # fitted once only
    assert {"train/kl_prior", "train/prior_kl_hat", "train/prior_kl_analytic"} <= set(later)


def test_restore_run_rebuilds_the_trained_run(tmp_path):
    run = make_run(tiny_sac_config(), tmp_path / "run", tiny_decoder())
    summary = train(run)
    again = restore_run(tmp_path / "run")
    assert again.progress.env_steps == summary["env_steps"]
    assert again.progress.resumed == 1 and again.cfg.resume is False
    assert again.decoder.config() == tiny_decoder().config()  # the raw-chunk baseline, rebuilt
    weights, restored = run.agent.loss.state_dict(), again.agent.loss.state_dict()
    assert all(torch.equal(weights[k], restored[k]) for k in weights)
    assert len(again.replay) == len(run.replay) > 0


def test_restore_run_needs_the_decoder_path_of_a_learned_decoder(tmp_path):
    cfg = tiny_sac_config()
    cfg.action_space.kind = cfg.action_space.name = "latent"
    run = make_run(cfg, tmp_path / "run", tiny_decoder(), decoder_info={"kind": "favae"})
    save(run)
    with pytest.raises(CheckpointError, match="does not record its decoder path"):
        restore_run(tmp_path / "run")


def test_trainer_facade_keeps_the_old_names(tmp_path):
    from easrl.train.builders import make_env as build_env
    from easrl.train.trainer import Trainer

    summary = Trainer(tiny_sac_config(), tmp_path / "run", tiny_decoder()).train()
    trainer = Trainer.from_checkpoint(tmp_path / "run")
    assert trainer.state.env_steps == summary["env_steps"]
    assert trainer.cfg.algo.name == "sac" and len(trainer.agent.buffer) > 0
    assert trainer.env.batch_size == torch.Size([2]) and trainer.decoder is not None
    assert callable(build_env)


def _evaluate_cli(*args, cwd):
    env = {
        **os.environ,
        "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "WANDB_MODE": "disabled",
    }
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "evaluate.py"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_evaluate_script(tmp_path):
    """Evaluates a run folder as Hydra overrides, writes nothing, refuses 0 episodes."""
    train(make_run(tiny_ppo_config(), tmp_path / "run"))
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    out = _evaluate_cli("run=../run", "episodes=3", "seed=4", "progress=false", cwd=cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout[out.stdout.index("{") :])
    assert result["episodes"] == 3 and result["seed"] == 4 and result["env_steps_trained"] == 48
    assert 0.0 <= result["success_rate"] <= 1.0
    assert list(cwd.iterdir()) == []
    refused = _evaluate_cli("run=../run", "episodes=0", cwd=cwd)
    assert refused.returncode != 0
    assert refused.stderr.strip() == "error: episodes=0 evaluates nothing; pass episodes=N, N >= 1"
    missing = _evaluate_cli(cwd=cwd)
    assert missing.returncode != 0 and "pass run=PATH" in missing.stderr
    helped = _evaluate_cli("--help", cwd=cwd)
    assert helped.returncode == 0 and "episodes" in helped.stdout and "Examples" in helped.stdout
