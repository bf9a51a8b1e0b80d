"""The FetchPush transfer presets (issue 42): each is its pick-and-place preset with
``env=FetchPush``, so RL runs on FetchPush while the decoder, the learned prior and the
replayed demos all come from FetchPickAndPlace (the cached pick-and-place artifacts)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from config_helpers import sac_config
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from easrl.config import ActionSpaceConfig, DemosConfig, EnvConfig, TrainConfig, register_configs
from easrl.config_validation import validate
from easrl.decoders.build import ensure_demos
from easrl.envs.fetch import fetch_compute_reward
from easrl.train.choices import RunChoices
from easrl.train.demo_builders import make_demo_replay

CONF = str(Path(__file__).resolve().parents[1] / "conf")
ARMS = {  # push preset: (pick-and-place preset, action space kind, prior, demo share, BC weight)
    "fetch_push_prior": ("fetch_pick_and_place_prior", "latent", "learned", 0.5, 1.0),
    "fetch_push_demos": ("fetch_pick_and_place_demos", "primitive", "none", 0.5, 1.0),
    "fetch_push_her": ("fetch_pick_and_place_her", "primitive", "none", 0.0, 0.0),
}


def _compose(*overrides, with_hydra=False):
    register_configs()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(
            config_name="config", overrides=list(overrides), return_hydra_config=with_hydra
        )


@pytest.mark.parametrize("preset", sorted(ARMS))
def test_each_push_preset_is_its_pick_and_place_preset_on_fetch_push(preset):
    base, kind, prior, fraction, bc_weight = ARMS[preset]
    cfg = _compose(f"experiment={preset}")
    validate(cfg)
    assert cfg.env.name == "FetchPush"
    # the decoder, its demos and the prior's demos: FetchPickAndPlace's
    assert cfg.env.demo_env == "FetchPickAndPlace" and cfg.algo.demos.env is None
    choices = RunChoices.resolve(cfg)
    assert choices.demo_env == "FetchPickAndPlace"
    assert (cfg.action_space.kind, choices.prior) == (kind, prior)
    assert choices.demo_fraction == fraction and float(cfg.algo.demos.bc_weight) == bc_weight
    # the same config as the pick-and-place preset with env=FetchPush on the command line
    same = _compose(f"experiment={base}", "env=FetchPush")
    assert OmegaConf.to_container(cfg) == OmegaConf.to_container(same)
    # and, but for the env, the pick-and-place preset itself: the same decoder config, demos
    # and demo task, hence the same cached decoder and prior (keyed by those)
    home = _compose(f"experiment={base}")
    assert OmegaConf.to_container(cfg.decoder) == OmegaConf.to_container(home.decoder)
    assert cfg.demos == home.demos and cfg.algo == home.algo
    assert {k: v for k, v in cfg.items() if k != "env"} == {
        k: v for k, v in home.items() if k != "env"
    }
    sweep = _compose(f"experiment={preset}", with_hydra=True).hydra
    assert preset in sweep.sweep.dir
    assert str(sweep.sweeper.params.seed).split(",") == ["894492", "101745", "828267"]


def test_the_pick_and_place_demos_are_replayed_with_fetch_push_rewards(tmp_path):
    """The primitive demos arm on FetchPush replays the pick-and-place demos (their own
    observations and actions) with rewards recomputed by FetchPush's reward function for
    each transition's goal, the demo's own and the hindsight ones."""
    cfg = TrainConfig(
        env=EnvConfig(name="FetchPush", demo_env="FetchPickAndPlace", position_control=True),
        algo=sac_config(hidden=[8], demo_fraction=0.5, bc_weight=1.0),
        action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
        demos=DemosConfig(n_episodes=2),
        artifacts_dir=str(tmp_path),
    )
    demos, _ = ensure_demos("FetchPickAndPlace", 2, 0, tmp_path, progress=False)
    replay = make_demo_replay(cfg, None, 25)
    out, td = replay.transitions, demos.td
    steps = td.shape[0]
    assert out.shape[0] == steps * (1 + cfg.her_k)
    assert torch.equal(out["observation"][:steps], td["observation"].float())
    assert torch.equal(out["action"][:steps], td["action"].float())
    push = fetch_compute_reward(
        "FetchPush-v4", out["next", "achieved_goal"], out["desired_goal"], keepdim=True
    )
    assert torch.equal(out["next", "reward"], push.to(out["next", "reward"].dtype))
    assert (out["next", "reward"] == 0).any() and (out["next", "reward"] == -1).any()
