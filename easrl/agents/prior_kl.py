"""KL-to-prior regularisation of a latent policy, from TorchRL's own losses.

With a skill prior ``p(z | s)`` (:mod:`easrl.decoders.skill_prior`), the policy's distribution
is a :class:`PriorRegularisedTanhNormal`: a :class:`~torchrl.modules.TanhNormal` over the
latent box that samples as usual but whose ``log_prob(z)`` is
``log pi(z | s) - log p(z | s)`` (``p`` evaluated at the squashed ``z``). TorchRL's losses
then optimise the regularised objectives unchanged:

* :class:`~torchrl.objectives.SACLoss`: the actor loss ``alpha * log_prob - Q`` becomes
  ``alpha * KL_hat - Q``, the soft target ``Q - alpha * KL_hat``, and the temperature loss
  ``-log_alpha * (log_prob + target_entropy)`` with ``target_entropy = -target_kl`` tunes
  alpha up while the divergence exceeds ``target_kl`` and down below it (SPiRL's rule).
  ``KL_hat`` is the single-sample estimate of ``KL(pi(.|s) || p(.|s))`` at the
  reparameterised draw, so gradients reach the policy through ``z`` in both terms.
* :class:`~torchrl.objectives.ClipPPOLoss`: the log-ratio is unchanged (``log p``
  cancels between the stored and the current log-probability, the prior being frozen)
  and, TanhNormal having no closed-form entropy, the entropy bonus is its sampled
  estimate ``-log_prob``, i.e. ``-KL_hat``: ``entropy_coeff`` weighs a KL penalty.

SAC can measure the divergence in closed form instead (``kl_space="pre_tanh"``,
:data:`KL_SPACES`), floor the prior's standard deviation (``prior_min_scale``) and clip the
observation a learned prior reads to the demos' range (:class:`PriorParameters`'s
``obs_clip``), all set by :func:`configure_prior_kl`; :func:`kl_parts` splits the box-space
``KL_hat`` into its terms for the logs.

The prior runs inside the actor (:class:`PriorParameters`), reading ``"observation"``;
its weights travel with the actor's state dict but never train.

Examples:
    >>> import torch
    >>> dist = PriorRegularisedTanhNormal(torch.zeros(2, 3), torch.ones(2, 3),
    ...     prior_loc=torch.zeros(2, 3), prior_scale=torch.ones(2, 3), low=-3.0, high=3.0)
    >>> z, kl_hat = dist.rsample_and_log_prob()
    >>> z.shape, kl_hat.shape
    (torch.Size([2, 3]), torch.Size([2]))
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torchrl.modules import TanhNormal

from easrl.config import KL_SPACES
from easrl.decoders.skill_prior import gaussian_kl, gaussian_log_prob

PRIOR_KEYS = ("prior_loc", "prior_scale")
"""Where :class:`PriorParameters` writes the prior's parameters in the actor's TensorDict."""


def check_kl_space(kl_space: str) -> str:
    """``kl_space`` if it is one of :data:`KL_SPACES`, else a one-line ``ValueError``.

    Examples:
        >>> check_kl_space("pre_tanh")
        'pre_tanh'
    """
    if kl_space not in KL_SPACES:
        raise ValueError(
            f"algo.prior.kl_space={kl_space!r} is unknown; pick one of {', '.join(KL_SPACES)}"
        )
    return kl_space


def check_obs_clip(obs_clip: float | None) -> float | None:
    """``obs_clip`` as a float (``None`` stays ``None``) if it is ``> 0``, else a ``ValueError``.

    Examples:
        >>> check_obs_clip(5), check_obs_clip(None)
        (5.0, None)
    """
    if obs_clip is None:
        return None
    if not float(obs_clip) > 0.0:
        raise ValueError(f"algo.prior.obs_clip={obs_clip} must be > 0 (demo stds) or null (off)")
    return float(obs_clip)


def box_centre_and_half_width(dist: TanhNormal) -> tuple[Tensor, Tensor]:
    """The centre ``(high + low) / 2`` and half-width ``(high - low) / 2`` of a TanhNormal's box.

    Examples:
        >>> import torch
        >>> c, h = box_centre_and_half_width(TanhNormal(torch.zeros(2), torch.ones(2),
        ...     low=-3.0, high=3.0))
        >>> float(c), float(h)
        (0.0, 3.0)
    """
    low = torch.as_tensor(dist.low, dtype=dist.loc.dtype, device=dist.loc.device)
    high = torch.as_tensor(dist.high, dtype=dist.loc.dtype, device=dist.loc.device)
    return (high + low) / 2, (high - low) / 2


class PriorRegularisedTanhNormal(TanhNormal):
    """A TanhNormal policy whose log-probability is measured against a Gaussian prior.

    ``sample``/``rsample``/``deterministic_sample`` are TanhNormal's. With
    ``kl_space="box"``, ``log_prob(z)``, ``rsample_and_log_prob()`` and
    ``sample_and_log_prob()`` return ``log pi(z) - log p(z)`` with
    ``p = N(prior_loc, diag(prior_scale^2))``; its mean over draws of the policy is
    ``KL(pi || p)``. With ``kl_space="pre_tanh"`` they return the closed-form
    :func:`pre_tanh_kl` (the same for every ``z``; only SAC's losses read it).
    :meth:`policy_log_prob` gives ``log pi(z)``.

    Args:
        loc, scale: the policy's pre-tanh Gaussian (TanhNormal's).
        prior_loc, prior_scale: ``[*B, D]`` the prior's mean and standard deviation.
        kl_space: one of :data:`KL_SPACES`.
        prior_min_scale: the prior's standard deviation is floored at this (0: as given).
        **kwargs: TanhNormal's (``low``, ``high``, ...).

    Examples:
        >>> import torch
        >>> dist = PriorRegularisedTanhNormal(torch.zeros(4, 2), torch.ones(4, 2),
        ...     torch.zeros(4, 2), torch.ones(4, 2), low=-2.0, high=2.0)
        >>> z = dist.sample()
        >>> kl_hat = dist.log_prob(z)
        >>> torch.allclose(kl_hat, dist.policy_log_prob(z) - dist.prior_log_prob(z))
        True
        >>> analytic = PriorRegularisedTanhNormal(torch.full((4, 2), 0.5), torch.full((4, 2), 0.5),
        ...     torch.zeros(4, 2), torch.ones(4, 2), kl_space="pre_tanh", low=-2.0, high=2.0)
        >>> analytic.log_prob(z).tolist()  # in box units N(1, 1) against N(0, 1), twice
        [1.0, 1.0, 1.0, 1.0]
    """

    def __init__(
        self,
        loc: Tensor,
        scale: Tensor,
        prior_loc: Tensor,
        prior_scale: Tensor,
        kl_space: str = "box",
        prior_min_scale: float = 0.0,
        **kwargs,
    ) -> None:
        super().__init__(loc, scale, **kwargs)
        self.kl_space = check_kl_space(kl_space)
        if not float(prior_min_scale) >= 0.0:
            raise ValueError(
                f"prior_min_scale={prior_min_scale} must be >= 0 (0 keeps the prior's)"
            )
        self.prior_min_scale = float(prior_min_scale)
        self.prior_loc = prior_loc
        self.prior_scale = prior_scale

    @property
    def effective_prior_scale(self) -> Tensor:
        """The prior's standard deviation after the ``prior_min_scale`` floor."""
        if self.prior_min_scale > 0.0:
            return self.prior_scale.clamp_min(self.prior_min_scale)
        return self.prior_scale

    def prior_log_prob(self, value: Tensor) -> Tensor:
        """``log p(value)`` under the prior, summed over the latent units."""
        return gaussian_log_prob(value, self.prior_loc, self.effective_prior_scale)

    def policy_log_prob(self, value: Tensor) -> Tensor:
        """``log pi(value)``: the plain TanhNormal log-probability."""
        return super().log_prob(value)

    def divergence(self) -> Tensor:
        """``[*B]`` the closed-form ``pre_tanh`` divergence (:func:`pre_tanh_kl`)."""
        return pre_tanh_kl(self)

    def log_prob(self, value: Tensor) -> Tensor:
        if self.kl_space == "pre_tanh":
            return self.divergence().expand(value.shape[:-1])
        return super().log_prob(value) - self.prior_log_prob(value)

    def rsample_and_log_prob(
        self, sample_shape: torch.Size | tuple[int, ...] = ()
    ) -> tuple[Tensor, Tensor]:
        if self.kl_space == "pre_tanh":
            z = self.rsample(sample_shape)
            return z, self.divergence().expand(z.shape[:-1])
        z, log_prob = super().rsample_and_log_prob(sample_shape)
        return z, log_prob - self.prior_log_prob(z)

    def sample_and_log_prob(
        self, sample_shape: torch.Size | tuple[int, ...] = ()
    ) -> tuple[Tensor, Tensor]:
        if self.kl_space == "pre_tanh":
            z = self.sample(sample_shape)
            return z, self.divergence().expand(z.shape[:-1])
        z, log_prob = super().sample_and_log_prob(sample_shape)
        return z, log_prob - self.prior_log_prob(z)


def pre_tanh_kl(dist: PriorRegularisedTanhNormal) -> Tensor:
    """``[*B]`` ``KL(N(loc, scale) || N((mu - c) / h, sigma / h))`` in closed form.

    The policy's pre-tanh Gaussian against the prior ``N(mu, sigma)`` carried into pre-tanh
    units by the box's affine part ``z = c + h u``; equal to
    ``KL(N(c + h loc, h scale) || N(mu, sigma))`` (a KL is unchanged by an affine map).

    Examples:
        >>> import torch
        >>> dist = PriorRegularisedTanhNormal(torch.ones(1, 2), torch.ones(1, 2) / 3,
        ...     torch.zeros(1, 2), torch.ones(1, 2), low=-3.0, high=3.0)
        >>> pre_tanh_kl(dist).tolist()  # each unit's mean sits 3 prior stds out: 2 * 3^2 / 2
        [9.0]
    """
    centre, half = box_centre_and_half_width(dist)
    return gaussian_kl(
        centre + half * dist.loc, half * dist.scale, dist.prior_loc, dist.effective_prior_scale
    )


def kl_parts(dist: PriorRegularisedTanhNormal, edge: float = 0.8) -> dict[str, float]:
    """One draw per batch element of the box-space ``KL_hat`` split into its parts.

    ``KL_hat = log N(u; loc, scale) - log|dz/du| - log p(z)`` for the pre-tanh draw ``u`` and
    its squashed ``z``; each part is averaged over the batch (nats, summed over the latent
    units), beside how far out the draws and the two distributions sit.

    Returns:
        ``kl_hat`` (the sum; ``kl_hat_max`` its largest draw), ``kl_gaussian``
        (``log N(u; loc, scale)``), ``kl_jacobian``
        (``-log|dz/du|``, the tanh-and-scale Jacobian), ``kl_prior_nll`` (``-log p(z)``),
        ``kl_analytic`` (the ``pre_tanh`` divergence, :func:`pre_tanh_kl`), ``edge_fraction``
        (share of coordinates beyond ``edge`` of the box's half-width), ``policy_scale``,
        ``policy_abs_loc`` (pre-tanh; ``policy_abs_loc_max`` the largest) and ``prior_scale``
        (means over units and batch).

    Examples:
        >>> import torch
        >>> dist = PriorRegularisedTanhNormal(torch.zeros(8, 2), torch.ones(8, 2),
        ...     torch.zeros(8, 2), torch.ones(8, 2), low=-3.0, high=3.0)
        >>> parts = kl_parts(dist)
        >>> round(parts["kl_hat"], 4) == round(
        ...     parts["kl_gaussian"] + parts["kl_jacobian"] + parts["kl_prior_nll"], 4)
        True
    """
    with torch.no_grad():
        u = dist.base_dist.sample()
        transform = dist.transforms[0]
        z = transform(u)
        gaussian = dist.base_dist.log_prob(u)
        jacobian = -transform.log_abs_det_jacobian(u, z)
        if jacobian.shape != gaussian.shape:
            jacobian = jacobian.sum(-1)
        prior_nll = -dist.prior_log_prob(z)
        centre, half = box_centre_and_half_width(dist)
        beyond = ((z - centre).abs() > edge * half).float().mean()
        kl_hat = gaussian + jacobian + prior_nll
        return {
            "kl_hat": float(kl_hat.mean()),
            "kl_hat_max": float(kl_hat.max()),
            "kl_gaussian": float(gaussian.mean()),
            "kl_jacobian": float(jacobian.mean()),
            "kl_prior_nll": float(prior_nll.mean()),
            "kl_analytic": float(pre_tanh_kl(dist).mean()),
            "edge_fraction": float(beyond),
            "policy_scale": float(dist.scale.mean()),
            "policy_abs_loc": float(dist.loc.abs().mean()),
            "policy_abs_loc_max": float(dist.loc.abs().max()),
            "prior_scale": float(dist.effective_prior_scale.mean()),
        }


def configure_prior_kl(
    actor: nn.Module,
    kl_space: str = "box",
    prior_min_scale: float = 0.0,
    prior_obs_clip: float | None = None,
) -> int:
    """Set where a prior-regularised actor measures its divergence (and the prior's floor).

    Updates the distribution keywords of every module of ``actor`` that builds a
    :class:`PriorRegularisedTanhNormal` (``kl_space``, ``prior_min_scale``) and the
    observation clip of its :class:`PriorParameters` (``prior_obs_clip``); returns how many
    distributions it updated.

    Examples:
        >>> from torchrl.data import Bounded
        >>> from easrl.agents.networks import make_actor
        >>> from easrl.decoders.skill_prior import StandardNormalPrior
        >>> actor = make_actor({"observation": 3}, Bounded(-3.0, 3.0, shape=(2,)), [8],
        ...                    prior=StandardNormalPrior(2))
        >>> configure_prior_kl(actor, "pre_tanh", prior_min_scale=0.5)
        1
    """
    from tensordict.nn import ProbabilisticTensorDictModule

    check_kl_space(kl_space)
    if not float(prior_min_scale) >= 0.0:
        raise ValueError(f"algo.prior.min_std={prior_min_scale} must be >= 0 (0 keeps the prior's)")
    updated = 0
    for module in actor.modules():
        if isinstance(module, ProbabilisticTensorDictModule) and issubclass(
            module.distribution_class, PriorRegularisedTanhNormal
        ):
            module.distribution_kwargs = {
                **dict(module.distribution_kwargs),
                "kl_space": kl_space,
                "prior_min_scale": float(prior_min_scale),
            }
            updated += 1
        if isinstance(module, PriorParameters):
            module.obs_clip = check_obs_clip(prior_obs_clip)
    return updated


class PriorParameters(nn.Module):
    """``observation -> (prior_loc, prior_scale)`` of a frozen prior, without gradients.

    The prior is a submodule (its weights are saved and restored with the actor's) but it
    is frozen and run under ``no_grad``: the policy's losses differentiate ``log p(z)``
    with respect to ``z`` only.

    ``obs_clip`` (``None``: off) clips each observation unit into ``obs_mean +- obs_clip *
    obs_std`` (the demos' statistics a :class:`~easrl.decoders.skill_prior.LearnedPrior` keeps)
    before the prior reads it: on states far from every demo (an object knocked off the
    table) the MLP extrapolates, and its means leave the latent box. A prior without
    observation statistics (``N(0, I)``) is unaffected.

    Examples:
        >>> import torch
        >>> from easrl.decoders.skill_prior import StandardNormalPrior
        >>> loc, scale = PriorParameters(StandardNormalPrior(2))(torch.zeros(3, 4))
        >>> loc.shape, loc.requires_grad
        (torch.Size([3, 2]), False)
    """

    def __init__(self, prior: nn.Module, obs_clip: float | None = None) -> None:
        super().__init__()
        self.prior = prior.eval().requires_grad_(False)
        self.obs_clip = check_obs_clip(obs_clip)

    def clip_observation(self, observation: Tensor) -> Tensor:
        """``observation`` clipped to ``obs_clip`` of the demos' spreads (as is without one)."""
        mean, std = getattr(self.prior, "obs_mean", None), getattr(self.prior, "obs_std", None)
        if self.obs_clip is None or mean is None or std is None:
            return observation
        observation = observation.to(mean.dtype)
        return torch.maximum(
            torch.minimum(observation, mean + self.obs_clip * std), mean - self.obs_clip * std
        )

    @property
    def latent_dim(self) -> int:
        return int(self.prior.latent_dim)

    def forward(self, observation: Tensor) -> tuple[Tensor, Tensor]:
        with torch.no_grad():
            loc, scale = self.prior(self.clip_observation(observation))
        return loc, scale

    def train(self, mode: bool = True) -> PriorParameters:
        super().train(mode)
        self.prior.eval()
        return self
