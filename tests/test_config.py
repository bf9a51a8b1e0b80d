"""Hydra configs: composition, groups, and clear errors for typos, wrong types, unknown envs."""

import os
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf.errors import ConfigAttributeError, ValidationError

from easrl.config import ACTION_SPACE_KINDS, hydra_schema, register_configs
from easrl.config_validation import validate
from easrl.errors import UnknownEnvError

CONF = str(Path(__file__).resolve().parents[1] / "conf")
register_configs()


def _compose(*overrides, with_hydra=False):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(
            config_name="config", overrides=list(overrides), return_hydra_config=with_hydra
        )


def test_default_config_composes_and_validates():
    cfg = _compose()
    assert cfg.env.name == "FetchReach" and cfg.algo.name == "sac"
    assert cfg.action_space.kind == "latent" and cfg.decoder.kind == "favae"
    assert cfg.logger.wandb and cfg.logger.mode == "offline"
    validate(cfg)


@pytest.mark.parametrize("space", [k for k in ACTION_SPACE_KINDS])
def test_every_action_space_composes(space):
    cfg = _compose(f"action_space={space}", "algo=ppo", "env=ContinuousWorld-DownOnly")
    assert cfg.action_space.kind == space
    if space in ("vae", "fixed_vae", "segment_library"):
        assert cfg.decoder.kind == space  # the action space selects its decoder
    validate(cfg)


def test_typo_in_key_fails_with_hydra_message():
    with pytest.raises(ConfigCompositionException) as err:
        _compose("algo.lrr=1e-3")
    assert "lrr" in str(err.value.__cause__) or "lrr" in str(err.value)
    with pytest.raises(ConfigCompositionException):
        _compose("total_env_step=10")


def test_wrong_type_fails_with_hydra_message():
    with pytest.raises(ConfigCompositionException) as err:
        _compose("algo.lr=fast")
    cause = err.value.__cause__
    assert isinstance(cause, ValidationError) and "Float" in str(cause)
    with pytest.raises(ConfigCompositionException):
        _compose("total_env_steps=1.5")


def test_unknown_env_lists_the_options():
    with pytest.raises(MissingConfigException) as err:
        _compose("env=FetchRech")
    assert "FetchReach" in str(err.value)


def test_validate_catches_bad_values_with_a_fix():
    cfg = _compose("env.name=FetchReachh")
    with pytest.raises(UnknownEnvError, match="Did you mean 'FetchReach'"):
        validate(cfg)
    cfg = _compose("action_space.kind=latentt")
    with pytest.raises(ValueError, match="action_space.kind"):
        validate(cfg)


def test_time_penalty_reaches_continuous_world_and_is_refused_on_fetch():
    from easrl.train.builders import make_env as build_env

    cfg = _compose(
        "env=ContinuousWorld-DownOnly",
        "action_space=primitive",
        "algo=ppo",
        "env.time_penalty=0.25",
    )
    validate(cfg)
    assert build_env(cfg, None, num_envs=2, seed=0).base_env.time_penalty == 0.25
    with pytest.raises(ValueError, match="env.time_penalty=1.0 is a ContinuousWorld setting"):
        validate(_compose("env.time_penalty=1"))
    with pytest.raises(ValueError, match="finite number >= 0"):
        validate(_compose("env=ContinuousWorld-DownOnly", "env.time_penalty=-1"))


def test_schema_rejects_unknown_keys_in_structured_dataclass():
    from omegaconf import OmegaConf

    cfg = OmegaConf.structured(hydra_schema())
    with pytest.raises(ConfigAttributeError):
        cfg.sed = 1


def _script_help(script: str) -> str:
    """``python scripts/<script> --help`` run as a user would, from the repository root."""
    import subprocess
    import sys

    root = Path(CONF).parent
    env = {**os.environ, "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    out = subprocess.run(
        [sys.executable, f"scripts/{script}", "--help"],
        capture_output=True,
        text=True,
        cwd=root,
        timeout=120,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


def _help_groups(text: str) -> list[tuple[str, str]]:
    """``(group, options)`` of each line of a help text's "Config groups" section."""
    if "== Config groups" not in text:
        return []
    section = text.split("== Config groups")[1].split("\n", 1)[1].split("==")[0]
    return [tuple(line.split(": ", 1)) for line in section.splitlines() if ": " in line]


@pytest.fixture(scope="module")
def train_help() -> str:
    return _script_help("train.py")


def test_help_lists_groups(train_help):
    for word in ("action_space:", "algo:", "decoder:", "env:", "logger:", "total_env_steps"):
        assert word in train_help


def test_train_help_shows_only_choices_resolved_and_the_launchers(train_help):
    groups = {name: options.strip().split(", ") for name, options in _help_groups(train_help)}
    # every listed option is a real choice: a YAML file of the group (no schema nodes)
    conf = Path(CONF)
    for group in ("action_space", "algo", "decoder", "env", "logger", "experiment"):
        assert groups[group] == sorted(p.stem for p in (conf / group).glob("*.yaml")), group
    assert "base_" not in train_help and "schema_" not in train_help
    # values are resolved: no interpolation is printed
    assert "${" not in train_help
    artifacts = os.environ.get("EASRL_ARTIFACTS", "artifacts")
    assert f"\nartifacts_dir: {artifacts}\n" in train_help
    assert "utd_ratio: 2.0" in train_help  # algo.schedule.utd_ratio follows action_space.utd_ratio
    # the launchers: ours and Hydra's built-in one
    launchers = groups["hydra/launcher (with -m)"]
    for name in ["basic", *(p.stem for p in (conf / "hydra" / "launcher").glob("*.yaml"))]:
        assert name in launchers, name


@pytest.mark.parametrize(
    "script, groups",
    [
        ("collect_demos.py", ["env"]),
        ("segment.py", ["decoder"]),
        ("fit_decoder.py", ["decoder"]),
        ("evaluate.py", []),
    ],
)
def test_script_help_lists_its_own_groups_resolved(script, groups):
    text = _script_help(script)
    assert "${" not in text and "base_" not in text
    assert [name for name, _ in _help_groups(text)] == groups
    for group in groups:
        options = sorted(p.stem for p in (Path(CONF) / group).glob("*.yaml"))
        assert f"{group}: {', '.join(options)}" in text


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["algo.gamma=1.5"], r"algo\.gamma=1\.5 must be > 0 and <= 1"),
        (["algo.gamma=0"], r"algo\.gamma=0\.0 must be > 0"),
        (["eval_every=-1"], r"eval_every=-1 must be >= 0 \(0: only at the end\)"),
        (["checkpoint_every=-1"], r"checkpoint_every=-1 must be >= 0"),
        (["her=true", "algo=ppo"], r"her=true needs algo=sac"),
        (["her=true", "env=ContinuousWorld-DownOnly"], r"her=true needs a goal-conditioned Fetch"),
        (["eval_episodes=0"], r"eval_episodes=0 must be >= 1"),
        (["seed=-1"], r"seed=-1 must be >= 0 and <= 4294967295"),
        (["seed=4294967296"], r"seed=4294967296 must be >= 0 and <= 4294967295"),
        (["demos.seed=-3"], r"demos\.seed=-3 must be >= 0"),
        (["demos.n_episodes=0"], r"demos\.n_episodes=0 must be >= 1"),
        (["algo=ppo", "algo.minibatch_size=0"], r"algo\.minibatch_size=0 must be >= 1"),
        (["algo=ppo", "algo.epochs=0"], r"algo\.epochs=0 must be >= 1"),
        (["algo.lr=-1e-3"], r"algo\.lr=-0\.001 must be > 0"),
        (["algo.batch_size=0"], r"algo\.batch_size=0 must be >= 1"),
        (["algo.tau=2"], r"algo\.tau=2\.0 must be > 0 and <= 1"),
        (["algo.target_entropy=lots"], r"algo\.target_entropy='lots' must be 'auto' or a number"),
        (["threads=0"], r"threads=0 must be >= 1 \(torch threads\)"),
        (["device=tpu"], r"device='tpu' is not a torch device; use device=cpu"),
        (["algo.schedule.actor_every=0"], r"algo\.schedule\.actor_every=0 must be >= 1"),
        (["env.num_envs=0"], r"env\.num_envs=0 must be >= 1"),
        (["action_space.latent_low=3"], r"latent_low=3\.0 must be < latent_high=3\.0"),
        (["decoder.model.lr=abc"], r"decoder\.model\.lr='abc' must be float"),
        (["decoder.model.epochs=1.5"], r"decoder\.model\.epochs=1\.5 must be int"),
        (["+decoder.model.lrr=1"], r"decoder\.model\.lrr is not a setting"),
        (["decoder.model.kernel_size=4"], r"decoder\.model: .*kernel_size must be odd"),
        (["decoder.max_length=0"], r"decoder\.max_length=0 must be a whole number >= 1"),
        (["action_space.decoder_path=nope.pt"], r"decoder_path='nope\.pt' is not a file"),
        (["action_space.min_macro_length=0"], r"action_space\.min_macro_length=0 must be >= 1"),
        (
            ["action_space=primitive", "action_space.min_macro_length=3"],
            r"min_macro_length=3 floors decoded macro actions and action_space=primitive",
        ),
    ],
)
def test_validate_names_the_key_and_the_fix(overrides, message):
    from easrl.errors import ConfigError

    with pytest.raises(ConfigError, match=message) as err:
        validate(_compose(*overrides))
    assert "\n" not in str(err.value)


def _read_only_dir(tmp_path: Path) -> Path:
    """A folder this process cannot write: a chmod'ed one, or for root a sysfs path."""
    if os.geteuid() == 0:
        return Path("/sys/easrl-read-only-test")
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    return folder


def test_read_only_artifacts_folder_is_refused_before_any_work(tmp_path):
    from easrl.errors import NotWritableError

    folder = _read_only_dir(tmp_path) / "artifacts"
    with pytest.raises(
        NotWritableError, match=r"artifacts folder \(artifacts_dir\) .* not writable"
    ):
        validate(_compose(f"artifacts_dir={folder}"))
    assert not folder.exists()
    validate(_compose(f"artifacts_dir={tmp_path / 'new' / 'artifacts'}"))
    assert not (tmp_path / "new").exists(), "validate must not create folders"


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA GPU")
def test_device_cuda_without_a_gpu_is_one_line_naming_the_fix():
    from easrl.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^device='cuda' but torch finds no CUDA GPU.*=cpu$"):
        validate(_compose("device=cuda"))


@pytest.mark.parametrize(
    "overrides, schedule",
    [
        ((), ("decisions", 2.0)),  # latent SAC: 2 updates per macro action
        (("action_space=primitive",), ("env_steps", 1.0)),  # SAC+HER: 1 per env step
        (("action_space=vae",), ("env_steps", 1.0)),
        (("algo.schedule.utd_ratio=4",), ("decisions", 4.0)),  # the algo keys still override
        (("experiment=paper_fetch",), ("env_steps", 1.0)),  # pinned: its results' schedule
        (("experiment=paper_search_sac",), ("env_steps", 1.0)),
        (("experiment=fetch_pick_and_place_prior",), ("decisions", 1.0)),
        (
            (
                "experiment=fetch_pick_and_place_prior",
                "action_space=primitive",
                "algo.prior.kind=none",
                "action_space.min_macro_length=1",
            ),
            ("env_steps", 1.0),
        ),
    ],
)
def test_the_action_space_picks_the_sac_update_schedule(overrides, schedule):
    cfg = _compose(*overrides)
    assert (cfg.algo.schedule.utd_basis, float(cfg.algo.schedule.utd_ratio)) == schedule
    validate(cfg)


def test_the_fetch_presets_multirun_sweeps_the_three_prior_arms_on_the_three_seeds():
    """``-m experiment=fetch_pick_and_place_prior`` reruns experiment 9's prior comparison:
    every arm of ``algo.prior`` on the paper's three Fetch seeds, everything else the preset's."""
    cfg = _compose("experiment=fetch_pick_and_place_prior", with_hydra=True)
    params = cfg.hydra.sweeper.params
    assert str(params["algo.prior.kind"]).split(",") == ["none", "standard", "learned"]
    assert str(params["seed"]).split(",") == ["894492", "101745", "828267"]
    assert cfg.algo.prior.kind == "learned"  # a single run is the preset's own arm


def test_the_fetch_presets_sac_her_baseline_is_plain_sac_her_on_the_same_run_settings():
    """``experiment=fetch_pick_and_place_her`` is the Fetch preset on primitive actions with
    plain SAC (entropy bonus in the TD target, no prior, no alpha cap, no macro floor): the
    SAC+HER of experiment 9 (no demo replay), whatever latent-only settings the preset itself
    carries."""
    her = _compose("experiment=fetch_pick_and_place_her")
    latent = _compose("experiment=fetch_pick_and_place_prior")
    validate(her)
    assert her.action_space.kind == "primitive" and her.action_space.min_macro_length == 1
    assert (
        her.algo.prior.kind == "none"
        and her.algo.prior.max_alpha is None
        and her.algo.critic.kl_in_target
    )
    # the latent preset replays the demos in half of each batch; its baseline is plain SAC+HER
    assert float(latent.algo.demos.fraction) == 0.5 and float(her.algo.demos.fraction) == 0.0
    # ... and clones the demo's steps (Q-filtered BC); the baseline clones nothing
    assert (float(latent.algo.demos.bc_weight), latent.algo.demos.bc_target) == (1.0, "steps")
    assert (float(her.algo.demos.bc_weight), her.algo.demos.bc_target) == (0.0, "window")
    assert (her.algo.schedule.utd_basis, float(her.algo.schedule.utd_ratio)) == ("env_steps", 1.0)
    for key in ("total_env_steps", "eval_every", "eval_episodes", "her", "her_k", "env"):
        assert her[key] == latent[key], key
    for key in ("lr", "gamma", "tau", "batch_size", "hidden", "alpha_init"):
        assert her.algo[key] == latent.algo[key], key


def test_the_wallgap_preset_is_ppo_at_the_tasks_horizon_and_its_sac_arms_have_their_own():
    """experiment=paper_search is PPO with the discount and reward scale the WallGap probes
    chose (docs/wallgap.md); its SAC arms are experiment=paper_search_sac, same discount."""
    ppo = _compose("experiment=paper_search", with_hydra=True)
    assert (ppo.algo.name, ppo.algo.gamma, ppo.algo.reward_scale) == ("ppo", 0.999, 0.01)
    assert ppo.algo.prior.kind == "none" and ppo.algo.prior.coef == 0.001  # the prior arm's weight
    assert "algo" not in ppo.hydra.sweeper.params
    validate(ppo)
    sac = _compose("experiment=paper_search_sac")
    assert (sac.algo.name, sac.algo.gamma, sac.env.name) == ("sac", 0.999, ppo.env.name)
    validate(sac)
    with pytest.raises(ConfigCompositionException, match="reward_scale"):
        _compose("experiment=paper_search", "algo=sac")


def test_the_search_ladder_scales_ppos_rewards_for_the_critic():
    """The ladder's latent arms learn the +200 goal in units of 100 (docs/wallgap.md)."""
    cfg = _compose("experiment=search_ladder")
    assert (cfg.algo.name, cfg.algo.reward_scale, cfg.algo.gamma) == ("ppo", 0.01, 0.99)
    validate(cfg)


def test_resume_ignores_the_settings_of_a_prior_both_runs_have_off():
    from dataclasses import asdict

    from easrl.config import PPOConfig, PPOPriorConfig, TrainConfig, config_differences

    def plain(kind, coef):
        return asdict(TrainConfig(algo=PPOConfig(prior=PPOPriorConfig(kind=kind, coef=coef))))

    assert config_differences(plain("none", 0.01), plain("none", 0.001)) == []
    assert config_differences(plain("learned", 0.01), plain("learned", 0.001)) == [
        "algo.prior.coef: 0.01 -> 0.001"
    ]
    assert config_differences(plain("none", 0.01), plain("learned", 0.01)) == [
        "algo.prior.kind: 'none' -> 'learned'"
    ]


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("decoder.segmentation.window=x", "decoder.segmentation.window=x"),
        ("decoder.segmentation.windw=3", "decoder.segmentation.windw"),
    ],
)
def test_the_segmentation_block_is_typed_by_its_schema(override, message):
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    with pytest.raises((HydraException, OmegaConfBaseException), match=message):
        _compose(override)
    # the heuristics the YAML leaves out take SegmentationConfig's defaults
    from easrl.demos.segmentation import SegmentationConfig

    block = _compose().decoder.segmentation
    assert block.settle_radius == SegmentationConfig.settle_radius and block.min_distance is None
