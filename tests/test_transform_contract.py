"""TorchRL's transform checklist for LatentActionTransform.

TorchRL asks every transform for the tests of its ``TransformBase``
(``test/transforms/_transforms_common.py``): single env, serial and parallel envs of
transformed envs, transformed serial and parallel envs, no env, Compose, a real env, a
model, a replay buffer, the inverse; and a clone. :class:`TestLatentActionTransformContract`
covers each item on ContinuousWorld, against an oracle: the bare env stepped one primitive
action at a time by hand. Where an item cannot hold (the transform has no inverse without a
parent env), the test asserts the error the transform's docstring documents.
"""

from __future__ import annotations

import functools

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import LazyTensorStorage, ReplayBuffer, TensorDictReplayBuffer
from torchrl.envs import (
    Compose,
    ParallelEnv,
    RewardSum,
    SerialEnv,
    StepCounter,
    TransformedEnv,
)
from torchrl.envs.utils import check_env_specs

from easrl.decoders.favae import FAVAEDecoder
from easrl.decoders.simple import ActionRepeatDecoder
from easrl.envs.continuous_world import ContinuousWorldEnv
from easrl.transform import LatentActionTransform

SEED = 11
MAX_STEPS = 7  # short episodes: chunks of up to 4 steps cross a truncation every few steps
STEPS = 6  # macro steps per rollout
OBS_KEYS = ("observation", "achieved_goal", "desired_goal")
NO_PARENT = "has no parent env"


def _decoder() -> ActionRepeatDecoder:
    """Variable lengths (1..4) from the latent: z = (action [2], repeat score [1])."""
    return ActionRepeatDecoder(action_dim=2, max_repeat=4)


def _favae() -> FAVAEDecoder:
    """A small untrained FAVAE: a learned decoder's code path, deterministic under a seed."""
    torch.manual_seed(0)
    return FAVAEDecoder(action_dim=2, max_length=5, units=[2, 1], channels=8, hidden=16)


def _base(world: int = 0, worlds: int = 1) -> ContinuousWorldEnv:
    """ContinuousWorld worlds ``world .. world + worlds - 1`` under :data:`SEED`."""
    env = ContinuousWorldEnv(
        "DownOnly", batch_size=[worlds], max_episode_steps=MAX_STEPS, world_offset=world
    )
    env.set_seed(SEED)
    return env


def _transformed(world: int = 0, worlds: int = 1, stack_steps: bool = True) -> TransformedEnv:
    return TransformedEnv(
        _base(world, worlds), LatentActionTransform(_decoder(), stack_steps=stack_steps)
    )


def _latents(worlds: int, steps: int = STEPS, dim: int = 3, seed: int = 0) -> torch.Tensor:
    """``[worlds, steps, dim]`` latents in ``[-2.5, 2.5]``."""
    g = torch.Generator().manual_seed(seed)
    return torch.rand(worlds, steps, dim, generator=g) * 5 - 2.5


class _ScriptedPolicy:
    """Writes the latent of macro step ``i`` of each world (worlds in batch order)."""

    def __init__(self, latents: torch.Tensor, key: str = "action") -> None:
        self.latents, self.key, self.i = latents, key, 0

    def __call__(self, td):
        z = self.latents[:, self.i].reshape(*td.batch_size, self.latents.shape[-1])
        self.i += 1
        return td.set(self.key, z)


def _hand_macro_steps(decoder, latents: torch.Tensor, world: int) -> list[dict]:
    """The oracle: world ``world`` alone, one primitive action at a time, as a user would
    write it. Each latent is decoded once; its chunk runs until its length or the first
    done, then a done episode is reset (as ``rollout(break_when_any_done=False)`` does)."""
    env = _base(world)
    td = env.reset()
    out = []
    for z in latents:
        actions, length = decoder.decode(z[None])
        rewards, last = [], None
        for t in range(int(length[0])):
            td = env.step(td.set("action", actions[:, t]))
            last = td["next"].clone()
            rewards.append(last["reward"])
            td = env.step_mdp(td)
            if bool(last["done"].any()):
                break
        out.append(
            {
                "k": len(rewards),
                "reward": torch.stack(rewards).sum(0),
                "step_rewards": torch.cat(rewards, 0),
                "next": last,
            }
        )
        if bool(last["done"].any()):
            td = env.reset()
    return out


def _assert_matches_oracle(data, decoder, latents, gamma: float = 0.99, cover: bool = True) -> None:
    """``data``: a rollout ``[W, T]`` (worlds flattened in batch order) of macro steps;
    ``cover``: also assert that it holds chunks cut short by a done and longer ones."""
    worlds = latents.shape[0]
    data = data.reshape(worlds, -1)
    assert data.shape[1] == latents.shape[1]
    for w in range(worlds):
        for i, ref in enumerate(_hand_macro_steps(decoder, latents[w], world=w)):
            step = data[w, i]
            nxt = step["next"]
            k = ref["k"]
            assert int(nxt["chunk_length"]) == k, (w, i)
            torch.testing.assert_close(nxt["reward"], ref["reward"].reshape(1))
            torch.testing.assert_close(
                nxt["chunk_discount"], torch.tensor([gamma**k], dtype=torch.float32)
            )
            for key in (*OBS_KEYS, "done", "truncated", "terminated"):
                assert torch.equal(nxt[key], ref["next"][key].reshape(nxt[key].shape)), key
            torch.testing.assert_close(step["action"], latents[w, i])  # the latent is kept
            if ("chunk", "mask") in nxt.keys(True, True):
                mask = nxt["chunk", "mask"]
                assert mask.tolist() == [t < k for t in range(mask.shape[0])]
                torch.testing.assert_close(
                    nxt["chunk", "reward"][:k].flatten(), ref["step_rewards"].flatten()
                )
                assert (nxt["chunk", "reward"][k:] == 0).all()
                assert torch.equal(nxt["chunk", "observation"][k - 1], nxt["observation"])
    if cover:
        assert bool(data["next", "done"].any())
        assert int(data["next", "chunk_length"].max()) > 1


def _rollout(env, latents, key: str = "action"):
    return env.rollout(latents.shape[1], _ScriptedPolicy(latents, key), break_when_any_done=False)


class _Critic(nn.Module):
    """Q(s, z): reads the observation and the latent action."""

    def __init__(self) -> None:
        super().__init__()
        self.net = nn.Linear(6 + 3, 1)

    def forward(self, obs, z):
        return self.net(torch.cat([obs, z], -1))


class TestLatentActionTransformContract:
    """The TransformBase checklist (plus clone), on ContinuousWorld."""

    @pytest.mark.parametrize("stack_steps", [False, True])
    def test_single_trans_env_check(self, stack_steps):
        env = _transformed(stack_steps=stack_steps)
        latents = _latents(1)
        data = _rollout(env, latents)
        assert env.transform._select_path() == "step_chunk"
        _assert_matches_oracle(data, _decoder(), latents)
        assert (("next", "chunk", "mask") in data.keys(True, True)) == stack_steps
        check_env_specs(env)

    def test_single_trans_env_check_learned_decoder(self):
        dec = _favae()
        env = TransformedEnv(_base(), LatentActionTransform(dec, stack_steps=True))
        latents = _latents(1, steps=4)
        _assert_matches_oracle(_rollout(env, latents), dec, latents, cover=False)
        check_env_specs(env)

    def test_serial_trans_env_check(self):
        env = SerialEnv(2, [functools.partial(_transformed, world=w) for w in range(2)])
        latents = _latents(2)
        data = _rollout(env, latents)
        assert data.batch_size == (2, 1, STEPS)
        _assert_matches_oracle(data, _decoder(), latents)
        check_env_specs(env)
        env.close()

    def test_parallel_trans_env_check(self):
        env = ParallelEnv(
            2,
            [functools.partial(_transformed, world=w) for w in range(2)],
            mp_start_method="fork",
        )
        try:
            latents = _latents(2)
            data = _rollout(env, latents)
            assert data.batch_size == (2, 1, STEPS)
            _assert_matches_oracle(data, _decoder(), latents)
            check_env_specs(env)
        finally:
            env.close(raise_if_closed=False)

    def test_trans_serial_env_check(self):
        base = SerialEnv(2, [functools.partial(_base, world=w) for w in range(2)])
        env = TransformedEnv(base, LatentActionTransform(_decoder(), stack_steps=True))
        assert env.transform._select_path() == "generic"
        latents = _latents(2)
        _assert_matches_oracle(_rollout(env, latents), _decoder(), latents)
        check_env_specs(env)
        env.close()

    def test_trans_parallel_env_check(self):
        base = ParallelEnv(
            2, [functools.partial(_base, world=w) for w in range(2)], mp_start_method="fork"
        )
        env = TransformedEnv(base, LatentActionTransform(_decoder(), stack_steps=True))
        try:
            assert env.transform._select_path() == "generic"
            latents = _latents(2)
            _assert_matches_oracle(_rollout(env, latents), _decoder(), latents)
            check_env_specs(env)
        finally:
            env.close(raise_if_closed=False)

    def test_trans_batched_world_env_check(self):
        """One native batch of 2 worlds (the step_chunk path) gives the same transitions as
        the worlds alone."""
        env = _transformed(worlds=2)
        latents = _latents(2)
        _assert_matches_oracle(_rollout(env, latents), _decoder(), latents)
        check_env_specs(env)

    def test_transform_no_env(self):
        t = LatentActionTransform(_decoder(), latent_low=-1.0, latent_high=1.0)
        z = torch.tensor([[0.5, -0.5, 3.0], [2.0, -2.0, -3.0]])
        # decode works without an env: clipped to the latent box, then decoded
        actions, lengths = t.decode(z)
        ref_actions, ref_lengths = _decoder().decode(z.clamp(-1.0, 1.0))
        assert torch.equal(actions, ref_actions) and torch.equal(lengths, ref_lengths)
        assert actions.shape == (2, 4, 2) and ((lengths >= 1) & (lengths <= 4)).all()
        # spec-first: the input spec is transformed without an env
        spec = t.transform_input_spec(_base().input_spec.clone())
        latent = spec["full_action_spec", "action"]
        assert latent.shape == (1, 3)
        assert (latent.space.low == -1).all() and (latent.space.high == 1).all()
        # forward leaves a tensordict unchanged; the inverse needs the env it executes on
        td = TensorDict({"action": z}, [2])
        assert torch.equal(t(td.clone())["action"], z)
        with pytest.raises(RuntimeError, match=NO_PARENT):
            t.inv(td.clone())
        with pytest.raises(RuntimeError, match="found no decoded chunk"):
            t._step(td.clone(), td.clone())

    def test_transform_compose(self):
        # a bare Compose: no env to execute on
        td = TensorDict({"action": torch.zeros(1, 3)}, [1])
        with pytest.raises(RuntimeError, match=NO_PARENT):
            Compose(LatentActionTransform(_decoder())).inv(td)
        # built before it is attached, with per-primitive and per-macro transforms around it
        compose = Compose(
            StepCounter(step_count_key="primitive_steps"),
            LatentActionTransform(_decoder()),
            StepCounter(step_count_key="macro_steps"),
            RewardSum(),
        )
        env = TransformedEnv(_base(), compose)
        assert env.action_spec.shape == (1, 3)
        assert env.transform[1]._select_path() == "generic"  # a transform runs before it
        latents = _latents(1)
        data = _rollout(env, latents)
        _assert_matches_oracle(data, _decoder(), latents)
        lengths = data["next", "chunk_length"].flatten()
        done = data["next", "done"].flatten()
        primitive, macro, episode_reward, total = 0, 0, 0.0, 0.0
        for i in range(STEPS):  # the counters restart after each done
            primitive += int(lengths[i])
            macro += 1
            total += float(data["next", "reward"].flatten()[i])
            assert int(data["next", "primitive_steps"].flatten()[i]) == primitive
            assert int(data["next", "macro_steps"].flatten()[i]) == macro
            episode_reward = float(data["next", "episode_reward"].flatten()[i])
            assert episode_reward == pytest.approx(total, abs=1e-4)
            if done[i]:
                primitive, macro, total = 0, 0, 0.0
        check_env_specs(env)

    def test_transform_env(self):
        gamma = 0.9
        env = TransformedEnv(
            _base(), LatentActionTransform(_decoder(), stack_steps=True, gamma=gamma)
        )
        # reset: no chunk executed yet
        td = env.reset()
        assert td["chunk_length"].tolist() == [[0]]
        assert td["chunk_discount"].tolist() == [[1.0]]
        assert not td["chunk", "mask"].any() and (td["chunk", "observation"] == 0).all()
        assert torch.equal(td["observation"], _base().reset()["observation"])
        # step: one decoded chunk, equal to the hand-written loop
        latents = _latents(1, steps=1, seed=3)
        out = env.step(td.set("action", latents[:, 0]))
        ref = _hand_macro_steps(_decoder(), latents[0], world=0)[0]
        nxt = out["next"]
        assert int(nxt["chunk_length"]) == ref["k"] > 1
        torch.testing.assert_close(nxt["reward"], ref["reward"].reshape(1, 1))
        torch.testing.assert_close(nxt["chunk_discount"], torch.tensor([[gamma ** ref["k"]]]))
        assert torch.equal(nxt["observation"], ref["next"]["observation"])
        # the private chunk entries never reach the user's tensordict
        assert not any(str(k).startswith("_latent") for k in out.keys(True, True))
        assert torch.equal(out["action"], latents[:, 0])

    def test_transform_model(self):
        # collected macro transitions read by a model placed after the transform: forward
        # is an identity, so the model sees the latent action and the chunk's discount
        env = _transformed()
        data = _rollout(env, _latents(1))
        t = env.transform.clone()
        torch.manual_seed(0)
        critic = TensorDictModule(_Critic(), ["observation", "action"], ["q"])
        target = TensorDictModule(
            lambda r, d, q: r + d * q,
            [("next", "reward"), ("next", "chunk_discount"), "q"],
            ["target"],
        )
        model = TensorDictSequential(t, critic, target)
        out = model(data.clone())
        plain = TensorDictSequential(critic, target)(data.clone())
        assert out["q"].shape == (1, STEPS, 1)
        torch.testing.assert_close(out["target"], plain["target"])
        assert torch.equal(out["action"], data["action"])
        # a model cannot run the inverse: it has no env to execute the chunk on
        with pytest.raises(RuntimeError, match=NO_PARENT):
            model[0].inv(data[:, 0])

    @pytest.mark.parametrize("rbclass", [ReplayBuffer, TensorDictReplayBuffer])
    def test_transform_rb(self, rbclass):
        env = _transformed()
        data = _rollout(env, _latents(1)).reshape(-1)
        # the collected macro transitions go into a buffer as they are, chunks included
        rb = rbclass(storage=LazyTensorStorage(STEPS))
        rb.extend(data)
        sample = rb.sample(16)
        for row in sample.unbind(0):
            hits = [
                i
                for i in range(STEPS)
                if torch.equal(row["action"], data[i]["action"])
                and torch.equal(row["next", "chunk", "mask"], data[i]["next", "chunk", "mask"])
                and torch.equal(row["next", "chunk_length"], data[i]["next", "chunk_length"])
            ]
            assert hits, "a sampled transition is not one of the stored ones"
        # appended to a buffer, the transform refuses at extend (it has no offline inverse)
        rb2 = rbclass(storage=LazyTensorStorage(STEPS))
        rb2.append_transform(LatentActionTransform(_decoder()))
        with pytest.raises(RuntimeError, match=NO_PARENT):
            rb2.extend(data)
        assert len(rb2) == 0

    @pytest.mark.parametrize("latent_key", ["action", "latent"])
    def test_transform_inverse(self, latent_key):
        t = LatentActionTransform(_decoder(), latent_key=latent_key)
        env = TransformedEnv(_base(), t)
        assert list(env.full_action_spec.keys()) == [latent_key]
        z = _latents(1, steps=1, seed=5)[:, 0]
        td = env.reset().set(latent_key, z)
        inv = t.inv(td)
        actions, lengths = _decoder().decode(z)
        # the parent's action is the chunk's first step; the chunk rides along to _step
        assert torch.equal(inv["action"], actions[:, 0])
        assert torch.equal(inv["_latent_action_chunk"], actions)
        assert torch.equal(inv["_latent_action_chunk_length"], lengths)
        assert (latent_key in inv.keys()) == (latent_key == "action")
        assert torch.equal(td[latent_key], z)  # inv works on a copy
        # through the env: the latent stays on the user's tensordict, the chunk executes
        out = env.step(td)
        assert torch.equal(out[latent_key], z)
        assert int(out["next", "chunk_length"]) == _hand_macro_steps(_decoder(), z, 0)[0]["k"]
        check_env_specs(env)

    def test_transform_clone(self):
        t = LatentActionTransform(_decoder(), stack_steps=True, gamma=0.95)
        env = TransformedEnv(_base(), Compose(StepCounter(), t))
        assert t._select_path() == "generic"
        c = t.clone()
        assert c is not t and c.parent is None
        assert c.decoder is t.decoder and c.gamma == 0.95 and c.stack_steps
        assert torch.equal(c.latent_low, t.latent_low)
        # attached to another env, the clone picks that env's path and gives its own rollout
        env2 = TransformedEnv(_base(), c)
        assert c._select_path() == "step_chunk" and t._select_path() == "generic"
        latents = _latents(1)
        _assert_matches_oracle(_rollout(env2, latents), _decoder(), latents, gamma=0.95)
        _assert_matches_oracle(_rollout(env, latents), _decoder(), latents, gamma=0.95)
        # an unattached clone still has no offline inverse
        with pytest.raises(RuntimeError, match=NO_PARENT):
            t.clone().inv(TensorDict({"action": latents[:, 0]}, [1]))
