"""Sub-macro relabelling: pieces of executed macro actions as critic transitions."""

import functools

import pytest
import torch
from config_helpers import sac_config
from torchrl.data import Bounded
from torchrl.envs import TransformedEnv

from easrl.agents.networks import MacroFeatures
from easrl.agents.sac import make_sac
from easrl.agents.sub_macro import MACRO_FEATURES_KEY, SubMacroRelabeller, macro_features
from easrl.decoders.simple import ActionRepeatDecoder
from easrl.envs import make_env
from easrl.envs.fetch import fetch_compute_reward
from easrl.transform import LatentActionTransform

GAMMA = 0.9


@pytest.fixture(scope="module")
def fetch_macros():
    """Six macro transitions of FetchReach (dense reward) with per-step stacks."""
    dec = ActionRepeatDecoder(action_dim=4, max_repeat=6)
    env = TransformedEnv(
        make_env("FetchReach", sparse=False, max_episode_steps=50),
        LatentActionTransform(dec, reward_mode="discounted", gamma=GAMMA, stack_steps=True),
    )
    env.set_seed(3)
    gen = torch.Generator().manual_seed(0)
    spec = env.action_spec

    def policy(td):
        td.set("action", spec.rand().uniform_(-1, 1, generator=gen) * 3)
        return td

    data = env.rollout(6, policy)
    env.close()
    return dec, data


def _relabeller(dec, reward_fn=None, seed=0, samples=16):
    return SubMacroRelabeller(
        dec,
        samples=samples,
        gamma=GAMMA,
        reward_mode="discounted",
        reward_fn=reward_fn,
        generator=torch.Generator().manual_seed(seed),
    )


def test_pieces_match_the_executed_steps(fetch_macros):
    dec, data = fetch_macros
    k = data["next", "chunk_length"].reshape(-1)
    assert (k >= 2).all()
    out = _relabeller(dec).relabel(data)
    assert out.shape[0] == 16 * int((k >= 2).sum())
    assert ("next", "chunk") not in out.keys(True) and "chunk" not in out.keys()
    n = out["next", "chunk_length"].reshape(-1)
    assert (n >= 1).all()
    stacks = data["next", "chunk", "observation"]  # [T, L, obs]
    actions, _ = dec.decode(data["action"])
    for row in range(out.shape[0]):
        obs = out["observation"][row]
        # find the source transition and start step: the state equals a stacked one
        found = False
        for t in range(data.shape[0]):
            starts = [data["observation"][t]] + list(stacks[t, : int(k[t]) - 1])
            for i, s in enumerate(starts):
                stop = i + int(n[row])
                if not torch.equal(s, obs) or stop > int(k[t]):
                    continue
                if not torch.equal(out["next", "observation"][row], stacks[t, stop - 1]):
                    continue
                found = True
                r = data["next", "chunk", "reward"][t, i:stop, 0]
                w = GAMMA ** torch.arange(float(stop - i))
                torch.testing.assert_close(out["next", "reward"][row, 0], (r * w).sum())
                want = torch.cat([actions[t, i:stop].sum(0), torch.tensor([(stop - i) / 6])])
                torch.testing.assert_close(out[MACRO_FEATURES_KEY][row], want)
                ends = stop == int(k[t])
                assert bool(out["next", "done"][row]) == (ends and bool(data["next", "done"][t]))
        assert found, f"piece {row} matches no executed sub-sequence"


def test_reward_fn_path_equals_the_env_rewards(fetch_macros):
    """Recomputing rewards from the stacked achieved goals gives the env's own rewards."""
    dec, data = fetch_macros
    fn = functools.partial(fetch_compute_reward, "FetchReach-v4", reward_type="dense")
    from_env = _relabeller(dec, seed=1).relabel(data)
    recomputed = _relabeller(dec, reward_fn=fn, seed=1).relabel(data)
    torch.testing.assert_close(from_env["next", "reward"], recomputed["next", "reward"])


def test_hindsight_goal_is_kept_and_rewards_follow_it(fetch_macros):
    dec, data = fetch_macros
    relabelled = data.clone()
    goal = data["next", "achieved_goal"][-1].expand_as(data["desired_goal"]).clone()
    relabelled.set("desired_goal", goal)
    relabelled.set(("next", "desired_goal"), goal.clone())
    fn = functools.partial(fetch_compute_reward, "FetchReach-v4", reward_type="dense")
    out = _relabeller(dec, reward_fn=fn).relabel(relabelled)
    assert torch.equal(out["desired_goal"], goal[:1].expand_as(out["desired_goal"]))
    assert torch.equal(out["next", "desired_goal"], out["desired_goal"])
    original = _relabeller(dec, reward_fn=fn).relabel(data)
    assert not torch.allclose(out["next", "reward"], original["next", "reward"])


def test_length_one_macros_give_no_pieces():
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=4)
    from tensordict import TensorDict

    td = TensorDict(
        {
            "observation": torch.zeros(3, 2),
            "action": torch.zeros(3, 3),
            ("next", "chunk_length"): torch.ones(3, 1, dtype=torch.long),
            ("next", "chunk", "mask"): torch.zeros(3, 4, dtype=torch.bool),
        },
        [3],
    )
    out = SubMacroRelabeller(dec, samples=4).relabel(td)
    assert out.shape == (0,)
    assert MACRO_FEATURES_KEY in out.keys()


def test_whole_macro_features_equal_the_critics_own():
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=4)
    z = torch.tensor([[0.5, -0.25, 10.0], [0.1, 0.2, -10.0]])
    _, k = dec.decode(z)
    actions, _ = dec.decode(z)
    ours = macro_features(actions, torch.zeros_like(k), k)
    theirs = MacroFeatures(dec, include_latent=False)(z)
    torch.testing.assert_close(ours, theirs)


def test_critic_reads_precomputed_features_and_actor_ignores_them():
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=4)
    spec = Bounded(-3.0, 3.0, shape=(3,))
    agent = make_sac(
        {"observation": 4},
        spec,
        sac_config(hidden=[16]),
        macro_decoder=dec,
        macro_only=True,
        precomputed_features=True,
    )
    qnet = agent.loss.qvalue_network
    from tensordict import TensorDict

    z = spec.rand((5,))
    td = TensorDict({"observation": torch.randn(5, 4), "action": z}, [5])
    params = agent.loss.qvalue_network_params[0]
    with params.to_module(qnet):
        from_z = qnet(td.clone())["state_action_value"]
        given = td.clone()
        given[MACRO_FEATURES_KEY] = MacroFeatures(dec, include_latent=False)(z)
        torch.testing.assert_close(qnet(given)["state_action_value"], from_z)
        given[MACRO_FEATURES_KEY] = given[MACRO_FEATURES_KEY] + 1.0
        assert not torch.allclose(qnet(given)["state_action_value"], from_z)
    # the actor's loss scores its own fresh latents, never the stored features
    batch = TensorDict(
        {
            "observation": torch.randn(8, 4),
            "action": spec.rand((8,)),
            MACRO_FEATURES_KEY: torch.randn(8, 3),
        },
        [8],
    )
    torch.manual_seed(0)
    loss_a, _ = agent.loss.actor_loss(batch)
    torch.manual_seed(0)
    loss_b, _ = agent.loss.actor_loss(batch.exclude(MACRO_FEATURES_KEY))
    torch.testing.assert_close(loss_a, loss_b)


def test_precomputed_features_need_a_macro_only_critic():
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=4)
    spec = Bounded(-3.0, 3.0, shape=(3,))
    with pytest.raises(ValueError, match="include_latent=False"):
        make_sac(
            {"observation": 4},
            spec,
            sac_config(hidden=[16]),
            macro_decoder=dec,
            precomputed_features=True,
        )


def _finished_episode(data):
    """``data`` as one episode that ends at its last transition."""
    episode = data.clone()
    done = torch.zeros_like(episode["next", "done"])
    done[-1] = True
    episode.set(("next", "done"), done)
    return episode


def test_replay_relabelling_stores_the_batch_then_her_copies_then_all_pieces(fetch_macros):
    """The chain SAC stores: whole macros (batch, then HER copies) first, then their pieces,
    each step drawing from its own generator as the steps alone would."""
    from easrl.agents.her import HindsightRelabeller
    from easrl.agents.relabel import ReplayRelabelling

    dec, data = fetch_macros
    episode = _finished_episode(data)
    fn = functools.partial(fetch_compute_reward, "FetchReach-v4", reward_type="dense")

    def her():
        return HindsightRelabeller(fn, k=2, gamma=GAMMA, generator=torch.Generator().manual_seed(5))

    chain = ReplayRelabelling(her(), _relabeller(dec, reward_fn=fn, seed=7, samples=3))
    assert chain.needs_step_stacks
    parts = chain(episode)
    T = episode.shape[0]
    assert [p.shape[0] for p in parts] == [T, 2 * T, 3 * T, 3 * 2 * T]
    assert all(MACRO_FEATURES_KEY in p.keys() and "chunk" not in p.keys() for p in parts)
    # the same steps by hand, in the same order
    copies = her().relabel_episode(episode)
    pieces = _relabeller(dec, reward_fn=fn, seed=7, samples=3)
    expected = [pieces(episode), pieces(copies)]
    for got, want in zip(parts, [expected[0][0], expected[1][0], expected[0][1], expected[1][1]]):
        assert (got == want).all()
    # an unfinished episode adds no HER copies until it ends
    assert len(ReplayRelabelling(her())(data)) == 1


def test_keep_batch_leaves_an_on_policy_batch_as_collected(fetch_macros):
    from easrl.agents.relabel import KeepBatch

    _, data = fetch_macros
    (kept,) = KeepBatch()(data)
    assert kept is data and not KeepBatch.needs_step_stacks
