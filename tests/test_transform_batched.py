"""Batched envs with LatentActionTransform: one transform per worker (issue 46, item 8).

TorchRL's Hydra ``env/batched_env`` instantiates its ``create_env_fn`` once. With
``batched_env_type: parallel`` or ``serial`` every worker gets its own copy of that env
and transform (works); with ``create_env_fn._partial_: true`` every call reuses the one
transform, which failed with TorchRL's "parent of transform ... already set" and now says
what to do in one line. The Python pattern: a factory that builds env and transform per
worker, ``SerialEnv(n, make_env)`` / ``ParallelEnv(n, make_env)``.
"""

from __future__ import annotations

import functools

import pytest
import torch
from config_store import torchrl_configs
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import instantiate
from torchrl.envs import ParallelEnv, SerialEnv, TransformedEnv

from easrl.decoders.base import save_decoder
from easrl.decoders.simple import ActionRepeatDecoder
from easrl.envs.continuous_world import ContinuousWorldEnv
from easrl.transform import LatentActionTransform

ATTACHED = "already attached to an env; give each env its own"

HYDRA = """
defaults:
  - env@env: batched_env
  - env@env.create_env_fn: transformed_env
  - env@env.create_env_fn.base_env: gym
  - transform@env.create_env_fn.transform: latent_action
  - _self_
env:
  num_workers: 2
  batched_env_type: {kind}
  create_env_fn:
    {partial}
    base_env:
      env_name: Pendulum-v1
    transform:
      checkpoint: {checkpoint}
"""


def make_env(checkpoint: str, world: int) -> TransformedEnv:
    """The factory: a ContinuousWorld world and its own transform, built per worker."""
    base = ContinuousWorldEnv("DownOnly", batch_size=[1], max_episode_steps=7, world_offset=world)
    base.set_seed(3)
    return TransformedEnv(base, LatentActionTransform.from_checkpoint(checkpoint))


@pytest.fixture()
def cw_checkpoint(tmp_path):
    path = tmp_path / "repeat.pt"
    save_decoder(ActionRepeatDecoder(action_dim=2, max_repeat=4), path)
    return str(path)


def _run(env, steps: int = 4):
    g = torch.Generator().manual_seed(0)
    z = torch.rand(steps, *env.action_spec.shape, generator=g) * 4 - 2
    td = env.reset()
    out = []
    for t in range(steps):
        td = env.step(td.set("action", z[t]))
        out.append(td.get("next").clone())
        td = env.step_mdp(td)
    return torch.stack(out)


def test_one_transform_per_worker_serial_equals_parallel(cw_checkpoint):
    fns = [functools.partial(make_env, cw_checkpoint, w) for w in range(2)]
    serial = SerialEnv(2, fns)
    parallel = ParallelEnv(2, fns)
    try:
        a, b = _run(serial), _run(parallel)
    finally:
        serial.close()
        parallel.close()
    assert a["chunk_length"].shape == (4, 2, 1, 1)
    assert int(a["chunk_length"].min()) >= 1 and int(a["chunk_length"].max()) <= 4
    for key in ("chunk_length", "reward", "observation", "done"):
        assert torch.equal(a[key], b[key]), key
    assert not torch.equal(a["observation"][:, 0], a["observation"][:, 1])  # two worlds


def test_one_transform_on_two_envs_is_a_one_line_error(cw_checkpoint):
    env = make_env(cw_checkpoint, 0)
    with pytest.raises(AttributeError, match=ATTACHED) as err:
        TransformedEnv(ContinuousWorldEnv("DownOnly", batch_size=[1]), env.transform)
    assert "\n" not in str(err.value) and "clone()" in str(err.value)


def _hydra_env(tmp_path, kind: str, partial: str):
    ck = tmp_path / "pendulum.pt"
    save_decoder(
        ActionRepeatDecoder(action_dim=1, max_repeat=3, action_low=-2.0, action_high=2.0), ck
    )
    (tmp_path / "config.yaml").write_text(HYDRA.format(kind=kind, partial=partial, checkpoint=ck))
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(tmp_path), version_base=None):
        cfg = compose(config_name="config")
    return instantiate(cfg.env)


@pytest.mark.parametrize("kind", ["serial", "parallel"])
def test_hydra_batched_env_gives_each_worker_its_transform(tmp_path, kind):
    with torchrl_configs():
        env = _hydra_env(tmp_path, kind, "")
        try:
            data = env.rollout(3)
            if kind == "serial":  # two envs, two transforms
                first, second = env._envs
                assert first.transform is not second.transform
                assert first.base_env is not second.base_env
        finally:
            env.close()
    assert data["action"].shape == (2, 3, 2)  # 2 workers, 3 macro steps, latent of size 2
    assert data["next", "chunk_length"].shape == (2, 3, 1)


def test_hydra_batched_env_with_a_partial_factory_says_what_to_do(tmp_path):
    from hydra.errors import InstantiationException

    with torchrl_configs(), pytest.raises((AttributeError, InstantiationException), match=ATTACHED):
        _hydra_env(tmp_path, "serial", "_partial_: true").reset()  # workers start lazily
