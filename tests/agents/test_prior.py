"""Skill priors: shapes, the KL estimator against closed forms, the fit, the file format,
SAC's and PPO's regularised losses, the wiring into runs and the observation-spec refusal."""

import math

import pytest
import torch
from config_helpers import ppo_config, sac_config
from tensordict import TensorDict
from tiny_runs import sac_batch
from torchrl.data import Bounded
from torchrl.modules import TanhNormal
from torchrl.modules.distributions.utils import has_analytic_entropy
from torchrl.objectives import ClipPPOLoss

from easrl.agents.networks import make_actor, make_value
from easrl.agents.ppo import make_ppo
from easrl.agents.prior_kl import PriorRegularisedTanhNormal
from easrl.agents.sac import make_sac
from easrl.checkpoint import atomic_save
from easrl.config import (
    ActionSpaceConfig,
    EnvConfig,
    TrainConfig,
)
from easrl.config_validation import validate
from easrl.decoders.build import check_prior_observations, prior_cache_path
from easrl.decoders.favae import FAVAEDecoder
from easrl.decoders.skill_prior import (
    LearnedPrior,
    PriorFitConfig,
    PriorPairs,
    StandardNormalPrior,
    fit_prior,
    gaussian_kl,
    gaussian_log_prob,
    load_prior,
    prior_fingerprint,
    prior_pairs,
    save_prior,
)
from easrl.errors import CheckpointError, ConfigError, SpecMismatchError

SPEC = Bounded(-3.0, 3.0, shape=(2,))


# -- shapes ---------------------------------------------------------------------------------
def test_prior_shapes_and_the_actor_writes_the_prior_parameters():
    obs = torch.randn(4, 5, 3)
    loc, scale = StandardNormalPrior(2)(obs)
    assert loc.shape == scale.shape == (4, 5, 2)
    assert torch.equal(loc, torch.zeros(4, 5, 2)) and torch.equal(scale, torch.ones(4, 5, 2))
    learned = LearnedPrior(3, 2, hidden=[8], min_log_std=-1.0, max_log_std=0.5)
    loc, scale = learned(obs)
    assert loc.shape == scale.shape == (4, 5, 2)
    assert bool((scale >= math.exp(-1.0) - 1e-6).all() and (scale <= math.exp(0.5) + 1e-6).all())
    assert learned.log_prob(torch.zeros(4, 5, 2), obs).shape == (4, 5)
    with pytest.raises(SpecMismatchError, match="algo.prior.kind=standard"):
        learned(torch.zeros(2, 4))
    actor = make_actor({"observation": 3}, SPEC, [8], prior=learned)
    td = actor(TensorDict({"observation": obs[0]}, [5]))
    assert td["action"].shape == td["prior_loc"].shape == td["prior_scale"].shape == (5, 2)
    assert bool((td["action"].abs() <= 3.0).all())
    assert isinstance(actor.get_dist(td), PriorRegularisedTanhNormal)
    with pytest.raises(ValueError, match="3-d latents"):
        make_actor({"observation": 3}, SPEC, [8], prior=StandardNormalPrior(3))


def test_prior_none_builds_todays_actor():
    torch.manual_seed(0)
    plain = make_actor({"observation": 3}, SPEC, [8])
    torch.manual_seed(0)
    again = make_actor({"observation": 3}, SPEC, [8], prior=None)
    td = TensorDict({"observation": torch.randn(4, 3)}, [4])
    assert type(plain.get_dist(td)) is TanhNormal
    for (ka, a), (kb, b) in zip(plain.state_dict().items(), again.state_dict().items()):
        assert ka == kb and torch.equal(a, b)
    agent = make_sac({"observation": 3}, SPEC, sac_config(hidden=[8]))
    assert agent.prior is None and sorted(agent.update(sac_batch())) == [
        "alpha",
        "entropy",
        "loss_actor",
        "loss_qvalue",
    ]


# -- the estimator against closed forms ------------------------------------------------------
def test_gaussian_kl_matches_torch():
    g = torch.Generator().manual_seed(0)
    lq, lp = torch.randn(6, 3, generator=g), torch.randn(6, 3, generator=g)
    sq, sp = torch.rand(6, 3, generator=g) + 0.2, torch.rand(6, 3, generator=g) + 0.2
    ref = torch.distributions.kl_divergence(
        torch.distributions.Normal(lq, sq), torch.distributions.Normal(lp, sp)
    ).sum(-1)
    torch.testing.assert_close(gaussian_kl(lq, sq, lp, sp), ref)
    z = torch.randn(6, 3, generator=g)
    ref_lp = torch.distributions.Normal(lp, sp).log_prob(z).sum(-1)
    torch.testing.assert_close(gaussian_log_prob(z, lp, sp), ref_lp)


def test_log_prob_is_policy_minus_prior():
    g = torch.Generator().manual_seed(1)
    loc, scale = torch.randn(5, 2, generator=g), torch.rand(5, 2, generator=g) + 0.1
    p_loc, p_scale = torch.randn(5, 2, generator=g), torch.rand(5, 2, generator=g) + 0.5
    dist = PriorRegularisedTanhNormal(loc, scale, p_loc, p_scale, low=-3.0, high=3.0)
    plain = TanhNormal(loc, scale, low=-3.0, high=3.0)
    prior = torch.distributions.Normal(p_loc, p_scale)
    z = plain.sample()
    torch.testing.assert_close(dist.log_prob(z), plain.log_prob(z) - prior.log_prob(z).sum(-1))
    torch.manual_seed(3)
    z_r, lp_r = dist.rsample_and_log_prob()
    torch.manual_seed(3)
    z_p, lp_p = plain.rsample_and_log_prob()
    torch.testing.assert_close(z_r, z_p)
    torch.testing.assert_close(lp_r, lp_p - prior.log_prob(z_p).sum(-1))
    # the reparameterised draw carries gradients to the policy through both terms
    loc.requires_grad_(True)
    dist = PriorRegularisedTanhNormal(loc, scale, p_loc, p_scale, low=-3.0, high=3.0)
    dist.rsample_and_log_prob()[1].sum().backward()
    assert loc.grad is not None and bool(loc.grad.abs().sum() > 0)
    # no closed-form entropy: PPO's entropy bonus falls back to -log_prob samples
    assert not has_analytic_entropy(dist)


@pytest.mark.parametrize("prior_loc, prior_scale", [(0.0, 1.0), (0.3, 0.4)])
def test_sampled_kl_matches_the_closed_form(prior_loc, prior_scale):
    # a TanhNormal far inside its box is nearly Gaussian: z = 50 tanh(u) ~ 50 u
    # with u ~ N(0.01, 0.01^2), i.e. z ~ N(0.5, 0.5^2)
    n = 400_000
    loc, scale = torch.full((n, 2), 0.01), torch.full((n, 2), 0.01)
    p_loc, p_scale = torch.full((n, 2), prior_loc), torch.full((n, 2), prior_scale)
    dist = PriorRegularisedTanhNormal(loc, scale, p_loc, p_scale, low=-50.0, high=50.0)
    torch.manual_seed(0)
    _, kl_hat = dist.rsample_and_log_prob()
    closed = gaussian_kl(torch.full((1, 2), 0.5), torch.full((1, 2), 0.5), p_loc[:1], p_scale[:1])
    assert abs(float(kl_hat.mean()) - float(closed)) < 0.02 * max(1.0, float(closed))


# -- SAC and PPO ---------------------------------------------------------------------------
def test_sac_with_a_prior_tunes_alpha_toward_target_kl():
    cfg = sac_config(hidden=[16], target_kl=0.5, alpha_init=0.1)
    agent = make_sac({"observation": 3}, SPEC, cfg, prior=LearnedPrior(3, 2, [8]))
    assert float(agent.loss.target_entropy) == -0.5
    batch = sac_batch()
    stats = agent.update(batch)
    assert sorted(k for k in stats if not k.startswith("prior_")) == [
        "alpha",
        "kl_prior",
        "loss_actor",
        "loss_qvalue",
    ]
    # the temperature's gradient pushes alpha up while KL_hat > target_kl, down below
    losses = agent.loss(batch)
    kl_hat = float(-losses["entropy"])
    agent.loss.log_alpha.grad = None
    losses["loss_alpha"].backward()
    assert math.copysign(1.0, float(agent.loss.log_alpha.grad)) == -math.copysign(1.0, kl_hat - 0.5)
    # the prior's weights never train
    before = prior_fingerprint(agent.prior)
    for _ in range(3):
        agent.update(batch)
    assert prior_fingerprint(agent.prior) == before


def test_ppo_with_a_prior_keeps_the_ratio_and_penalises_the_kl():
    prior = LearnedPrior(3, 2, [8])
    torch.manual_seed(0)
    plain = make_actor({"observation": 3}, SPEC, [8])
    with_prior = make_actor({"observation": 3}, SPEC, [8], prior=prior)
    with_prior.module[0].module[0].load_state_dict(plain.module[0].state_dict())
    torch.manual_seed(1)
    with torch.no_grad():
        td = with_prior(TensorDict({"observation": torch.randn(16, 3)}, [16]))
    td_plain = td.exclude("prior_loc", "prior_scale", "action_log_prob")
    with torch.no_grad():
        td_plain["action_log_prob"] = plain.get_dist(td_plain).log_prob(td["action"])
    td["advantage"] = td_plain["advantage"] = torch.randn(16, 1)
    td["value_target"] = td_plain["value_target"] = torch.randn(16, 1)
    critic = make_value({"observation": 3}, [8])
    kw = dict(entropy_coeff=0.1, normalize_advantage=False)
    out_prior = ClipPPOLoss(with_prior, critic, **kw)(td)
    out_plain = ClipPPOLoss(plain, critic, **kw)(td_plain)
    # log p cancels in the ratio: the clipped objective is the same with and without a prior
    torch.testing.assert_close(out_prior["loss_objective"], out_plain["loss_objective"])
    # the entropy bonus becomes coeff * KL_hat (one sample per state: -entropy is KL_hat)
    kl_hat = -out_prior["entropy"]
    torch.testing.assert_close(out_prior["loss_entropy"], 0.1 * kl_hat)
    assert not torch.allclose(out_prior["entropy"], out_plain["entropy"])
    agent = make_ppo(
        {"observation": 3}, SPEC, ppo_config(hidden=[8], prior_coef=0.2, epochs=1), prior=prior
    )
    assert float(agent.loss.entropy_coeff) == pytest.approx(0.2)


# -- the fit -------------------------------------------------------------------------------
def test_prior_pairs_take_each_segments_start_observation():
    dec = FAVAEDecoder(action_dim=2, max_length=4, units=[2, 1])
    actions = [torch.randn(7, 2), torch.randn(5, 2)]
    observations = [torch.arange(7.0)[:, None].repeat(1, 3), 100 + torch.arange(5.0)[:, None]]
    observations[1] = observations[1].repeat(1, 3)
    pairs = prior_pairs(actions, observations, [[3], [2]], dec)
    assert pairs.observation[:, 0].tolist() == [0.0, 3.0, 100.0, 102.0]
    assert pairs.episode.tolist() == [0, 0, 1, 1]
    assert pairs.loc.shape == pairs.log_var.shape == (4, 3)
    from easrl.errors import DatasetError

    with pytest.raises(DatasetError, match="observations for"):
        prior_pairs(actions, [observations[0], observations[1][:3]], [[3], [2]], dec)


def test_fit_prior_beats_the_standard_normal_on_held_out_demos():
    g = torch.Generator().manual_seed(0)
    obs = torch.randn(400, 3, generator=g)
    # the latent depends on the state: a state-free prior cannot predict it
    loc = torch.stack([2.0 * obs[:, 0], obs[:, 1] - obs[:, 2]], -1)
    pairs = PriorPairs(obs, loc, torch.full((400, 2), -3.0), torch.arange(400) // 4)
    rng = torch.get_rng_state()
    prior, report = fit_prior(pairs, PriorFitConfig(max_steps=600))
    assert torch.equal(torch.get_rng_state(), rng)  # global streams untouched
    held = report["held_out"]
    assert held["n_segments"] == 80 and report["train"]["n_segments"] == 320
    assert held["log_lik"] > held["log_lik_marginal"] > held["log_lik_standard"]
    assert held["kl_posterior"] < held["kl_posterior_marginal"] < held["kl_posterior_standard"]
    again, _ = fit_prior(pairs, PriorFitConfig(max_steps=600))
    assert prior_fingerprint(again) == prior_fingerprint(prior)  # deterministic


def test_prior_file_round_trip_and_corruption(tmp_path):
    prior = LearnedPrior(4, 2, hidden=[8], obs_mean=torch.ones(4), obs_std=torch.full((4,), 2.0))
    path = tmp_path / "prior.pt"
    save_prior(prior, path, meta={"report": {"held_out": {"log_lik": -1.0}}})
    rng = torch.get_rng_state()
    back = load_prior(path)
    assert torch.equal(torch.get_rng_state(), rng)
    assert prior_fingerprint(back) == prior_fingerprint(prior)
    assert back.checkpoint_meta["report"]["held_out"]["log_lik"] == -1.0
    assert not any(p.requires_grad for p in back.parameters())
    atomic_save({"format": "easrl.prior/1", "kind": "learned", "config": {"obs_dim": -1}}, path)
    with pytest.raises(CheckpointError, match="unusable config"):
        load_prior(path)
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError):
        load_prior(path)


# -- config and the observation-spec refusal ----------------------------------------------
def test_fitting_the_actor_to_the_prior_moves_the_actor_only():
    from easrl.agents.prior_kl import pre_tanh_kl

    agent = make_sac(
        {"observation": 3}, SPEC, sac_config(hidden=[16]), prior=LearnedPrior(3, 2, [8])
    )
    states = TensorDict({"observation": torch.randn(64, 3)}, [64])
    prior_weights = [p.detach().clone() for p in agent.prior.parameters()]
    critic = [p.detach().clone() for p in agent.loss.qvalue_network_params.values(True, True)]
    before = float(pre_tanh_kl(agent.actor.get_dist(states)).mean())
    last = agent.fit_actor_to_prior(lambda: states, 300)
    assert last < before / 4
    assert float(pre_tanh_kl(agent.actor.get_dist(states)).mean()) < before / 4
    assert all(torch.equal(b, p) for b, p in zip(prior_weights, agent.prior.parameters()))
    after = agent.loss.qvalue_network_params.values(True, True)
    assert all(torch.equal(b, p) for b, p in zip(critic, after))
    plain = make_sac({"observation": 3}, SPEC, sac_config(hidden=[8]))
    with pytest.raises(ValueError, match="needs a prior; set algo.prior"):
        plain.fit_actor_to_prior(lambda: states, 1)


def test_validate_prior_settings():
    def cfg(**algo):
        return TrainConfig(algo=sac_config(**algo))

    validate(cfg(prior="standard"))
    validate(cfg(prior="standard", prior_init_steps=100))
    with pytest.raises(ConfigError, match="prior.init_steps=100 .* but algo.prior.kind=none"):
        validate(cfg(prior_init_steps=100))
    with pytest.raises(ConfigError, match="algo.prior.init_steps=-1 must be >= 0"):
        validate(cfg(prior="standard", prior_init_steps=-1))
    with pytest.raises(ConfigError, match="algo.prior.kind='gauss' is unknown"):
        validate(cfg(prior="gauss"))
    with pytest.raises(ConfigError, match="algo.prior.target_kl=0"):
        validate(cfg(prior="standard", target_kl=0.0))
    with pytest.raises(ConfigError, match="use algo.prior.kind=none"):
        validate(
            TrainConfig(
                algo=sac_config(prior="standard"),
                action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
            )
        )
    with pytest.raises(ConfigError, match="use algo.prior.kind=standard"):
        validate(
            TrainConfig(
                algo=sac_config(prior="learned"),
                action_space=ActionSpaceConfig(name="raw_chunk", kind="raw_chunk"),
            )
        )
    with pytest.raises(ConfigError, match="algo.prior.coef=-1"):
        validate(TrainConfig(algo=ppo_config(prior="learned", prior_coef=-1.0)))


def test_a_learned_prior_refuses_other_observations():
    check_prior_observations(25, 25, "FetchPickAndPlace", "FetchPush")
    with pytest.raises(SpecMismatchError) as err:
        check_prior_observations(25, 10, "FetchPickAndPlace", "FetchReach")
    message = str(err.value)
    assert "\n" not in message and "algo.prior.kind=standard" in message
    assert "25-d" in message and "10-d" in message


def test_the_refusal_comes_before_the_decoder_is_fitted(tmp_path):
    from easrl.train.decoder_builder import make_decoder

    cfg = TrainConfig(
        env=EnvConfig(name="FetchReach", demo_env="FetchPickAndPlace"),
        algo=sac_config(prior="learned"),
        artifacts_dir=str(tmp_path),
    )
    cfg.demos.n_episodes = 1
    cfg.decoder = {"kind": "favae"}
    with pytest.raises(SpecMismatchError, match="use algo.prior.kind=standard"):
        make_decoder(cfg, [-1.0] * 4, [1.0] * 4, 4, progress=False)
    assert not (tmp_path / "decoders").exists() and (tmp_path / "demos").is_dir()


def test_a_run_reads_its_cached_prior_and_refuses_one_of_another_size(tmp_path):
    from tiny_runs import tiny_decoder, tiny_sac_config

    from easrl.train.builders import make_run

    cfg = tiny_sac_config(artifacts_dir=str(tmp_path))
    cfg.algo.prior.kind = "learned"
    decoder = tiny_decoder()
    path = prior_cache_path(decoder, cfg.env.demo_env, 100, 0, tmp_path)
    path.parent.mkdir(parents=True)
    save_prior(LearnedPrior(6, decoder.latent_dim, [8]), path)  # DownOnly: 6-d observations
    run = make_run(cfg, tmp_path / "run", decoder)
    assert run.agent.prior.obs_dim == 6
    td = run.agent.actor(run.env.reset())
    assert td["prior_loc"].shape == td["action"].shape
    save_prior(LearnedPrior(7, decoder.latent_dim, [8]), path)
    with pytest.raises(SpecMismatchError, match="use algo.prior.kind=standard"):
        make_run(cfg, tmp_path / "other", decoder)


def test_recorded_cuts_are_used_only_for_the_decoders_own_demos():
    from easrl.decoders.build import recorded_cut_points
    from easrl.decoders.simple import RawChunkDecoder

    decoder = RawChunkDecoder(action_dim=2, chunk_length=3)
    assert recorded_cut_points(decoder, "artifacts/demos/A-1", 2) is None  # none recorded
    decoder.checkpoint_meta = {"demos": "/elsewhere/demos/A-1", "cut_points": [[2], [1, 3]]}
    assert recorded_cut_points(decoder, "artifacts/demos/A-1", 2) == [[2], [1, 3]]
    assert recorded_cut_points(decoder, "artifacts/demos/B-7", 2) is None  # another task's
    assert recorded_cut_points(decoder, "artifacts/demos/A-1", 3) is None  # another count


def test_a_learned_prior_on_another_tasks_demos_reads_that_tasks_observations(tmp_path):
    """FetchReach's own demos under a decoder fitted on FetchPush demos (as many episodes):
    the prior is fitted on FetchReach's 10-d observations, its segments cut afresh, and a
    run with ``algo.demos.env=FetchReach`` gets it where the decoder's demos are refused."""
    from easrl.decoders.build import ensure_demos, ensure_prior
    from easrl.train.demo_builders import check_prior_fits_env, make_prior

    _, push_path = ensure_demos("FetchPush", 2, 0, tmp_path, progress=False)
    decoder = FAVAEDecoder(action_dim=4, max_length=10, units=[2, 1])
    decoder.checkpoint_meta = {"demos": str(push_path), "cut_points": [[3], [3]]}
    fit = {"max_steps": 20}
    prior, info = ensure_prior(
        decoder, "FetchReach", 2, 0, tmp_path, target_obs_size=10, fit=fit, progress=False
    )
    assert prior.obs_dim == 10 and not info["cached"]
    assert "FetchReach" in info["path"] and "FetchReach" in prior.checkpoint_meta["demos"]
    cfg = TrainConfig(
        env=EnvConfig(name="FetchReach", demo_env="FetchPush"),
        algo=sac_config(prior="learned"),
        artifacts_dir=str(tmp_path),
    )
    cfg.demos.n_episodes = 2
    with pytest.raises(SpecMismatchError, match="algo.demos.env=FetchReach"):
        check_prior_fits_env(cfg)  # the decoder's FetchPush demos: 25-d
    cfg.algo.demos.env = "FetchReach"
    check_prior_fits_env(cfg)
    assert make_prior(cfg, decoder, obs_size=10)[0].obs_dim == 10
