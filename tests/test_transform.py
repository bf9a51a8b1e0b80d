"""LatentActionTransform: equals MultiAction and hand-written loops, fast == generic paths,
batched envs and collectors, specs, errors, checkpoints, the README section."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    GymEnv,
    InitTracker,
    MultiAction,
    ParallelEnv,
    RewardSum,
    SerialEnv,
    StepCounter,
    TransformedEnv,
)
from torchrl.envs.utils import check_env_specs

from easrl.decoders.base import save_decoder
from easrl.decoders.simple import ActionRepeatDecoder, ConstantChunkDecoder, RawChunkDecoder
from easrl.envs import make_env
from easrl.errors import LatentActionError, SpecMismatchError
from easrl.transform import LatentActionTransform

REPO = Path(__file__).resolve().parents[1]


def fetch(max_episode_steps: int | None = None, **kw):
    return make_env("FetchReach", max_episode_steps=max_episode_steps, **kw)


def _chunk(length: int, dim: int = 4, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(length, dim, generator=g) * 2 - 1


def _zero_latent(n: int):
    def policy(td):
        return td.set("action", torch.zeros(*td.batch_size, n))

    return policy


def _random_latent(n: int, seed: int, scale: float = 2.0):
    g = torch.Generator().manual_seed(seed)

    def policy(td):
        return td.set("action", (torch.rand(*td.batch_size, n, generator=g) * 2 - 1) * scale)

    return policy


def _assert_td_equal(a, b, keys=None):
    keys = keys or [k for k in a.keys(True, True)]
    for key in keys:
        va, vb = a.get(key), b.get(key)
        assert torch.equal(va, vb), f"{key}: {va} != {vb}"


# -- equals MultiAction ------------------------------------------------------------------
@pytest.mark.parametrize("path", ["gym", "generic"])
def test_constant_chunk_equals_multiaction(path):
    chunk = _chunk(5)
    ref = TransformedEnv(fetch(), MultiAction(stack_rewards=True))
    ref.set_seed(3)
    ref_data = ref.rollout(
        12, lambda td: td.set("action", chunk.clone()), break_when_any_done=False
    )
    env = TransformedEnv(
        fetch(), LatentActionTransform(ConstantChunkDecoder(chunk), execution=path)
    )
    env.set_seed(3)
    data = env.rollout(12, _zero_latent(1), break_when_any_done=False)
    assert env.transform._select_path() == path
    for key in ("observation", "achieved_goal", "desired_goal", "done", "truncated"):
        assert torch.equal(data["next", key], ref_data["next", key]), key
    assert torch.equal(data["next", "reward"], ref_data["next", "reward"].sum(1))
    assert (data["next", "chunk_length"] == 5).all()
    assert data["next", "done"].sum() == 1  # 12 chunks of 5 cross the 50-step limit once


# -- variable lengths vs a hand-written loop ---------------------------------------------
def test_variable_lengths_in_batch_equal_hand_loop():
    dec = ActionRepeatDecoder(action_dim=4, max_repeat=9)
    z = torch.tensor([[0.3, -0.2, 0.5, 1.0, -1.0], [-0.4, 0.6, -0.1, -1.0, 1.5]])
    actions, lengths = dec.decode(z)
    assert lengths.tolist() == [3, 8]
    env = TransformedEnv(fetch(num_envs=2, seed=5), LatentActionTransform(dec))
    td = env.reset()
    out = env.step(td.set("action", z))["next"]

    hand = fetch(num_envs=2, seed=5)
    hand.reset()
    for i, sub in enumerate(hand._envs):
        # one env at a time, one primitive step at a time, as a user would write it
        sub_td = TensorDict({}, [])  # a gym env keeps its state itself
        total, k = torch.zeros(1), 0
        for t in range(int(lengths[i])):
            sub_td = sub.step(sub_td.set("action", actions[i, t]))
            nxt = sub_td["next"]
            total += nxt["reward"]
            k += 1
            if nxt["done"].any():
                break
            sub_td = sub.step_mdp(sub_td)
        assert out["chunk_length"][i].item() == k
        assert torch.equal(out["reward"][i], total)
        assert torch.equal(out["observation"][i], nxt["observation"])
        assert torch.equal(out["achieved_goal"][i], nxt["achieved_goal"])
        assert torch.equal(out["done"][i], nxt["done"])
    env.close()
    hand.close()


def test_decoder_min_length_floors_the_executed_macro():
    """``decoder.min_length`` runs at least that many decoded steps, the rest as decoded."""
    dec = ActionRepeatDecoder(action_dim=4, max_repeat=9)
    z = torch.tensor([[0.3, -0.2, 0.5, 1.0, -1.0], [-0.4, 0.6, -0.1, -1.0, 1.5]])
    assert dec.decode(z)[1].tolist() == [3, 8]
    dec.min_length = 5
    transform = LatentActionTransform(dec)
    actions, lengths = transform.decode(z)
    assert lengths.tolist() == [5, 8]
    env = TransformedEnv(fetch(num_envs=2, seed=5), transform)
    out = env.step(env.reset().set("action", z))["next"]
    assert out["chunk_length"].squeeze(-1).tolist() == [5, 8]
    env.close()
    with pytest.raises(ValueError, match=r"min_length must be a whole number in \[1, 9\]"):
        dec.min_length = 10


# -- early done inside a chunk, semi-MDP discount, stacks -------------------------------
@pytest.mark.parametrize("path", ["gym", "generic"])
def test_early_done_stops_chunk_without_extra_steps(path):
    env = TransformedEnv(
        fetch(max_episode_steps=7),
        LatentActionTransform(
            ConstantChunkDecoder(_chunk(5)), execution=path, stack_steps=True, gamma=0.9
        ),
    )
    env.set_seed(0)
    data = env.rollout(5, _zero_latent(1))  # stops at the first done
    assert data["next", "chunk_length"].squeeze(-1).tolist() == [5, 2]
    assert data["next", "truncated"].squeeze(-1).tolist() == [False, True]
    # the env was not stepped after its done
    assert env.base_env._env.get_wrapper_attr("_elapsed_steps") == 7
    mask = data["next", "chunk", "mask"]
    assert mask.sum(-1).tolist() == [5, 2]
    stack_r = data["next", "chunk", "reward"]
    assert (stack_r[~mask] == 0).all()
    assert torch.equal(data["next", "reward"], stack_r.sum(1))
    assert torch.allclose(
        data["next", "chunk_discount"], 0.9 ** data["next", "chunk_length"].float()
    )
    # the last stacked observation of a chunk is the chunk's final observation
    last = data["next", "chunk", "observation"][1, 1]
    assert torch.equal(last, data["next", "observation"][1])


def test_discounted_reward_mode():
    dec = ConstantChunkDecoder(_chunk(6))
    env = TransformedEnv(
        fetch(sparse=False),
        LatentActionTransform(dec, reward_mode="discounted", gamma=0.8, stack_steps=True),
    )
    env.set_seed(1)
    data = env.rollout(3, _zero_latent(1))
    stack = data["next", "chunk", "reward"]
    w = (0.8 ** torch.arange(6.0)).view(6, 1)
    assert torch.allclose(data["next", "reward"], (stack * w).sum(1))
    assert not torch.allclose(data["next", "reward"], stack.sum(1))


# -- fast paths == generic path -----------------------------------------------------------
def test_gym_fast_path_equals_generic_with_resets_and_stacks():
    dec = ActionRepeatDecoder(action_dim=4, max_repeat=8)
    results = []
    for path in ("gym", "generic"):
        env = TransformedEnv(
            fetch(max_episode_steps=13, sparse=False),
            LatentActionTransform(dec, execution=path, stack_steps=True),
        )
        env.set_seed(2)
        results.append(env.rollout(12, _random_latent(5, seed=0), break_when_any_done=False))
    fast, generic = results
    assert fast["next", "done"].any()
    assert set(fast["next", "chunk_length"].flatten().tolist()) != {8}
    _assert_td_equal(fast, generic)


def test_step_chunk_fast_path_equals_generic():
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=12)
    results = []
    for path in ("step_chunk", "generic"):
        base = make_env("ContinuousWorld-DownOnly", num_envs=6, seed=0, max_episode_steps=25)
        env = TransformedEnv(base, LatentActionTransform(dec, execution=path, stack_steps=True))
        env.set_seed(0)
        results.append(
            env.rollout(8, _random_latent(3, seed=1, scale=3.0), break_when_any_done=False)
        )
        assert env.transform._select_path() == path
    fast, generic = results
    assert fast["next", "done"].any()
    _assert_td_equal(fast, generic)


def test_auto_path_selection():
    dec = ConstantChunkDecoder(_chunk(3, dim=2))
    cw = TransformedEnv(
        make_env("ContinuousWorld-DownOnly", num_envs=2), LatentActionTransform(dec)
    )
    assert cw.transform._select_path() == "step_chunk"
    cw2 = TransformedEnv(
        make_env("ContinuousWorld-DownOnly", num_envs=2),
        Compose(StepCounter(), LatentActionTransform(dec)),
    )
    assert cw2.transform[-1]._select_path() == "generic"
    dec4 = ConstantChunkDecoder(_chunk(3))
    assert TransformedEnv(fetch(), LatentActionTransform(dec4)).transform._select_path() == "gym"
    with pytest.raises(ValueError, match="step_chunk"):
        TransformedEnv(fetch(), LatentActionTransform(dec4, execution="step_chunk")).rollout(1)


# -- other transforms, batched envs, collectors ---------------------------------------------
def test_transforms_before_and_after_on_fetch():
    dec = ConstantChunkDecoder(_chunk(4))
    env = TransformedEnv(
        fetch(max_episode_steps=10),
        Compose(StepCounter(), LatentActionTransform(dec), RewardSum(), InitTracker()),
    )
    check_env_specs(env)
    env.set_seed(0)
    data = env.rollout(5, _zero_latent(1))
    assert data["next", "step_count"].squeeze(-1).tolist() == [4, 8, 10]  # primitive steps
    assert torch.allclose(data["next", "episode_reward"][-1], data["next", "reward"].sum(0))
    assert data["is_init"].squeeze(-1).tolist() == [True, False, False]


def test_double_to_float_before_and_after():
    from torchrl.envs import GymEnv

    dec = ConstantChunkDecoder(_chunk(3))
    before = TransformedEnv(
        GymEnv("FetchReach-v4"),
        Compose(DoubleToFloat(), LatentActionTransform(dec, stack_steps=True)),
    )
    check_env_specs(before)
    after = TransformedEnv(
        GymEnv("FetchReach-v4"), Compose(LatentActionTransform(dec), DoubleToFloat())
    )
    check_env_specs(after)
    assert after.rollout(2, _zero_latent(1))["next", "observation"].dtype == torch.float32
    assert after.transform[0]._select_path() == "gym"


def test_serial_and_parallel_env_match_and_pass_specs():
    dec = ActionRepeatDecoder(action_dim=4, max_repeat=6)
    make = functools.partial(make_env, "FetchReach", max_episode_steps=9)
    datas = []
    for base in (SerialEnv(2, make), ParallelEnv(2, make, mp_start_method="fork")):
        env = TransformedEnv(base, LatentActionTransform(dec, stack_steps=True))
        assert env.transform._select_path() == "generic"
        check_env_specs(env)
        env.set_seed(4)
        datas.append(env.rollout(4, _random_latent(5, seed=2), break_when_any_done=False))
        env.close()
    serial, par = datas
    assert serial.batch_size == (2, 4)
    assert serial["next", "done"].any()  # 9-step episodes: chunks stop early and auto-reset
    _assert_td_equal(serial, par)


def test_continuous_world_batched_specs_and_sync_collector():
    dec = RawChunkDecoder(action_dim=2, chunk_length=4)
    env = TransformedEnv(
        make_env("ContinuousWorld-DownOnly", num_envs=8, seed=0, max_episode_steps=20),
        LatentActionTransform(dec, stack_steps=True),
        RewardSum(),
    )
    check_env_specs(env)
    collector = Collector(env, None, frames_per_batch=32, total_frames=64)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2
    assert batches[0]["action"].shape == (8, 4, 8)
    assert (batches[0]["next", "chunk_length"] >= 1).all()


def _make_transformed_fetch():
    return TransformedEnv(
        make_env("FetchReach", max_episode_steps=10),
        LatentActionTransform(ConstantChunkDecoder(_chunk(5))),
    )


@pytest.mark.slow  # starts two worker processes (~15 s on an idle core)
def test_multisync_collector_two_workers():
    collector = MultiSyncCollector(
        [_make_transformed_fetch, _make_transformed_fetch],
        None,
        frames_per_batch=8,
        total_frames=8,
        cat_results="stack",
    )
    batches = list(collector)
    collector.shutdown()
    data = batches[0]
    assert data["next", "chunk_length"].flatten().tolist() == [5] * 8
    assert data["action"].shape[-1] == 1


# -- specs, errors, checkpoints, state_dict -------------------------------------------------
def test_latent_spec_bounds():
    dec = RawChunkDecoder(action_dim=4, chunk_length=2)
    env = TransformedEnv(fetch(), LatentActionTransform(dec, latent_low=-2.0, latent_high=1.0))
    spec = env.action_spec
    assert spec.shape == (8,)
    assert (spec.space.low == -2).all() and (spec.space.high == 1).all()
    default = TransformedEnv(fetch(), LatentActionTransform(dec)).action_spec
    assert (default.space.low == -3).all() and (default.space.high == 3).all()


def test_nan_latent_names_env_index():
    dec = RawChunkDecoder(action_dim=2, chunk_length=3)
    env = TransformedEnv(
        make_env("ContinuousWorld-DownOnly", num_envs=4), LatentActionTransform(dec)
    )
    td = env.reset()
    z = torch.zeros(4, 6)
    z[2, 1] = float("nan")
    with pytest.raises(LatentActionError, match=r"env index \[2\]"):
        env.step(td.set("action", z))
    z[2, 1] = float("inf")
    with pytest.raises(LatentActionError, match="NaN or inf"):
        env.step(td.set("action", z))


def test_out_of_bounds_clip_or_raise():
    dec = RawChunkDecoder(action_dim=2, chunk_length=1, action_low=-5.0, action_high=5.0)
    base = make_env("ContinuousWorld-DownOnly", num_envs=2)
    strict = LatentActionTransform(
        dec, latent_low=-1.0, latent_high=1.0, out_of_bounds="raise", check_bounds=False
    )
    with pytest.warns(UserWarning, match="other action bounds"):
        env = TransformedEnv(base, strict)
    td = env.reset()
    with pytest.raises(LatentActionError, match=r"env index \[1\]"):
        env.step(td.set("action", torch.tensor([[0.5, 0.5], [0.5, 1.5]])))
    clip = LatentActionTransform(dec, latent_low=-1.0, latent_high=1.0)
    actions, _ = clip.decode(torch.tensor([[0.5, 4.0]]))
    assert actions[0, 0].tolist() == [0.5, 1.0]


def test_action_dim_mismatch_at_attach_time():
    dec = RawChunkDecoder(action_dim=3, chunk_length=2)
    with pytest.raises(SpecMismatchError, match="size 3.*size 2"):
        TransformedEnv(make_env("ContinuousWorld-DownOnly", num_envs=2), LatentActionTransform(dec))


def test_from_checkpoint_checks_size_and_bounds(tmp_path):
    path = tmp_path / "dec.pt"
    save_decoder(RawChunkDecoder(action_dim=4, chunk_length=3), path)
    t = LatentActionTransform.from_checkpoint(path, env=fetch(), stack_steps=True)
    env = TransformedEnv(fetch(), t)
    assert env.rollout(2, _zero_latent(12))["next", "chunk_length"].flatten().tolist() == [3, 3]
    with pytest.raises(SpecMismatchError, match="size 4.*size 2"):
        LatentActionTransform.from_checkpoint(path, env=make_env("ContinuousWorld-DownOnly"))
    wide = tmp_path / "wide.pt"
    save_decoder(
        RawChunkDecoder(action_dim=4, chunk_length=3, action_low=-2.0, action_high=2.0), wide
    )
    with pytest.raises(SpecMismatchError, match=r"action low: env \[-1\.0.*vs decoder \[-2\.0"):
        LatentActionTransform.from_checkpoint(wide, env=fetch())
    # without an env the same check runs when the transform is attached
    with pytest.raises(SpecMismatchError, match="action high"):
        TransformedEnv(fetch(), LatentActionTransform.from_checkpoint(wide))


def test_state_dict_carries_decoder():
    from easrl.decoders.simple import ConstantChunkDecoder as C

    env = TransformedEnv(fetch(), LatentActionTransform(C(_chunk(3, seed=1))))
    other = TransformedEnv(fetch(), LatentActionTransform(C(_chunk(3, seed=2))))
    sd = env.state_dict()
    assert any(k.endswith("decoder.chunk") for k in sd)
    other.load_state_dict(sd)
    assert torch.equal(other.transform.decoder.chunk, env.transform.decoder.chunk)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a GPU")
def test_decoder_on_other_device():
    dec = RawChunkDecoder(action_dim=2, chunk_length=3).cuda()
    env = TransformedEnv(
        make_env("ContinuousWorld-DownOnly", num_envs=3), LatentActionTransform(dec)
    )
    data = env.rollout(2)
    assert data["next", "observation"].device.type == "cpu"


# -- README section -------------------------------------------------------------------------
def test_readme_section_runs(tmp_path, monkeypatch):
    text = (REPO / "docs" / "transform_readme_section.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README section must hold a python code block"
    monkeypatch.chdir(tmp_path)
    save_decoder(ActionRepeatDecoder(action_dim=4, max_repeat=10), tmp_path / "decoder.pt")
    namespace: dict = {}
    exec(compile(blocks[0], "transform_readme_section.md", "exec"), namespace)  # noqa: S102
    assert namespace["data"]["next", "chunk_length"].ndim == 2


# -- defaults, repr, the guarded gym fast path ----------------------------------------------
def test_check_bounds_defaults_agree_with_the_hydra_config():
    from config_store import torchrl_configs

    with torchrl_configs():  # importing it registers TorchRL's groups: keep them out after
        from easrl.transform_config import LatentActionTransformConfig

    assert LatentActionTransform(RawChunkDecoder(action_dim=2, chunk_length=2)).check_bounds
    assert LatentActionTransformConfig.check_bounds is True
    wide = RawChunkDecoder(action_dim=2, chunk_length=2, action_low=-5.0, action_high=5.0)
    with pytest.raises(SpecMismatchError, match=r"other action bounds.*-5\.0"):
        TransformedEnv(
            make_env("ContinuousWorld-DownOnly", num_envs=2), LatentActionTransform(wide)
        )


def test_repr_names_sizes_decoder_and_path():
    dec = RawChunkDecoder(action_dim=4, chunk_length=3)
    t = LatentActionTransform(dec)
    assert repr(t).startswith(
        "LatentActionTransform(latent_dim=12, max_length=3, decoder='raw_chunk', "
        "execution='auto', reward_mode='sum'"
    )
    env = TransformedEnv(fetch(), LatentActionTransform(dec))
    assert "execution='auto: gym'" in repr(env.transform)


class _DoubledRewardGymEnv(GymEnv):
    """A wrapper that changes its rewards in read_reward, which the raw-gym path bypasses."""

    def read_reward(self, reward):
        return super().read_reward(reward) * 2


def _reach_rollout(base, **kwargs):
    env = TransformedEnv(base, LatentActionTransform(ConstantChunkDecoder(_chunk(4)), **kwargs))
    env.set_seed(0)
    return env, env.rollout(6, _zero_latent(1), break_when_any_done=False)


def test_gym_fast_path_is_not_taken_when_it_would_bypass_the_wrapper():
    with pytest.warns(UserWarning, match="overrides read_reward, which the path bypasses"):
        env, data = _reach_rollout(_DoubledRewardGymEnv("FetchReach-v4"))
    assert env.transform._select_path() == "generic"
    _, generic = _reach_rollout(_DoubledRewardGymEnv("FetchReach-v4"), execution="generic")
    _assert_td_equal(data, generic)
    _, plain = _reach_rollout(GymEnv("FetchReach-v4"))
    torch.testing.assert_close(data["next", "reward"], 2 * plain["next", "reward"])
    with pytest.raises(ValueError, match="execution='gym' cannot run on this env"):
        _reach_rollout(_DoubledRewardGymEnv("FetchReach-v4"), execution="gym")


def test_gym_fast_path_needs_the_verified_torchrl(monkeypatch):
    import torchrl

    monkeypatch.setattr(torchrl, "__version__", "0.99.0")
    with pytest.warns(
        UserWarning, match=r"verified with torchrl 0\.14\.x and this is torchrl 0\.99"
    ):
        env, data = _reach_rollout(GymEnv("FetchReach-v4"))
    assert env.transform._select_path() == "generic"
    forced, fast = _reach_rollout(GymEnv("FetchReach-v4"), execution="gym")  # the user insists
    assert forced.transform._select_path() == "gym"
    _assert_td_equal(data, fast)
