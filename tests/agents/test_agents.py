"""SMDP value targets against hand computations, macro-level HER, the agent builders."""

import functools

import pytest
import torch
from config_helpers import ppo_config, sac_config
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.objectives.value import GAE, TD0Estimator

from easrl.agents.her import EpisodeSplitter, HindsightRelabeller
from easrl.agents.networks import MacroFeatures, make_actor, make_qvalue
from easrl.agents.ppo import make_ppo
from easrl.agents.sac import make_sac
from easrl.agents.smdp import smdp_gae, smdp_td0_target, use_smdp_discount
from easrl.decoders.simple import ActionRepeatDecoder
from easrl.envs.fetch import fetch_compute_reward


def _transitions(T=6, seed=0):
    g = torch.Generator().manual_seed(seed)
    done = torch.zeros(T, 1, dtype=torch.bool)
    done[2] = True  # an episode boundary in the middle
    term = done.clone()
    return TensorDict(
        {
            "obs": torch.randn(T, 3, generator=g),
            ("next", "obs"): torch.randn(T, 3, generator=g),
            ("next", "reward"): torch.randn(T, 1, generator=g),
            ("next", "done"): done,
            ("next", "terminated"): term,
            ("next", "chunk_length"): torch.tensor([[1], [4], [2], [7], [3], [5]]),
        },
        [T],
    )


def test_td0_smdp_target_matches_hand_computation():
    td = _transitions()
    next_value = torch.randn(6, 1)
    est = use_smdp_discount(TD0Estimator(gamma=0.9, value_network=None))
    got = est.value_estimate(td, next_value=next_value)
    r, k = td["next", "reward"], td["next", "chunk_length"]
    term = td["next", "terminated"]
    by_hand = r + (0.9 ** k.float()) * next_value * (~term).float()
    torch.testing.assert_close(got, by_hand)
    torch.testing.assert_close(got, smdp_td0_target(r, next_value, k, term, 0.9))
    # the flag falls back to a constant gamma per policy step
    const = use_smdp_discount(TD0Estimator(gamma=0.9, value_network=None), enabled=False)
    got_const = const.value_estimate(td, next_value=next_value)
    torch.testing.assert_close(got_const, r + 0.9 * next_value * (~term).float())
    assert not torch.allclose(got, got_const)


@pytest.mark.parametrize("vectorized", [True, False])
def test_gae_smdp_matches_reference_loop(vectorized):
    td = _transitions()
    value_net = torch.nn.Linear(3, 1)
    from torchrl.modules import ValueOperator

    critic = ValueOperator(value_net, in_keys=["obs"])
    gae = use_smdp_discount(GAE(gamma=0.9, lmbda=0.8, value_network=critic, vectorized=vectorized))
    gae.set_keys(value="state_value")
    with torch.no_grad():
        out = gae(td.clone().unsqueeze(0)).squeeze(0)
        v, nv = value_net(td["obs"]), value_net(td["next", "obs"])
    adv, target = smdp_gae(
        td["next", "reward"],
        v,
        nv,
        td["next", "chunk_length"],
        td["next", "done"],
        td["next", "terminated"],
        0.9,
        0.8,
    )
    torch.testing.assert_close(out["advantage"], adv, rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(out["value_target"], target, rtol=1e-4, atol=1e-5)


def test_sac_loss_uses_gamma_power_k():
    spec = Bounded(-1.0, 1.0, shape=(2,))
    agent = make_sac({"observation": 3}, spec, sac_config(hidden=[8], gamma=0.5))
    td = TensorDict(
        {
            ("next", "chunk_length"): torch.tensor([[1], [3]]),
            ("next", "reward"): torch.zeros(2, 1),
            ("next", "done"): torch.zeros(2, 1, dtype=torch.bool),
            ("next", "terminated"): torch.zeros(2, 1, dtype=torch.bool),
        },
        [2],
    )
    got = agent.loss.value_estimator.value_estimate(td, next_value=torch.ones(2, 1))
    assert got.flatten().tolist() == [0.5, 0.125]


def _sac_batch(spec, max_length, B=16):
    """A random batch of macro transitions for one SAC update (4-D observations)."""
    return TensorDict(
        {
            "observation": torch.randn(B, 4),
            "action": spec.rand((B,)),
            ("next", "observation"): torch.randn(B, 4),
            ("next", "reward"): torch.randn(B, 1),
            ("next", "chunk_length"): torch.randint(1, max_length + 1, (B, 1)),
            ("next", "done"): torch.zeros(B, 1, dtype=torch.bool),
            ("next", "terminated"): torch.zeros(B, 1, dtype=torch.bool),
        },
        [B],
    )


def test_sac_update_changes_actor_and_critic():
    spec = Bounded(-3.0, 3.0, shape=(5,))
    agent = make_sac({"observation": 4}, spec, sac_config(hidden=[16], batch_size=8))
    td = _sac_batch(spec, max_length=8)
    before = [p.detach().clone() for p in agent.loss.parameters()]
    stats = agent.update(td)
    assert set(stats) >= {"loss_qvalue", "loss_actor", "alpha"}
    changed = [not torch.equal(b, p) for b, p in zip(before, agent.loss.parameters())]
    assert sum(changed) >= 3


def test_a_critic_only_update_leaves_actor_and_alpha_alone():
    spec = Bounded(-3.0, 3.0, shape=(5,))
    agent = make_sac({"observation": 4}, spec, sac_config(hidden=[16], batch_size=8))
    td = _sac_batch(spec, max_length=8)
    loss = agent.loss
    actor = [p.detach().clone() for p in loss.actor_network_params.values(True, True)]
    critic = [p.detach().clone() for p in loss.qvalue_network_params.values(True, True)]
    target = [p.detach().clone() for p in loss.target_qvalue_network_params.values(True, True)]
    alpha = loss.log_alpha.detach().clone()
    stats = agent.update(td, update_actor=False)
    assert set(stats) == {"loss_qvalue"}
    after = list(loss.actor_network_params.values(True, True))
    assert all(torch.equal(b, p) for b, p in zip(actor, after))
    assert torch.equal(alpha, loss.log_alpha)
    after = list(loss.qvalue_network_params.values(True, True))
    assert any(not torch.equal(b, p) for b, p in zip(critic, after))
    after = list(loss.target_qvalue_network_params.values(True, True))
    assert any(not torch.equal(b, p) for b, p in zip(target, after))  # targets follow
    assert "step" not in agent.optimizers["actor"].state_dict()["state"].get(0, {})


def test_ppo_update_runs_on_a_batch():
    spec = Bounded(-3.0, 3.0, shape=(3,))
    agent = make_ppo({"observation": 4}, spec, ppo_config(hidden=[8], minibatch_size=8, epochs=2))
    N, T = 2, 8
    with torch.no_grad():
        td = agent.actor(TensorDict({"observation": torch.randn(N, T, 4)}, [N, T]))
    td["next"] = TensorDict(
        {
            "observation": torch.randn(N, T, 4),
            "reward": torch.randn(N, T, 1),
            "done": torch.zeros(N, T, 1, dtype=torch.bool),
            "terminated": torch.zeros(N, T, 1, dtype=torch.bool),
            "chunk_length": torch.randint(1, 5, (N, T, 1)),
        },
        [N, T],
    )
    stats = agent.update(td)
    assert "advantage" in td.keys() and set(stats) >= {"loss_objective", "loss_critic"}


def test_goal_conditioned_networks_read_goal_offset():
    keys = {"observation": 10, "desired_goal": 3, "achieved_goal": 3}
    actor = make_actor(keys, Bounded(-1.0, 1.0, shape=(4,)), hidden=[8])
    q = make_qvalue(keys, 4, hidden=[8])
    td = TensorDict({k: torch.randn(5, n) for k, n in keys.items()}, [5])
    td = q(actor(td))
    assert td["action"].shape == (5, 4) and td["state_action_value"].shape == (5, 1)


def _macro_episode(T=5, L=4):
    torch.manual_seed(0)
    ag = torch.randn(T, L, 3) * 0.1
    k = torch.tensor([[4], [2], [3], [1], [4]])
    mask = torch.arange(L)[None, :] < k
    ag = ag * mask[..., None]  # zeros after the stop, like the transform's stacks
    last = ag[torch.arange(T), (k.squeeze(-1) - 1)]
    goal = torch.full((T, 3), 0.05)
    return TensorDict(
        {
            "desired_goal": goal,
            ("next", "desired_goal"): goal.clone(),
            ("next", "achieved_goal"): last,
            ("next", "chunk", "achieved_goal"): ag,
            ("next", "chunk_length"): k,
            ("next", "reward"): torch.zeros(T, 1),
        },
        [T],
    )


@pytest.mark.parametrize("mode", ["sum", "discounted"])
def test_her_recomputes_chunk_reward_from_stacked_steps(mode):
    ep = _macro_episode()
    reward_fn = functools.partial(fetch_compute_reward, "FetchReach-v4", reward_type="dense")
    her = HindsightRelabeller(
        reward_fn, k=3, reward_mode=mode, gamma=0.9, generator=torch.Generator().manual_seed(1)
    )
    out = her.relabel_episode(ep)
    assert out.shape == (15,)
    for i in range(15):
        t = i % 5
        g = out["desired_goal"][i]
        assert torch.equal(g, out["next", "desired_goal"][i])
        # the new goal is the achieved goal at the end of a transition at or after t
        matches = [j for j in range(5) if torch.equal(ep["next", "achieved_goal"][j], g)]
        assert matches and max(matches) >= t
        k = int(ep["next", "chunk_length"][t])
        by_hand = sum(
            (0.9**j if mode == "discounted" else 1.0)
            * -float(torch.linalg.vector_norm(ep["next", "chunk", "achieved_goal"][t, j] - g))
            for j in range(k)
        )
        assert abs(float(out["next", "reward"][i]) - by_hand) < 1e-5


def test_her_primitive_transitions_and_original_goal_roundtrip():
    ep = _macro_episode()
    del ep["next", "chunk"]
    sparse = functools.partial(fetch_compute_reward, "FetchReach-v4")
    her = HindsightRelabeller(sparse, k=2)
    out = her.relabel_episode(ep)
    expected = sparse(out["next", "achieved_goal"], out["desired_goal"]).unsqueeze(-1)
    torch.testing.assert_close(out["next", "reward"], expected)
    # the last transition can only be relabelled with its own achieved goal: reward 0
    assert float(out["next", "reward"][4]) == 0.0


def test_episode_splitter_carries_tails_across_batches():
    sp = EpisodeSplitter()

    def batch(dones, offset):
        d = torch.tensor(dones, dtype=torch.bool).reshape(2, -1, 1)
        x = torch.arange(d.numel()).reshape(2, -1) + offset
        return TensorDict({("next", "done"): d, "x": x}, [2, d.shape[1]])

    eps = sp.add(batch([0, 0, 1, 0, 0, 0, 0, 0], 0))
    assert [e["x"].tolist() for e in eps] == [[0, 1, 2]]
    eps = sp.add(batch([1, 0, 0, 0, 0, 1, 0, 0], 100))
    assert sorted(e["x"].tolist() for e in eps) == [[3, 100], [4, 5, 6, 7, 104, 105]]


def test_macro_features_integrate_the_decoded_macro_action():
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=4)
    z = torch.tensor([[0.5, -0.25, 10.0], [0.5, -0.25, -10.0]])  # repeat 4x and 1x
    out = MacroFeatures(dec)(z)
    assert out.shape == (2, 6)
    torch.testing.assert_close(out[:, :3], z)
    torch.testing.assert_close(out[0, 3:], torch.tensor([2.0, -1.0, 1.0]))
    torch.testing.assert_close(out[1, 3:], torch.tensor([0.5, -0.25, 0.25]))


def test_sac_with_macro_features_keeps_the_decoder_frozen_and_trains():
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=4)
    spec = Bounded(-3.0, 3.0, shape=(3,))
    agent = make_sac({"observation": 4}, spec, sac_config(hidden=[16]), macro_decoder=dec)
    names = [n for n, _ in agent.loss.named_parameters()]
    assert not any("decoder" in n for n in names)
    assert not any("decoder" in k for k in agent.loss.state_dict())
    td = _sac_batch(spec, max_length=4)
    before = [p.detach().clone() for p in agent.loss.parameters()]
    stats = agent.update(td)
    assert all(torch.isfinite(torch.tensor(v)) for v in stats.values())
    changed = [not torch.equal(b, p) for b, p in zip(before, agent.loss.parameters())]
    assert sum(changed) >= 3


def _macro_transitions(spec: Bounded, reward: torch.Tensor) -> TensorDict:
    """Not-done macro transitions with 4-d observations, chunk lengths 1-4 and ``reward``."""
    B = reward.shape[0]
    return TensorDict(
        {
            "observation": torch.randn(B, 4),
            "action": spec.rand((B,)),
            ("next", "observation"): torch.randn(B, 4),
            ("next", "reward"): reward,
            ("next", "chunk_length"): torch.randint(1, 5, (B, 1)),
            ("next", "done"): torch.zeros(B, 1, dtype=torch.bool),
            ("next", "terminated"): torch.zeros(B, 1, dtype=torch.bool),
        },
        [B],
    )


def test_sac_targets_are_clipped_to_the_value_bounds():
    spec = Bounded(-1.0, 1.0, shape=(2,))
    td = _macro_transitions(spec, torch.linspace(-50.0, 50.0, 32)[:, None])
    free = make_sac({"observation": 4}, spec, sac_config(hidden=[16]))
    bounded = make_sac({"observation": 4}, spec, sac_config(hidden=[16]), value_bounds=(-20.0, 0.0))
    t_free = free.loss._compute_target_v2(td.clone())
    t_bounded = bounded.loss._compute_target_v2(td.clone())
    assert t_free.max() > 0 and t_free.min() < -20
    assert t_bounded.max() <= 0 and t_bounded.min() >= -20
    upper = make_sac({"observation": 4}, spec, sac_config(hidden=[16]), value_bounds=(None, 0.0))
    t_upper = upper.loss._compute_target_v2(td.clone())
    assert t_upper.max() <= 0 and t_upper.min() < -20
    with pytest.raises(ValueError, match="value_bounds"):
        make_sac({"observation": 4}, spec, sac_config(hidden=[16]), value_bounds=(1.0, 0.0))


def test_sac_without_the_kl_in_the_target_bootstraps_from_q_alone():
    """``algo.critic.kl_in_target=false``: alpha (and so the KL to the prior) leaves the TD target,
    but still weighs the actor's loss."""
    from easrl.decoders.skill_prior import StandardNormalPrior

    spec = Bounded(-3.0, 3.0, shape=(2,))
    td = _macro_transitions(spec, -torch.ones(16, 1))

    def targets(kl_in_target: bool, log_alpha: float) -> tuple[torch.Tensor, torch.Tensor]:
        torch.manual_seed(0)
        cfg = sac_config(hidden=[16], target_kl=1.0, kl_in_target=kl_in_target)
        agent = make_sac({"observation": 4}, spec, cfg, prior=StandardNormalPrior(2))
        agent.loss.log_alpha.data.fill_(log_alpha)
        torch.manual_seed(1)
        target = agent.loss._compute_target_v2(td.clone())
        torch.manual_seed(2)
        actor_loss, _ = agent.loss.actor_loss(td.clone())
        return target, actor_loss

    soft_low, actor_low = targets(True, -10.0)
    soft_high, actor_high = targets(True, 2.0)
    hard_low, hard_actor_low = targets(False, -10.0)
    hard_high, hard_actor_high = targets(False, 2.0)
    assert not torch.allclose(soft_low, soft_high)  # SAC's soft target moves with alpha
    assert torch.allclose(hard_low, hard_high)  # this one does not
    assert torch.allclose(hard_low, soft_low, atol=1e-3)  # alpha = e^-10: nearly the same
    assert torch.allclose(hard_actor_high, actor_high)  # the actor's loss keeps alpha * KL
    assert not torch.allclose(hard_actor_low, hard_actor_high)


def test_sac_q_init_sets_what_the_untrained_critics_score():
    """``q_init`` starts both critics (and their targets) at that value for every action."""
    spec = Bounded(-3.0, 3.0, shape=(3,))
    td = _sac_batch(spec, max_length=4)
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=4)
    for q_init in (None, -20.0):
        agent = make_sac(
            {"observation": 4},
            spec,
            sac_config(hidden=[16], q_init=q_init),
            macro_decoder=dec,
            macro_only=True,
        )
        scored = agent.loss.qvalue_network(td.select("observation", "action").clone())
        q = scored["state_action_value"]
        target_bias = agent.loss.target_qvalue_network_params.flatten_keys()
        out_bias = [v for k, v in target_bias.items() if k.endswith("bias") and v.shape[-1] == 1]
        if q_init is None:
            assert q.abs().max() < 5
        else:
            assert torch.allclose(q, torch.full_like(q, q_init), atol=5)
            assert torch.equal(out_bias[0], torch.full_like(out_bias[0], q_init))


def test_sac_entropy_target_scales_with_the_action_box():
    """'auto' is TorchRL's -dim on [-1, 1] and -dim + dim*log(3) on a [-3, 3] latent box."""
    import math

    primitive = make_sac({"observation": 4}, Bounded(-1.0, 1.0, shape=(4,)), sac_config(hidden=[8]))
    assert float(primitive.loss.target_entropy) == pytest.approx(-4.0)
    latent = make_sac({"observation": 4}, Bounded(-3.0, 3.0, shape=(7,)), sac_config(hidden=[8]))
    assert float(latent.loss.target_entropy) == pytest.approx(-7.0 + 7 * math.log(3.0), abs=1e-5)
    fixed = make_sac(
        {"observation": 4},
        Bounded(-3.0, 3.0, shape=(7,)),
        sac_config(hidden=[8], target_entropy="-2.5"),
    )
    assert float(fixed.loss.target_entropy) == pytest.approx(-2.5)
