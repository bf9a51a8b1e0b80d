"""``torch.compile`` and LatentActionTransform (issue 46, item 10).

Three ways in, each checked equal to eager on a small FAVAE decoder over a ContinuousWorld
rollout: ``compile=True`` (or a dict of options), ``torch.compile(decoder)`` (the transform
unwraps ``_orig_mod``) and ``decoder.compile()`` in place. The cheap tests use the
``"eager"`` backend (TorchDynamo traces ``decode`` and runs the captured graph; no C++
compiler); the one with the default inductor backend is marked slow.
"""

from __future__ import annotations

import pickle
import shutil

import pytest
import torch
from torchrl.envs import TransformedEnv

from easrl.decoders.favae import FAVAEDecoder
from easrl.envs.continuous_world import ContinuousWorldEnv
from easrl.transform import LatentActionTransform

EAGER = {"backend": "eager"}


def _favae() -> FAVAEDecoder:
    torch.manual_seed(0)
    return FAVAEDecoder(action_dim=2, max_length=5, units=[2, 1], channels=8, hidden=16)


def _rollout(transform: LatentActionTransform, steps: int = 4):
    env = ContinuousWorldEnv("DownOnly", batch_size=[3], max_episode_steps=9)
    env.set_seed(5)
    tenv = TransformedEnv(env, transform)
    torch.manual_seed(1)
    z = torch.randn(steps, 3, transform.decoder.latent_dim)
    out = []
    td = tenv.reset()
    for t in range(steps):
        td["action"] = z[t]
        td = tenv.step(td)
        out.append(td.get("next").clone())
        td = tenv.step_mdp(td)
    return torch.stack(out)


def _assert_same(a, b) -> None:
    for key in (("chunk_length",), ("reward",), ("observation",), ("done",)):
        assert torch.equal(a[key], b[key]), key


def _reset_dynamo() -> None:
    torch._dynamo.reset()


def test_compile_option_equals_eager():
    _reset_dynamo()
    dec = _favae()
    eager = _rollout(LatentActionTransform(dec))
    t = LatentActionTransform(dec, compile=EAGER)
    compiled = _rollout(t)
    _assert_same(eager, compiled)
    assert t.__dict__["_compiled_decode"] is not None  # decode really went through it
    z = torch.randn(7, dec.latent_dim)
    assert all(torch.equal(x, y) for x, y in zip(t.decode(z), LatentActionTransform(dec).decode(z)))


def test_compiled_module_is_unwrapped_and_decodes_compiled():
    _reset_dynamo()
    dec = _favae()
    eager = _rollout(LatentActionTransform(dec))
    opt = torch.compile(dec, **EAGER)
    t = LatentActionTransform(opt)  # raised "decoder must be an ... ActionSequenceDecoder"
    assert t.decoder is dec  # sizes, bounds and state_dict are the decoder's own
    assert t._decode_fn() is opt
    _assert_same(eager, _rollout(t))
    assert set(t.state_dict()) == set(LatentActionTransform(dec).state_dict())
    # pickled (a worker process, a deepcopy): compiled again from the decoder on first use
    back = pickle.loads(pickle.dumps(t))
    assert back.compile_options == {} and back.__dict__["_compiled_decode"] is None


def test_module_compile_in_place_is_honoured():
    _reset_dynamo()
    dec = _favae()
    eager = _rollout(LatentActionTransform(dec))
    dec.compile(**EAGER)  # nn.Module.compile: was ignored (the transform called decode())
    t = LatentActionTransform(dec)
    assert t._decode_fn() is dec
    _assert_same(eager, _rollout(t))


def test_bad_compile_argument_is_one_line():
    with pytest.raises(TypeError, match="compile must be True, False or a dict"):
        LatentActionTransform(_favae(), compile="yes")


@pytest.mark.slow
@pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None,
    reason="torch.compile's default inductor backend needs a C compiler (none on PATH)",
)
def test_inductor_equals_eager():
    _reset_dynamo()
    dec = _favae()
    eager = _rollout(LatentActionTransform(dec))
    compiled = _rollout(LatentActionTransform(dec, compile=True))
    for key in (("chunk_length",), ("done",)):
        assert torch.equal(eager[key], compiled[key])
    torch.testing.assert_close(eager["observation"], compiled["observation"])
