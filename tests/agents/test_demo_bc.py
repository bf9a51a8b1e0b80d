"""Q-filtered behaviour cloning (algo.demos.bc_weight): the term, the filter, its gradient,
refusals."""

import pytest
import torch
from config_helpers import sac_config
from tensordict import TensorDict
from torchrl.data import Bounded, LazyTensorStorage, ReplayBuffer

from easrl.agents.demo_bc import DEMO_ACTIONS_KEY, DEMO_KEY, DEMO_VALID_KEY, QFilteredBC
from easrl.agents.demo_replay import DemoReplay
from easrl.agents.networks import MacroFeatures, summarise_macro
from easrl.agents.sac import make_sac
from easrl.agents.sub_macro import MACRO_FEATURES_KEY
from easrl.config import ActionSpaceConfig, DemosConfig, EnvConfig, TrainConfig
from easrl.config_validation import validate
from easrl.decoders.simple import RawChunkDecoder


def _batch(n_online: int, demo_actions: torch.Tensor, obs_dim: int = 3) -> TensorDict:
    n = n_online + demo_actions.shape[0]
    action = torch.cat([torch.zeros(n_online, demo_actions.shape[1]), demo_actions])
    return TensorDict({
        "observation": torch.randn(n, obs_dim, generator=torch.Generator().manual_seed(0)),
        "action": action,
        DEMO_KEY: (torch.arange(n) >= n_online)[:, None],
        ("next", "observation"): torch.zeros(n, obs_dim),
        ("next", "reward"): -torch.ones(n, 1),
        ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
        ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool),
    }, [n])  # fmt: skip


def _primitive_agent(**cfg):
    spec = Bounded(-1.0, 1.0, shape=(2,))
    return make_sac({"observation": 3}, spec, sac_config(hidden=[8], **cfg))


def _policy_action(agent, batch):
    with torch.no_grad():
        return agent.actor.get_dist(batch.select("observation")).deterministic_sample


def _critics_score_first_action_coordinate(agent):
    """Every critic computes ``Q(s, a) = relu(a_0)``."""
    params = agent.loss.qvalue_network_params
    for value in params.flatten_keys().values():
        value.data.zero_()
    for index in range(params.batch_size[0]):
        p = params[index].flatten_keys()
        first = [k for k in p.keys() if k.endswith("weight")][0]
        last = [k for k in p.keys() if k.endswith("weight")][-1]
        p[first].data[0, 3] = 1.0  # inputs: 3 observation entries, then the action
        p[last].data[0, 0] = 1.0


def test_without_the_filter_the_term_is_the_mean_squared_distance_to_the_demo_actions():
    agent = _primitive_agent()
    demo = torch.tensor([[0.5, -0.5], [1.0, 1.0], [-1.0, 0.0]])
    batch = _batch(2, demo)
    bc = QFilteredBC(agent.loss, weight=3.0, q_filter=False)
    loss, stats = bc(batch)
    mine = _policy_action(agent, batch[2:])
    expected = (mine - demo).pow(2).sum(-1).mean()
    assert loss.item() == pytest.approx(3.0 * expected.item(), rel=1e-5)
    assert stats == {"bc_loss": pytest.approx(expected.item(), rel=1e-5), "bc_kept": 1.0}


def test_the_policy_own_actions_as_demos_cost_nothing():
    agent = _primitive_agent()
    batch = _batch(0, torch.zeros(4, 2))
    batch.set("action", _policy_action(agent, batch))
    loss, _ = QFilteredBC(agent.loss, weight=1.0, q_filter=False)(batch)
    assert loss.item() == pytest.approx(0.0, abs=1e-10)


def test_the_q_filter_keeps_only_demo_actions_the_critics_prefer():
    agent = _primitive_agent()
    _critics_score_first_action_coordinate(agent)
    demo = torch.tensor([[1.0, 0.0], [-1.0, 0.0], [0.9, 0.3], [-0.2, 0.5]])
    batch = _batch(3, demo)
    mine = _policy_action(agent, batch[3:])
    keep = (demo[:, 0].relu() > mine[:, 0].relu()).float()
    assert 0 < keep.sum() < 4  # the check below tells kept from dropped rows
    loss, stats = QFilteredBC(agent.loss, weight=1.0)(batch)
    expected = (keep * (mine - demo).pow(2).sum(-1)).mean()
    assert loss.item() == pytest.approx(expected.item(), rel=1e-5)
    assert stats["bc_kept"] == pytest.approx(keep.mean().item())


def test_critics_that_score_every_action_alike_filter_every_row_out():
    agent = _primitive_agent()
    for value in agent.loss.qvalue_network_params.flatten_keys().values():
        value.data.zero_()  # Q = 0 everywhere: the demo is never strictly better
    loss, stats = QFilteredBC(agent.loss, weight=1.0)(_batch(2, torch.ones(3, 2)))
    assert loss.item() == 0.0 and stats["bc_kept"] == 0.0


def test_only_the_actor_receives_the_gradient_and_rows_off_the_demos_do_not_count():
    agent = _primitive_agent()
    batch = _batch(4, torch.ones(3, 2))
    loss, _ = QFilteredBC(agent.loss, weight=1.0, q_filter=False)(batch)
    loss.backward()
    assert all(p.grad is None for p in agent.loss.qvalue_network_params.flatten_keys().values())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in agent.actor.parameters())
    online_only = batch[:4]
    assert QFilteredBC(agent.loss, 1.0)(online_only) == (torch.zeros(()), {})
    assert QFilteredBC(agent.loss, 1.0)(online_only.exclude(DEMO_KEY))[1] == {}


def test_a_latent_policy_clones_the_demo_windows_macro_features():
    decoder = RawChunkDecoder(action_dim=2, chunk_length=3)
    spec = Bounded(-1.0, 1.0, shape=(decoder.latent_dim,))
    agent = make_sac({"observation": 3}, spec, sac_config(hidden=[8], bc_weight=0.5),
                     macro_decoder=decoder, macro_only=True, precomputed_features=True)  # fmt: skip
    assert agent.bc is not None and agent.bc.weight == 0.5
    batch = _batch(2, torch.zeros(3, decoder.latent_dim))  # demo latents: placeholders
    window = torch.tensor([[1.0, 1.0], [1.0, -1.0], [0.0, 0.0]])  # a 2-step demo window
    demo_features = summarise_macro(window.expand(5, 3, 2), torch.tensor([[1.0, 1.0, 0.0]] * 5))
    batch.set(MACRO_FEATURES_KEY, demo_features)
    bc = QFilteredBC(agent.loss, 1.0, q_filter=False, features=agent.bc.features)
    loss, _ = bc(batch)
    mine = MacroFeatures(decoder, include_latent=False)(_policy_action(agent, batch[2:]))
    assert loss.item() == pytest.approx((mine - demo_features[2:]).pow(2).sum(-1).mean().item())
    stats = agent.update(batch)
    assert {"bc_loss", "bc_kept"} <= set(stats)
    with pytest.raises(ValueError, match="algo.critic.input=macro"):
        QFilteredBC(agent.loss, 1.0, features=MacroFeatures(decoder, include_latent=True))
    with pytest.raises(ValueError, match="must be > 0"):
        QFilteredBC(agent.loss, 0.0)


def test_demo_replay_marks_its_rows():
    online = ReplayBuffer(storage=LazyTensorStorage(20))
    online.extend(TensorDict({"x": torch.zeros(20)}, [20]))
    batch = DemoReplay(TensorDict({"x": torch.ones(5)}, [5]), fraction=0.25).sample(online, 8)
    assert torch.equal(batch[DEMO_KEY].flatten(), batch["x"].bool())
    assert int(batch[DEMO_KEY].sum()) == 2


def test_bc_without_demos_in_the_batch_is_refused_with_the_fix(tmp_path):
    def cfg(**algo):
        return TrainConfig(
            env=EnvConfig(name="FetchReach", demo_env="FetchReach", position_control=True),
            algo=sac_config(hidden=[8], **algo),
            action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
            demos=DemosConfig(n_episodes=2),
            artifacts_dir=str(tmp_path),
        )

    with pytest.raises(ValueError, match=r"set algo.demos.fraction > 0 \(e.g. 0.5\), or algo"):
        validate(cfg(bc_weight=1.0))
    with pytest.raises(ValueError, match="algo.demos.bc_weight=-1.0 must be >= 0"):
        validate(cfg(bc_weight=-1.0, demo_fraction=0.5))
    with pytest.raises(ValueError, match="algo.demos.bc_target=.stepz. is unknown; pick one of"):
        validate(cfg(bc_weight=1.0, demo_fraction=0.5, bc_target="stepz"))
    validate(cfg(bc_weight=1.0, demo_fraction=0.5))


def test_no_bc_by_default():
    assert _primitive_agent().bc is None
    assert isinstance(_primitive_agent(bc_weight=1.0).bc, QFilteredBC)


def test_the_steps_target_is_the_demos_own_actions_over_the_steps_the_macro_runs():
    decoder = RawChunkDecoder(action_dim=2, chunk_length=3)
    spec = Bounded(-1.0, 1.0, shape=(decoder.latent_dim,))
    cfg = sac_config(hidden=[8], bc_weight=1.0, bc_target="steps")
    agent = make_sac({"observation": 3}, spec, cfg, macro_decoder=decoder, macro_only=True,
                     precomputed_features=True)  # fmt: skip
    assert agent.bc.target == "steps"
    batch = _batch(1, torch.zeros(2, decoder.latent_dim))
    batch.set(MACRO_FEATURES_KEY, torch.zeros(3, 3))
    expert = torch.randn(3, 3, 2, generator=torch.Generator().manual_seed(1))
    valid = torch.tensor([[True] * 3, [True] * 3, [True, True, False]])  # the last: 1 step short
    batch.set(DEMO_ACTIONS_KEY, expert)
    batch.set(DEMO_VALID_KEY, valid)
    loss, _ = QFilteredBC(agent.loss, 1.0, q_filter=False, features=agent.bc.features,
                          target="steps")(batch)  # fmt: skip
    mine, running = decoder.decode_with_mask(_policy_action(agent, batch[1:]))
    assert running.sum() == 6  # a raw chunk runs all its 3 steps
    per_step = (mine - expert[1:]).pow(2).sum(-1)
    expected = torch.stack([per_step[0].mean(), per_step[1, :2].mean()]).mean()
    assert loss.item() == pytest.approx(expected.item(), rel=1e-5)
    with pytest.raises(ValueError, match="algo.demos.bc_target='stepz' is not one of"):
        QFilteredBC(agent.loss, 1.0, features=agent.bc.features, target="stepz")


def test_demo_windows_carry_the_demos_next_actions_and_replay_zero_fills_them_online():
    from easrl.agents.demo_replay import demo_transitions

    T = 5
    demos = TensorDict({
        "observation": torch.randn(T, 4), "action": torch.arange(T * 2.0).reshape(T, 2),
        "achieved_goal": torch.zeros(T, 3), "desired_goal": torch.ones(T, 3),
        "episode": torch.tensor([0, 0, 0, 1, 1]),
        ("next", "observation"): torch.randn(T, 4), ("next", "achieved_goal"): torch.zeros(T, 3),
        ("next", "desired_goal"): torch.ones(T, 3),
        ("next", "done"): torch.tensor([False, False, True, False, True])[:, None],
        ("next", "terminated"): torch.zeros(T, 1, dtype=torch.bool),
        ("next", "truncated"): torch.tensor([False, False, True, False, True])[:, None],
    }, [T])  # fmt: skip
    reward_fn = lambda ag, g: -torch.ones(ag.shape[:-1])  # noqa: E731
    out = demo_transitions(demos, reward_fn, [2], max_length=3, latent_dim=4,
                           windows_per_step=1, her_k=0, continuation=True)  # fmt: skip
    actions = demos["action"]
    # step 1 of episode 0 (steps 0-2): its next 3 actions are steps 1, 2, then past the end
    assert torch.equal(out[DEMO_VALID_KEY][1], torch.tensor([True, True, False]))
    assert torch.equal(out[DEMO_ACTIONS_KEY][1, :2], actions[1:3])
    assert torch.equal(out[DEMO_VALID_KEY][3], torch.tensor([True, True, False]))  # episode 1
    assert torch.equal(out[DEMO_ACTIONS_KEY][3, :2], actions[3:5])
    plain = demo_transitions(demos, reward_fn, [2], max_length=3, latent_dim=4,
                             windows_per_step=1, her_k=0)  # fmt: skip
    assert DEMO_ACTIONS_KEY not in plain.keys()
    online = ReplayBuffer(storage=LazyTensorStorage(20))
    online.extend(plain.expand(4, T).reshape(-1).clone())
    batch = DemoReplay(out, fraction=0.5).sample(online, 8)
    assert batch[DEMO_ACTIONS_KEY].shape == (8, 3, 2)
    assert not batch[DEMO_VALID_KEY][:4].any() and batch[DEMO_VALID_KEY][4:, 0].all()


def _bc_agents(latent: bool):
    """The same agent twice: behaviour cloning in the actor loss's pass, and in its own."""
    decoder = RawChunkDecoder(action_dim=2, chunk_length=3) if latent else None
    spec = Bounded(-1.0, 1.0, shape=(decoder.latent_dim if latent else 2,))
    demos = {"fraction": 0.5, "bc_weight": 1.0, "bc_target": "steps" if latent else "window"}
    agents = []
    for fused in (True, False):
        torch.manual_seed(0)
        cfg = sac_config(hidden=[8], demos={**demos, "bc_fused": fused})
        extra = {"macro_decoder": decoder, "macro_only": True, "precomputed_features": True}
        agents.append(make_sac({"observation": 3}, spec, cfg, **(extra if latent else {})))
    batch = _batch(3, torch.rand(4, spec.shape[-1], generator=torch.Generator().manual_seed(2)))
    if latent:
        noise = torch.Generator().manual_seed(3)
        batch.set(MACRO_FEATURES_KEY, torch.randn(7, 3, generator=noise))
        batch.set(DEMO_ACTIONS_KEY, torch.randn(7, 3, 2, generator=noise))
        batch.set(DEMO_VALID_KEY, torch.ones(7, 3, dtype=torch.bool))
    return agents, batch


@pytest.mark.parametrize("latent", [False, True], ids=["primitive", "latent-steps"])
def test_cloning_inside_the_actor_loss_pass_is_the_same_update(latent):
    (fused, own), batch = _bc_agents(latent)
    assert fused.loss.behaviour_cloning is fused.bc and own.loss.behaviour_cloning is None
    stats = []
    for agent in (fused, own):
        torch.manual_seed(7)  # the actor loss's and the target's draws
        stats.append(agent.update(batch.clone(), diagnostics=False))
    assert stats[0].keys() == stats[1].keys() >= {"bc_loss", "bc_kept", "loss_actor"}
    for key in stats[0]:
        assert stats[0][key] == pytest.approx(stats[1][key], rel=1e-5, abs=1e-7), key
    after = [torch.cat([p.reshape(-1) for p in a.actor.parameters()]) for a in (fused, own)]
    assert torch.allclose(after[0], after[1], atol=1e-6)
    online_only = batch[:3].exclude(DEMO_KEY)
    assert "bc_loss" not in fused.update(online_only, diagnostics=False)
