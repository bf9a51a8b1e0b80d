"""Hydra configs: composition, groups, and clear errors for typos, wrong types, unknown envs."""

import os
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf.errors import ConfigAttributeError, ValidationError

from easrl.config import ACTION_SPACE_KINDS, TrainConfig, register_configs, validate
from easrl.errors import UnknownEnvError

CONF = str(Path(__file__).resolve().parents[1] / "conf")
register_configs()


def _compose(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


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
    from easrl.train.trainer import build_env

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

    cfg = OmegaConf.structured(TrainConfig)
    with pytest.raises(ConfigAttributeError):
        cfg.sed = 1


def test_help_lists_groups(capsys):
    import subprocess
    import sys

    root = Path(CONF).parent
    env = {**os.environ, "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    out = subprocess.run(
        [sys.executable, "scripts/train.py", "--help"],
        capture_output=True,
        text=True,
        cwd=root,
        timeout=120,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    for word in ("action_space:", "algo:", "decoder:", "env:", "logger:", "total_env_steps"):
        assert word in out.stdout
