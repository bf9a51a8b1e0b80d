"""Short real runs: each algorithm x action space on ContinuousWorld and FetchReach, logs,
metrics, the cached decoder pipeline, and a multirun with a crashing job."""

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from config_helpers import ppo_config, sac_config

from easrl.config import (
    ActionSpaceConfig,
    EnvConfig,
    LoggerConfig,
    TrainConfig,
)
from easrl.decoders.base import save_decoder
from easrl.train.run import run_from_config

ROOT = Path(__file__).resolve().parents[2]
LEARNED = ("latent", "vae", "fixed_vae", "segment_library")
TINY_DECODER = {
    "segmentation": {"epochs": 2, "max_updates": 20, "window": 4, "n_features": 2, "hidden": 8},
    "model": {
        "units": [2, 1, 1],
        "channels": 8,
        "hidden": 16,
        "epochs": 2,
        "batch_size": 16,
        "capacity": None,
        "log_every": 1,
    },
    "max_length": 12,
    "window": 6,
    "max_segments": 8,
    "val_fraction": 0.0,
}


def _episodes(action_dim, n=6, T=40, seed=0):
    g = torch.Generator().manual_seed(seed)
    eps = []
    for _ in range(n):
        cuts = sorted(torch.randint(5, T - 5, (3,), generator=g).tolist())
        ep = torch.empty(T, action_dim)
        for a, b in zip([0, *cuts], [*cuts, T]):
            ep[a:b] = torch.rand(action_dim, generator=g) * 2 - 1
        eps.append(ep)
    return eps


@pytest.fixture(scope="module")
def tiny_decoders(tmp_path_factory):
    """A tiny decoder of every learned kind for 2-D (ContinuousWorld) and 4-D (Fetch) actions."""
    from easrl.decoders.build import build_decoder_from_demos

    out = {}
    root = tmp_path_factory.mktemp("decoders")
    for dim in (2, 4):
        for kind in LEARNED:
            dec, _ = build_decoder_from_demos(
                _episodes(dim),
                kind="favae" if kind == "latent" else kind,
                progress=False,
                **TINY_DECODER,
            )
            path = root / f"{kind}-{dim}.pt"
            save_decoder(dec, path)
            out[kind, dim] = str(path)
    return out


def _cfg(env, algo, space, tmp, decoder_path=None, steps=120, **kw):
    fetch = env.startswith("Fetch")
    env_cfg = EnvConfig(
        name=env,
        max_episode_steps=20 if fetch else 60,
        sparse=fetch,
        goal_conditioned=fetch,
        demo_env="FetchPickAndPlace" if fetch else env,
        num_envs=1 if fetch else 4,
    )
    algo_cfg = (
        sac_config(
            hidden=[16], batch_size=16, init_random_frames=8, frames_per_batch=8, buffer_size=2000
        )
        if algo == "sac"
        else ppo_config(hidden=[16], frames_per_batch=32, minibatch_size=16, epochs=1)
    )
    space_cfg = ActionSpaceConfig(
        name=space, kind=space, decoder_path=decoder_path, chunk_length=3, max_repeat=4
    )
    return TrainConfig(
        env=env_cfg,
        algo=algo_cfg,
        action_space=space_cfg,
        logger=LoggerConfig(wandb=False),
        total_env_steps=steps,
        eval_every=steps // 2,
        eval_episodes=2,
        checkpoint_every=steps // 2,
        progress=False,
        plot=False,
        artifacts_dir=str(tmp / "artifacts"),
        **kw,
    )


SPACES = (
    "latent",
    "primitive",
    "action_repeat",
    "raw_chunk",
    "segment_library",
    "vae",
    "fixed_vae",
)


def _check_run(summary, run_dir, cfg):
    assert summary["status"] == "ok", summary.get("traceback")
    assert summary["env_steps"] >= cfg.total_env_steps
    assert 0.0 <= summary["success_rate"] <= 1.0
    metrics = json.loads((Path(run_dir) / "metrics.json").read_text())
    assert metrics["env_steps"] == summary["env_steps"]
    csvs = list((Path(run_dir) / "logs").rglob("*.csv"))
    assert any("eval" in str(p) and "success_rate" in p.name for p in csvs)
    assert (Path(run_dir) / "checkpoint.pt").is_file()
    if cfg.action_space.kind != "primitive":
        assert summary["macro_length_mean"] >= 1.0


@pytest.mark.parametrize("algo", ["sac", "ppo"])
@pytest.mark.parametrize("space", SPACES)
def test_continuous_world_runs(algo, space, tiny_decoders, tmp_path):
    path = tiny_decoders[space, 2] if space in LEARNED else None
    cfg = _cfg("ContinuousWorld-DownOnly", algo, space, tmp_path, path, steps=120)
    summary = run_from_config(cfg, tmp_path / "run")
    _check_run(summary, tmp_path / "run", cfg)


@pytest.mark.parametrize(
    ("algo", "space"),
    [
        ("sac", "latent"),
        ("sac", "primitive"),
        ("sac", "action_repeat"),
        ("sac", "raw_chunk"),
        ("sac", "vae"),
        ("sac", "fixed_vae"),
        ("sac", "segment_library"),
        ("ppo", "latent"),
        ("ppo", "primitive"),
    ],
)
def test_fetch_reach_runs_with_her(algo, space, tiny_decoders, tmp_path):
    path = tiny_decoders[space, 4] if space in LEARNED else None
    cfg = _cfg("FetchReach", algo, space, tmp_path, path, steps=40)
    summary = run_from_config(cfg, tmp_path / "run")
    _check_run(summary, tmp_path / "run", cfg)


def test_min_macro_length_floors_every_macro_the_run_executes(tiny_decoders, tmp_path):
    """``action_space.min_macro_length`` reaches the env's transform and the critic's
    macro features; every executed macro is at least that long unless an episode ended."""
    from easrl.decoders.base import load_decoder
    from easrl.train.builders import make_run

    path = tiny_decoders["latent", 2]
    floor = load_decoder(path).max_length
    cfg = _cfg("ContinuousWorld-DownOnly", "sac", "latent", tmp_path, path, steps=96)
    cfg.action_space.min_macro_length = floor
    summary = run_from_config(cfg, tmp_path / "run")
    _check_run(summary, tmp_path / "run", cfg)
    run = make_run(cfg, tmp_path / "parts", decoder=load_decoder(path))
    z = torch.rand(16, run.decoder.latent_dim) * 6 - 3
    assert run.decoder.min_length == floor
    assert bool((run.decoder.decode_with_mask(z)[1].sum(-1) == floor).all())  # the critic's view
    td = run.env.reset()
    for _ in range(6):
        td = run.env.step(run.env.rand_action(td))
        k, ended = td["next", "chunk_length"].squeeze(-1), td["next", "done"].squeeze(-1)
        assert bool(((k == floor) | ended).all()), k.tolist()
        td = run.env.step_mdp(td)
        if bool(ended.any()):
            td = run.env.reset()
    cfg.action_space.min_macro_length = floor + 1
    too_long = rf"min_macro_length={floor + 1} exceeds .* \[1, {floor}\]"
    with pytest.raises(ValueError, match=too_long):
        make_run(cfg, tmp_path / "too-long", decoder=load_decoder(path))


def test_smdp_flag_changes_the_targets(tiny_decoders, tmp_path):
    from easrl.decoders.base import load_decoder
    from easrl.train.builders import make_run

    dec = load_decoder(tiny_decoders["latent", 2])
    cfg = _cfg("ContinuousWorld-DownOnly", "sac", "latent", tmp_path)
    run = make_run(cfg, tmp_path / "a", decoder=dec)
    assert run.agent.loss.value_estimator.tensor_keys.steps_to_next_obs == (
        "next",
        "chunk_length",
    )
    cfg.action_space.smdp = False
    run = make_run(cfg, tmp_path / "b", decoder=dec)
    assert run.agent.loss.value_estimator.tensor_keys.steps_to_next_obs != (
        "next",
        "chunk_length",
    )


def test_pipeline_builds_once_then_reuses(tmp_path):
    """Demos -> segmentation -> FAVAE with tiny settings, cached by config hash."""
    from easrl.decoders.build import ensure_decoder

    dec_cfg = {"kind": "favae", **TINY_DECODER}
    dec, info = ensure_decoder(dec_cfg, "FetchPickAndPlace", 3, 0, tmp_path, progress=False)
    assert not info["cached"] and Path(info["path"]).is_file() and dec.action_dim == 4
    assert (Path(info["demos"]) / "meta.json").is_file()
    dec2, info2 = ensure_decoder(dec_cfg, "FetchPickAndPlace", 3, 0, tmp_path, progress=False)
    assert info2["cached"] and info2["path"] == info["path"]
    for a, b in zip(dec.state_dict().values(), dec2.state_dict().values()):
        assert torch.equal(a, b)
    # a changed setting is a different artifact
    _, info3 = ensure_decoder(
        {**dec_cfg, "max_length": 10}, "FetchPickAndPlace", 3, 0, tmp_path, progress=False
    )
    assert info3["path"] != info["path"]


def test_pipeline_default_units_share_the_cached_decoder(tmp_path):
    """``units: null`` and the paper's default units written out are one artifact."""
    from easrl.decoders.build import ensure_decoder
    from easrl.decoders.favae import default_units

    implicit = {"kind": "favae", **TINY_DECODER, "model": {**TINY_DECODER["model"], "units": None}}
    dec, info = ensure_decoder(
        implicit, "FetchPickAndPlace", 3, 0, tmp_path, progress=False, action_dim=4
    )
    assert not info["cached"] and dec.model.units == default_units(4)
    explicit = {**implicit, "model": {**implicit["model"], "units": default_units(4)}}
    _, info2 = ensure_decoder(explicit, "FetchPickAndPlace", 3, 0, tmp_path, progress=False)
    assert info2["cached"] and info2["path"] == info["path"]


def test_crashing_run_writes_its_error(tmp_path):
    cfg = _cfg("ContinuousWorld-DownOnly", "sac", "latent", tmp_path, str(tmp_path / "nope.pt"))
    summary = run_from_config(cfg, tmp_path / "run", catch_errors=True)
    assert summary["status"] == "error" and "nope.pt' is not a file" in summary["error"]
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["status"] == "error"


def _train_cli(*args, cwd, timeout=600):
    env = {
        **os.environ,
        "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "WANDB_MODE": "disabled",
    }
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


TINY_CLI = [
    "env=ContinuousWorld-DownOnly",
    "action_space=primitive",
    "logger=csv",
    "env.max_episode_steps=40",
    "env.num_envs=2",
    "algo.hidden=[16]",
    "eval_episodes=2",
    "eval_every=0",
    "checkpoint_every=0",
    "plot=false",
    "progress=false",
]


def test_multirun_survives_a_crashing_job_and_exits_non_zero(tmp_path):
    """The other jobs finish; the sweep lists the failed ones and exits 1."""
    out = _train_cli(
        "-m",
        *TINY_CLI,
        "algo=sac,ppo",
        "total_env_steps=80,-1",
        "algo.frames_per_batch=16",
        f"hydra.sweep.dir={tmp_path}/sweep",
        cwd=tmp_path,
    )
    assert out.returncode == 1, out.stderr[-3000:]
    assert "2 run(s) of the sweep failed" in out.stderr.strip().splitlines()[-1]
    metrics = sorted((tmp_path / "sweep").glob("*/metrics.json"))
    assert len(metrics) == 4
    status = [json.loads(p.read_text())["status"] for p in metrics]
    assert status.count("ok") == 2 and status.count("error") == 2


@pytest.mark.slow
def test_submitit_local_launcher(tmp_path):
    out = _train_cli(
        "-m",
        "hydra/launcher=local_submitit",
        *TINY_CLI,
        "algo=sac",
        "seed=0,1",
        "total_env_steps=80",
        "algo.frames_per_batch=16",
        f"hydra.sweep.dir={tmp_path}/sweep",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    metrics = sorted((tmp_path / "sweep").glob("*/metrics.json"))
    assert [json.loads(p.read_text())["status"] for p in metrics] == ["ok", "ok"]


def test_sac_updates_start_before_a_full_batch(tmp_path):
    """Long macro actions give few transitions: SAC must not wait for a full batch."""
    cfg = _cfg("ContinuousWorld-DownOnly", "sac", "raw_chunk", tmp_path, steps=300)
    cfg.action_space.chunk_length = 10
    cfg.algo.batch_size = 256  # more than the ~30 transitions this budget yields
    summary = run_from_config(cfg, tmp_path / "run")
    assert summary["policy_steps"] < 256 and summary["updates"] > 0


def test_fetch_sac_clips_targets_to_the_return_range(tiny_decoders, tmp_path):
    from easrl.decoders.base import load_decoder
    from easrl.train.builders import make_run
    from easrl.train.choices import RunChoices

    def value_bounds(cfg):
        return RunChoices.resolve(cfg).value_bounds

    cfg = _cfg("FetchReach", "sac", "latent", tmp_path, tiny_decoders["latent", 4])
    assert value_bounds(cfg) is None  # off unless asked for
    cfg.algo.critic.clip_targets = True
    gamma = float(cfg.algo.gamma)
    assert value_bounds(cfg) == pytest.approx((-1.0 / (1.0 - gamma), 0.0))
    run = make_run(cfg, tmp_path / "a", decoder=load_decoder(tiny_decoders["latent", 4]))
    assert run.agent.loss.value_bounds == value_bounds(cfg)
    cfg.env.sparse = False
    assert value_bounds(cfg) == (None, 0.0)
    cw = _cfg("ContinuousWorld-DownOnly", "sac", "latent", tmp_path)
    cw.algo.critic.clip_targets = True
    assert value_bounds(cw) is None


def test_critic_input_auto_resolves_per_task(tiny_decoders, tmp_path):
    from easrl.decoders.base import load_decoder
    from easrl.train.builders import make_run
    from easrl.train.choices import RunChoices

    def critic_input(cfg, decoder):
        if decoder is None:
            cfg = copy.deepcopy(cfg)
            cfg.action_space.kind = "primitive"
        return RunChoices.resolve(cfg).critic_input

    dec = load_decoder(tiny_decoders["latent", 4])
    fetch = _cfg("FetchReach", "sac", "latent", tmp_path, tiny_decoders["latent", 4])
    assert critic_input(fetch, dec) == "macro"  # position-controlled: score z by its macro
    assert critic_input(fetch, None) == "latent"  # primitive actions: the action itself
    cw = _cfg("ContinuousWorld-DownOnly", "sac", "latent", tmp_path)
    assert critic_input(cw, dec) == "latent"
    cw.env.position_control = True
    assert critic_input(cw, dec) == "macro"
    sub_macro = make_run(fetch, tmp_path / "a", decoder=dec).relabel.sub_macro
    assert sub_macro is not None and sub_macro.samples == 8
    fetch.algo.critic.input = "latent+macro"  # z too: pieces have no z, so no sub-macro data
    assert make_run(fetch, tmp_path / "b", decoder=dec).relabel.sub_macro is None


@pytest.mark.parametrize("critic", ["macro", "latent+macro"])
def test_continuous_world_runs_with_macro_critics(critic, tiny_decoders, tmp_path):
    cfg = _cfg("ContinuousWorld-DownOnly", "sac", "latent", tmp_path, tiny_decoders["latent", 2])
    cfg.algo.critic.input = critic
    summary = run_from_config(cfg, tmp_path / "run")
    _check_run(summary, tmp_path / "run", cfg)


def test_fetch_reach_runs_with_a_latent_critic(tiny_decoders, tmp_path):
    cfg = _cfg("FetchReach", "sac", "latent", tmp_path, tiny_decoders["latent", 4], steps=40)
    cfg.algo.critic.input = "latent"
    summary = run_from_config(cfg, tmp_path / "run")
    _check_run(summary, tmp_path / "run", cfg)


def test_unknown_critic_input_is_a_clear_error(tmp_path):
    cfg = _cfg("FetchReach", "sac", "primitive", tmp_path)
    cfg.algo.critic.input = "macros"
    with pytest.raises(ValueError, match="critic.input='macros' is unknown; pick one of auto"):
        run_from_config(cfg, tmp_path / "run")
