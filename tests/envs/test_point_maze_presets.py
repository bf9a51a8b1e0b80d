"""The PointMaze experiment presets (issue 44's 5 arms) compose, validate and agree."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from easrl.config import register_configs
from easrl.config_validation import validate
from easrl.train.choices import RunChoices

CONF = str(Path(__file__).resolve().parents[2] / "conf")
ARMS = {  # preset: (algo, action space kind, prior, demo fraction, HER)
    "pointmaze_easrl_sac": ("sac", "latent", "learned", 0.5, True),
    "pointmaze_easrl_sac_prior_only": ("sac", "latent", "learned", 0.0, True),
    "pointmaze_sac_her": ("sac", "primitive", "none", 0.0, True),
    "pointmaze_sac_her_demos": ("sac", "primitive", "none", 0.5, True),
    "pointmaze_easrl_ppo": ("ppo", "latent", "learned", 0.0, False),
    "pointmaze_ppo": ("ppo", "primitive", "none", 0.0, False),
}
SEEDS = "894492,101745,828267,510316,277089"


def _compose(*overrides, sweep=False):
    register_configs()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=sweep)


@pytest.mark.parametrize("preset", sorted(ARMS))
def test_each_arm_composes_validates_and_resolves(preset):
    algo, kind, prior, fraction, her = ARMS[preset]
    cfg = _compose(f"experiment={preset}")
    validate(cfg)
    assert cfg.env.name == "PointMaze-Medium" and cfg.total_env_steps == 300_000
    assert cfg.eval_every == 10_000 and cfg.eval_episodes == 20
    assert list(cfg.decoder.model.units) == [8, 4, 2] and cfg.decoder.model.epochs == 500
    assert float(cfg.algo.gamma) == 0.99
    choices = RunChoices.resolve(cfg)
    assert (choices.algo, cfg.action_space.kind, choices.prior) == (algo, kind, prior)
    assert choices.demo_fraction == fraction
    assert (choices.algo == "sac" and choices.her) == her
    if algo == "sac":
        assert choices.value_bounds == (0.0, 1.0)  # sparse 0/1, episodes end at success
        # demo replay in a latent space needs the macro critic (and its sub-macro pieces)
        macro = kind == "latent" and fraction > 0
        assert choices.critic_input == ("macro" if macro else "latent")
        assert (choices.sub_macro_samples > 0) == macro
    sweep = _compose(f"experiment={preset}", sweep=True).hydra
    assert sweep.sweeper.params.seed == SEEDS
    assert preset in sweep.sweep.dir
    assert len(OmegaConf.to_container(sweep.sweeper.params)) == 1  # seeds only


def test_the_latent_arms_share_one_decoder():
    sac = _compose("experiment=pointmaze_easrl_sac")
    ppo = _compose("experiment=pointmaze_easrl_ppo")
    assert OmegaConf.to_container(sac.decoder) == OmegaConf.to_container(ppo.decoder)
    assert sac.demos == ppo.demos and sac.env.demo_env == ppo.env.demo_env


def test_large_is_one_override():
    cfg = _compose("experiment=pointmaze_easrl_sac", "env=PointMaze-Large")
    validate(cfg)
    assert cfg.env.name == cfg.env.demo_env == "PointMaze-Large"
    assert cfg.env.max_episode_steps == 800


def test_demo_replay_without_the_macro_critic_fails_at_validation():
    """Arm 1 with the latent critic is refused before the decoder is built (it used to be
    refused by demo_builders.py after a ~10 minute decoder fit)."""
    from easrl.errors import ConfigError

    for bad in ("algo.critic.input=auto", "algo.critic.sub_macro_samples=0"):
        with pytest.raises(ConfigError, match="have no latent"):
            validate(_compose("experiment=pointmaze_easrl_sac", bad))
