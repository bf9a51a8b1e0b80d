"""KL-to-prior regularisation of a latent policy, from TorchRL's own losses.

With a skill prior ``p(z | s)`` (:mod:`easrl.decoders.prior`), the policy's distribution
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

from easrl.decoders.prior import gaussian_log_prob

PRIOR_KEYS = ("prior_loc", "prior_scale")
"""Where :class:`PriorParameters` writes the prior's parameters in the actor's TensorDict."""


class PriorRegularisedTanhNormal(TanhNormal):
    """A TanhNormal policy whose log-probability is measured against a Gaussian prior.

    ``sample``/``rsample``/``deterministic_sample`` are TanhNormal's;
    ``log_prob(z)``, ``rsample_and_log_prob()`` and ``sample_and_log_prob()`` return
    ``log pi(z) - log p(z)`` with ``p = N(prior_loc, diag(prior_scale^2))``. Its mean over
    draws of the policy is ``KL(pi || p)``. :meth:`policy_log_prob` gives ``log pi(z)``.

    Args:
        loc, scale: the policy's pre-tanh Gaussian (TanhNormal's).
        prior_loc, prior_scale: ``[*B, D]`` the prior's mean and standard deviation.
        **kwargs: TanhNormal's (``low``, ``high``, ...).

    Examples:
        >>> import torch
        >>> dist = PriorRegularisedTanhNormal(torch.zeros(4, 2), torch.ones(4, 2),
        ...     torch.zeros(4, 2), torch.ones(4, 2), low=-2.0, high=2.0)
        >>> z = dist.sample()
        >>> kl_hat = dist.log_prob(z)
        >>> torch.allclose(kl_hat, dist.policy_log_prob(z) - dist.prior_log_prob(z))
        True
    """

    def __init__(
        self, loc: Tensor, scale: Tensor, prior_loc: Tensor, prior_scale: Tensor, **kwargs
    ) -> None:
        super().__init__(loc, scale, **kwargs)
        self.prior_loc = prior_loc
        self.prior_scale = prior_scale

    def prior_log_prob(self, value: Tensor) -> Tensor:
        """``log p(value)`` under the prior, summed over the latent units."""
        return gaussian_log_prob(value, self.prior_loc, self.prior_scale)

    def policy_log_prob(self, value: Tensor) -> Tensor:
        """``log pi(value)``: the plain TanhNormal log-probability."""
        return super().log_prob(value)

    def log_prob(self, value: Tensor) -> Tensor:
        return super().log_prob(value) - self.prior_log_prob(value)

    def rsample_and_log_prob(
        self, sample_shape: torch.Size | tuple[int, ...] = ()
    ) -> tuple[Tensor, Tensor]:
        z, log_prob = super().rsample_and_log_prob(sample_shape)
        return z, log_prob - self.prior_log_prob(z)

    def sample_and_log_prob(
        self, sample_shape: torch.Size | tuple[int, ...] = ()
    ) -> tuple[Tensor, Tensor]:
        z, log_prob = super().sample_and_log_prob(sample_shape)
        return z, log_prob - self.prior_log_prob(z)


class PriorParameters(nn.Module):
    """``observation -> (prior_loc, prior_scale)`` of a frozen prior, without gradients.

    The prior is a submodule (its weights are saved and restored with the actor's) but it
    is frozen and run under ``no_grad``: the policy's losses differentiate ``log p(z)``
    with respect to ``z`` only.

    Examples:
        >>> import torch
        >>> from easrl.decoders.prior import StandardNormalPrior
        >>> loc, scale = PriorParameters(StandardNormalPrior(2))(torch.zeros(3, 4))
        >>> loc.shape, loc.requires_grad
        (torch.Size([3, 2]), False)
    """

    def __init__(self, prior: nn.Module) -> None:
        super().__init__()
        self.prior = prior.eval().requires_grad_(False)

    @property
    def latent_dim(self) -> int:
        return int(self.prior.latent_dim)

    def forward(self, observation: Tensor) -> tuple[Tensor, Tensor]:
        with torch.no_grad():
            loc, scale = self.prior(observation)
        return loc, scale

    def train(self, mode: bool = True) -> PriorParameters:
        super().train(mode)
        self.prior.eval()
        return self
