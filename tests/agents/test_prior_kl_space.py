"""SAC's KL-to-prior options: ``algo.prior.kl_space``, ``algo.prior.min_std``,
``algo.prior.max_alpha``, ``algo.prior.alpha_lr``, and the box-space KL split the agent logs."""

from __future__ import annotations

import math

import pytest
import torch
from config_helpers import sac_config
from tiny_runs import sac_batch
from torch.distributions import Normal, kl_divergence
from torchrl.data import Bounded

from easrl.agents.prior_kl import (
    KL_SPACES,
    PriorRegularisedTanhNormal,
    check_kl_space,
    configure_prior_kl,
    kl_parts,
    pre_tanh_kl,
)
from easrl.agents.sac import make_sac
from easrl.config import TrainConfig
from easrl.config_validation import validate
from easrl.decoders.skill_prior import LearnedPrior, StandardNormalPrior
from easrl.errors import ConfigError

SPEC = Bounded(-3.0, 3.0, shape=(2,))


def _dist(loc, scale, prior_loc, prior_scale, low=-3.0, high=3.0, **kwargs):
    return PriorRegularisedTanhNormal(
        torch.as_tensor(loc), torch.as_tensor(scale), torch.as_tensor(prior_loc),
        torch.as_tensor(prior_scale), low=low, high=high, **kwargs,
    )  # fmt: skip


# -- the closed form ---------------------------------------------------------------------
def test_pre_tanh_kl_is_the_gaussian_kl_in_box_units():
    g = torch.Generator().manual_seed(0)
    loc, scale = torch.randn(5, 3, generator=g), torch.rand(5, 3, generator=g) + 0.1
    p_loc, p_scale = torch.randn(5, 3, generator=g), torch.rand(5, 3, generator=g) + 0.2
    low, high = torch.tensor([-3.0, -1.0, 0.0]), torch.tensor([3.0, 2.0, 4.0])
    dist = _dist(loc, scale, p_loc, p_scale, low=low, high=high, kl_space="pre_tanh")
    centre, half = (high + low) / 2, (high - low) / 2
    in_box_units = kl_divergence(Normal(centre + half * loc, half * scale), Normal(p_loc, p_scale))
    in_pre_tanh_units = kl_divergence(
        Normal(loc, scale), Normal((p_loc - centre) / half, p_scale / half)
    )
    assert torch.allclose(pre_tanh_kl(dist), in_box_units.sum(-1), atol=1e-5)
    assert torch.allclose(pre_tanh_kl(dist), in_pre_tanh_units.sum(-1), atol=1e-5)
    # a policy that is the prior (in pre-tanh units) has none
    same = _dist(torch.zeros(1, 2), torch.ones(1, 2) / 3, torch.zeros(1, 2), torch.ones(1, 2))
    assert float(pre_tanh_kl(same)) == pytest.approx(0.0, abs=1e-6)


def test_box_and_pre_tanh_agree_far_inside_the_box():
    # tanh is nearly linear near 0: z = 3 tanh(u) ~ 3 u, so the sampled box-space KL_hat
    # averages to the closed form
    n = 200_000
    loc, scale = torch.full((n, 2), 0.02), torch.full((n, 2), 0.02)
    p_loc, p_scale = torch.full((n, 2), 0.1), torch.full((n, 2), 0.05)
    box = _dist(loc, scale, p_loc, p_scale)
    torch.manual_seed(0)
    _, kl_hat = box.rsample_and_log_prob()
    closed = pre_tanh_kl(_dist(loc[:1], scale[:1], p_loc[:1], p_scale[:1], kl_space="pre_tanh"))
    assert float(kl_hat.mean()) == pytest.approx(float(closed), rel=0.02)


def test_a_saturated_policy_is_cheap_in_the_box_and_costly_before_the_tanh():
    # pre-tanh mean 10 (z pinned at the box's edge) against a prior N(0, 0.5) inside the box
    loc = torch.full((1, 4), 10.0, requires_grad=True)
    scale, p_loc, p_scale = torch.full((1, 4), 0.1), torch.zeros(1, 4), torch.full((1, 4), 0.5)
    box = _dist(loc, scale, p_loc, p_scale)
    torch.manual_seed(0)
    _, kl_box = box.rsample_and_log_prob()
    (grad_box,) = torch.autograd.grad(kl_box.sum(), loc)
    analytic = _dist(loc, scale, p_loc, p_scale, kl_space="pre_tanh")
    _, kl_pre = analytic.rsample_and_log_prob()
    (grad_pre,) = torch.autograd.grad(kl_pre.sum(), loc)
    # box: the prior's price is capped at the edge (z = 3: 18 nats a unit) and its pull on
    # loc vanishes with the tanh's slope; what is left is the Jacobian's 2 nats per unit
    parts = kl_parts(box)
    assert parts["kl_prior_nll"] < 4 * (18.0 + 1.0)
    assert torch.allclose(grad_box, torch.full((1, 4), 2.0), atol=0.05)
    # pre-tanh: the mean 30 box units out costs 0.5 (30 / 0.5)^2 a unit, and pulls with it
    assert float(kl_pre) > 4 * 1700.0
    assert bool((grad_pre > 100.0).all())


# -- shapes, the floor and the error -----------------------------------------------------
@pytest.mark.parametrize("kl_space", KL_SPACES)
def test_shapes(kl_space):
    dist = _dist(
        torch.zeros(4, 3), torch.ones(4, 3), torch.zeros(4, 3), torch.ones(4, 3), kl_space=kl_space
    )
    z, kl = dist.rsample_and_log_prob()
    assert z.shape == (4, 3) and kl.shape == (4,)
    z, kl = dist.sample_and_log_prob((5,))
    assert z.shape == (5, 4, 3) and kl.shape == (5, 4)
    assert dist.log_prob(z).shape == (5, 4)
    assert z.abs().max() <= 3.0


def test_prior_min_scale_floors_the_prior():
    dist = _dist(torch.zeros(2, 2), torch.ones(2, 2), torch.zeros(2, 2),
                 torch.tensor([[0.1, 2.0], [0.3, 0.2]]), prior_min_scale=0.25)  # fmt: skip
    assert torch.equal(dist.effective_prior_scale, torch.tensor([[0.25, 2.0], [0.3, 0.25]]))
    z = torch.full((2, 2), 1.0)
    expected = Normal(torch.zeros(2, 2), dist.effective_prior_scale).log_prob(z).sum(-1)
    assert torch.allclose(dist.prior_log_prob(z), expected)
    plain = _dist(torch.zeros(2, 2), torch.ones(2, 2), torch.zeros(2, 2), torch.full((2, 2), 0.1))
    assert torch.equal(plain.effective_prior_scale, plain.prior_scale)


def test_a_bad_kl_space_names_the_choices():
    with pytest.raises(
        ValueError, match=r"algo.prior.kl_space='tanh' is unknown; pick one of box, pre"
    ):
        check_kl_space("tanh")
    with pytest.raises(ValueError, match="algo.prior.kl_space='x'"):
        _dist(
            torch.zeros(1, 2), torch.ones(1, 2), torch.zeros(1, 2), torch.ones(1, 2), kl_space="x"
        )
    with pytest.raises(ValueError, match="prior_min_scale=-1"):
        _dist(torch.zeros(1, 2), torch.ones(1, 2), torch.zeros(1, 2), torch.ones(1, 2),
              prior_min_scale=-1.0)  # fmt: skip


def test_validate_the_kl_settings():
    def cfg(**algo):
        return TrainConfig(algo=sac_config(prior="standard", **algo))

    validate(cfg(kl_space="pre_tanh", prior_min_std=0.3, max_alpha=1.0, alpha_lr=1e-4))
    with pytest.raises(
        ConfigError, match="algo.prior.kl_space='gauss' is unknown; pick one of box"
    ):
        validate(cfg(kl_space="gauss"))
    with pytest.raises(ConfigError, match="algo.prior.min_std=-0.1 must be >= 0"):
        validate(cfg(prior_min_std=-0.1))
    with pytest.raises(ConfigError, match="algo.prior.max_alpha=0.0 must be > 0"):
        validate(cfg(max_alpha=0.0))
    with pytest.raises(ConfigError, match="algo.prior.alpha_lr=-1.0 must be > 0"):
        validate(cfg(alpha_lr=-1.0))


# -- SAC ------------------------------------------------------------------------------------
def test_sac_reads_the_kl_settings():
    cfg = sac_config(hidden=[8], kl_space="pre_tanh", prior_min_std=0.5, max_alpha=0.2,
                    alpha_lr=5e-2, alpha_init=0.1, target_kl=0.01)  # fmt: skip
    agent = make_sac({"observation": 3}, SPEC, cfg, prior=LearnedPrior(3, 2, [8]))
    batch = sac_batch()
    dist = agent.actor.get_dist(batch)
    assert dist.kl_space == "pre_tanh" and dist.prior_min_scale == 0.5
    assert agent.optimizers["alpha"].param_groups[0]["lr"] == 5e-2
    assert agent.optimizers["actor"].param_groups[0]["lr"] == cfg.lr
    # the loss's divergence is the closed form, and alpha stops at its cap
    losses = agent.loss(batch)
    assert torch.allclose(-losses["entropy"], pre_tanh_kl(dist).mean(), rtol=1e-4)
    for _ in range(40):
        stats = agent.update(batch)
    assert stats["alpha"] == pytest.approx(0.2, rel=1e-4)
    assert stats["kl_prior"] == pytest.approx(stats["prior_kl_analytic"], rel=0.2)


def test_sac_defaults_keep_the_box_estimate():
    agent = make_sac({"observation": 3}, SPEC, sac_config(hidden=[8]), prior=StandardNormalPrior(2))
    dist = agent.actor.get_dist(sac_batch())
    assert dist.kl_space == "box" and dist.prior_min_scale == 0.0
    assert agent.loss.max_log_alpha is None
    assert agent.optimizers["alpha"].param_groups[0]["lr"] == sac_config().lr
    stats = agent.update(sac_batch())
    parts = {k: v for k, v in stats.items() if k.startswith("prior_")}
    assert math.isclose(
        parts["prior_kl_hat"],
        parts["prior_kl_gaussian"] + parts["prior_kl_jacobian"] + parts["prior_kl_prior_nll"],
        rel_tol=1e-4,
        abs_tol=1e-4,
    )
    assert 0.0 <= parts["prior_edge_fraction"] <= 1.0


def test_configure_prior_kl_leaves_an_actor_without_a_prior_alone():
    from easrl.agents.networks import make_actor

    assert configure_prior_kl(make_actor({"observation": 3}, SPEC, [8]), "pre_tanh") == 0


# -- the prior's observation clip ------------------------------------------------------
def test_prior_obs_clip_holds_a_learned_prior_to_the_demos_range():
    from easrl.agents.prior_kl import PriorParameters

    prior = LearnedPrior(2, 3, [8], obs_mean=[1.0, -1.0], obs_std=[0.5, 2.0])
    clipped = PriorParameters(prior, obs_clip=2.0)
    far = torch.tensor([[100.0, -100.0], [1.2, 0.0]])
    assert torch.allclose(clipped.clip_observation(far), torch.tensor([[2.0, -5.0], [1.2, 0.0]]))
    loc, scale = clipped(far)
    edge_loc, _ = prior(torch.tensor([[2.0, -5.0]]))
    assert torch.allclose(loc[0], edge_loc[0]) and loc.shape == (2, 3)
    # off by default, and N(0, I) has no demo statistics to clip to
    assert torch.equal(PriorParameters(prior).clip_observation(far), far)
    assert torch.equal(PriorParameters(StandardNormalPrior(3), 2.0).clip_observation(far), far)
    with pytest.raises(ValueError, match="algo.prior.obs_clip=0 must be > 0"):
        PriorParameters(prior, obs_clip=0)


def test_sac_passes_the_obs_clip_to_the_prior():
    from easrl.agents.prior_kl import PriorParameters

    cfg = sac_config(hidden=[8], prior_obs_clip=3.0)
    agent = make_sac({"observation": 3}, SPEC, cfg, prior=LearnedPrior(3, 2, [8]))
    (params,) = [m for m in agent.actor.modules() if isinstance(m, PriorParameters)]
    assert params.obs_clip == 3.0
    validate(TrainConfig(algo=sac_config(prior="learned", prior_obs_clip=3.0)))
    with pytest.raises(ConfigError, match="algo.prior.obs_clip=-2.0 must be > 0"):
        validate(TrainConfig(algo=sac_config(prior="learned", prior_obs_clip=-2.0)))
