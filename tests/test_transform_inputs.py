"""What a TorchRL user's policy hands the transform: batch shapes and gradient-tracking latents."""

import warnings

import gymnasium_robotics  # noqa: F401  (registers FetchReach-v4)
import pytest
import torch
from torchrl.envs import GymEnv, TransformedEnv

from easrl.decoders import RawChunkDecoder
from easrl.errors import LatentActionError
from easrl.transform import LatentActionTransform


@pytest.fixture(scope="module")
def env():
    env = TransformedEnv(GymEnv("FetchReach-v4"), LatentActionTransform(RawChunkDecoder(4, 2)))
    yield env
    env.close()


def test_a_batched_latent_on_an_unbatched_env_is_easrls_one_line_error(env):
    n = env.action_spec.shape[-1]
    with pytest.raises(LatentActionError) as err:
        env.step(env.reset().set("action", torch.zeros(1, n)))
    msg = str(err.value)
    assert "shape (1, 8)" in msg and f"shape ({n},)" in msg and "squeeze(0)" in msg
    assert "\n" not in msg
    out = env.step(env.reset().set("action", torch.zeros(n)))  # the right shape still steps
    assert int(out["next", "chunk_length"]) == 2


def test_a_policy_that_tracks_gradients_steps_without_warnings(env):
    policy = torch.nn.Linear(3, env.action_spec.shape[-1])
    z = policy(torch.ones(3)).tanh()
    assert z.requires_grad
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the test
        out = env.step(env.reset().set("action", z))
    assert out["next", "reward"].shape == (1,)


def test_in_key_is_a_deprecated_alias_of_latent_key():
    decoder = RawChunkDecoder(4, 2)
    message = r"^in_key is deprecated; use latent_key=\.\.\. \(removed in the next release\)$"
    with pytest.warns(DeprecationWarning, match=message) as record:
        transform = LatentActionTransform(decoder, in_key="latent")
    assert sum("in_key" in str(w.message) for w in record) == 1  # once
    assert transform.latent_key == "latent" and transform.out_keys_inv == ["latent"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # latent_key itself never warns
        assert LatentActionTransform(decoder, latent_key="latent").latent_key == "latent"
