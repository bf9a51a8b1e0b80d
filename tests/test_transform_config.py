"""LatentActionTransform through TorchRL's Hydra config system (group ``transform``).

Importing TorchRL's config system fills Hydra's global ConfigStore with TorchRL's groups
(``logger/wandb``, ``logger/csv``, ``env/gym``...). easrl's own training configs use some of
the same names, so these tests import it inside a fixture and restore the ConfigStore
afterwards, keeping the rest of the suite (which composes ``conf/config.yaml``) unaffected.
"""

from __future__ import annotations

import doctest
import importlib
from types import SimpleNamespace

import gymnasium_robotics  # noqa: F401  (registers FetchReach-v4)
import pytest
import torch
from config_store import torchrl_configs
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from easrl.decoders.base import save_decoder
from easrl.decoders.simple import ActionRepeatDecoder
from easrl.transform import LatentActionTransform

YAML = """
defaults:
  - env@env: transformed_env
  - env@env.base_env: gym
  - transform@env.transform: latent_action
  - _self_
env:
  base_env:
    env_name: FetchReach-v4
  transform:
    checkpoint: {checkpoint}
    stack_steps: true
    gamma: 0.9
"""


@pytest.fixture(scope="module")
def tc():
    """TorchRL's config classes and easrl.transform_config, with their ConfigStore entries
    in the store for this module's tests only (:func:`config_store.torchrl_configs`)."""
    with torchrl_configs():
        configs = importlib.import_module("torchrl.trainers.algorithms.configs")
        module = importlib.import_module("easrl.transform_config")
        yield SimpleNamespace(
            module=module,
            GymEnvConfig=configs.GymEnvConfig,
            TransformedEnvConfig=configs.TransformedEnvConfig,
            LatentActionTransformConfig=module.LatentActionTransformConfig,
        )


@pytest.fixture()
def checkpoint(tmp_path):
    path = tmp_path / "decoder.pt"
    save_decoder(ActionRepeatDecoder(action_dim=4, max_repeat=6), path)
    return path


def test_yaml_defaults_line_builds_transformed_env(tc, tmp_path, checkpoint):
    (tmp_path / "config.yaml").write_text(YAML.format(checkpoint=checkpoint))
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(tmp_path), version_base=None):
        cfg = compose(config_name="config")
    env = instantiate(cfg.env)
    assert isinstance(env, TransformedEnv)
    t = env.transform
    t = t[-1] if not isinstance(t, LatentActionTransform) else t
    assert isinstance(t, LatentActionTransform) and t.gamma == 0.9 and t.stack_steps
    check_env_specs(env)
    data = env.rollout(3)
    assert data["action"].shape == (3, 5)
    assert data["next", "chunk", "achieved_goal"].shape == (3, 6, 3)
    assert torch.allclose(
        data["next", "chunk_discount"], 0.9 ** data["next", "chunk_length"].float()
    )


def test_dataclass_configs_and_spec_check(tc, checkpoint):
    cfg = tc.TransformedEnvConfig(
        base_env=tc.GymEnvConfig(env_name="FetchReach-v4"),
        transform=tc.LatentActionTransformConfig(
            checkpoint=str(checkpoint), reward_mode="discounted"
        ),
    )
    env = instantiate(cfg)
    assert env.action_spec.shape == (5,)
    wrong = tc.TransformedEnvConfig(
        base_env=tc.GymEnvConfig(env_name="Pendulum-v1"),
        transform=tc.LatentActionTransformConfig(checkpoint=str(checkpoint)),
    )
    # Hydra wraps the error; the message still says what differs
    with pytest.raises(InstantiationException, match="SpecMismatchError.*size 4.*size 1"):
        instantiate(wrong)


def test_module_doctest(tc):
    result = doctest.testmod(tc.module)
    assert result.failed == 0 and result.attempted > 0


def test_min_length_floors_the_executed_macro(tc, checkpoint):
    """``min_length`` in the config reaches the decoder: a 1-step repeat runs 4 steps."""
    cfg = tc.TransformedEnvConfig(
        base_env=tc.GymEnvConfig(env_name="FetchReach-v4"),
        transform=tc.LatentActionTransformConfig(checkpoint=str(checkpoint), min_length=4),
    )
    env = instantiate(cfg)
    z = torch.zeros(5)
    z[-1] = -3.0  # the shortest repeat count the decoder can decode
    assert env.transform.decoder.decode(z[None])[1].item() == 1
    out = env.step(env.reset().set("action", z))
    assert out["next", "chunk_length"].item() == 4
