"""PPO from TorchRL parts: ClipPPOLoss and GAE with SMDP (``gamma**k``) discounting.

Examples:
    >>> from torchrl.data import Bounded
    >>> from easrl.agents.ppo import make_ppo
    >>> from easrl.config import PPOConfig
    >>> agent = make_ppo({"observation": 6}, Bounded(-3.0, 3.0, shape=(7,)), PPOConfig(hidden=[16]))
    >>> type(agent.loss).__name__, type(agent.advantage).__name__
    ('ClipPPOLoss', 'GAE')
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import TensorSpec
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from easrl.agents.networks import make_actor, make_value
from easrl.agents.smdp import use_smdp_discount
from easrl.config import PPOConfig


@dataclass
class PPOAgent:
    """The PPO policy, critic, loss, advantage module and optimiser.

    Examples:
        >>> from torchrl.data import Bounded
        >>> from easrl.agents.ppo import make_ppo
        >>> from easrl.config import PPOConfig
        >>> agent = make_ppo({"observation": 4}, Bounded(-1.0, 1.0, shape=(2,)),
        ...                  PPOConfig(hidden=[8]))
        >>> type(agent.actor).__name__, type(agent.loss).__name__
        ('ProbabilisticActor', 'ClipPPOLoss')
    """

    actor: nn.Module
    critic: nn.Module
    loss: ClipPPOLoss
    advantage: GAE
    optimizers: dict[str, torch.optim.Optimizer]
    cfg: PPOConfig
    prior: nn.Module | None = None

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """GAE on the on-policy ``batch [N, T]``, then ``epochs`` passes of minibatch steps.

        The critic and GAE see the rewards times ``cfg.reward_scale``.
        With a prior the stats report ``kl_prior`` (the sampled ``KL(pi || p)`` the loss
        penalises) in place of ``entropy``.
        """
        cfg = self.cfg
        batch = self.advantages(batch)
        flat = batch.reshape(-1)
        n = flat.shape[0]
        mb = min(cfg.minibatch_size, n)
        stats: dict[str, float] = {}
        opt = self.optimizers["all"]
        params = list(self.loss.parameters())
        for _ in range(cfg.epochs):
            perm = torch.randperm(n)
            for start in range(0, n - mb + 1, mb):
                sub = flat[perm[start : start + mb]]
                losses = self.loss(sub)
                total = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
                opt.zero_grad(set_to_none=True)
                total.backward()
                torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                opt.step()
                stats = {
                    "loss_objective": float(losses["loss_objective"].detach()),
                    "loss_critic": float(losses["loss_critic"].detach()),
                }
                if self.prior is None:
                    stats["entropy"] = float(losses["entropy"].detach())
                else:  # ClipPPOLoss's sampled "entropy" is -(log pi - log p)
                    stats["kl_prior"] = -float(losses["entropy"].detach())
        return stats

    def advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """Write GAE's ``advantage`` and ``value_target`` for ``batch [N, T]``; return it.

        With ``cfg.reward_scale != 1`` they are computed from the scaled rewards on a
        shallow copy (returned), so the caller's batch keeps the rewards as collected.
        """
        if self.cfg.reward_scale != 1.0:
            batch = batch.copy()
            batch.set(("next", "reward"), batch.get(("next", "reward")) * self.cfg.reward_scale)
        with torch.no_grad():
            self.advantage(batch)
        return batch

    def modules(self) -> dict[str, nn.Module]:
        return {"loss": self.loss}


def make_ppo(
    obs_sizes: Mapping[str, int],
    action_spec: TensorSpec,
    cfg: PPOConfig,
    smdp: bool = True,
    prior: nn.Module | None = None,
) -> PPOAgent:
    """Build PPO for policies reading ``obs_sizes``' keys and acting in ``action_spec``.

    Args:
        smdp: GAE with ``gamma ** ("next", "chunk_length")`` per transition (constant gamma
            if False or for primitive actions).
        prior: a skill prior ``p(z | s)`` over the latent box (:mod:`easrl.decoders.skill_prior`):
            the entropy bonus becomes a penalty ``cfg.prior.coef * KL(pi || p)`` (sampled,
            :mod:`easrl.agents.prior_kl`); ``None``: the ``cfg.entropy_coef`` bonus.

    Examples:
        >>> from torchrl.data import Bounded
        >>> from easrl.config import PPOPriorConfig
        >>> from easrl.decoders.skill_prior import StandardNormalPrior
        >>> agent = make_ppo({"observation": 3}, Bounded(-3.0, 3.0, shape=(2,)),
        ...     PPOConfig(hidden=[8], prior=PPOPriorConfig(coef=0.05)),
        ...     prior=StandardNormalPrior(2))
        >>> round(float(agent.loss.entropy_coeff), 2)
        0.05
    """
    actor = make_actor(obs_sizes, action_spec, cfg.hidden, prior=prior)
    critic = make_value(obs_sizes, cfg.hidden)
    advantage = GAE(gamma=cfg.gamma, lmbda=cfg.lmbda, value_network=critic, average_gae=False)
    use_smdp_discount(advantage, smdp)
    loss = ClipPPOLoss(
        actor,
        critic,
        clip_epsilon=cfg.clip_epsilon,
        entropy_coeff=cfg.entropy_coef if prior is None else cfg.prior.coef,
        critic_coeff=cfg.critic_coef,
        loss_critic_type="l2",
        normalize_advantage=cfg.normalize_advantage,
    )
    opt = torch.optim.Adam(loss.parameters(), lr=cfg.lr)
    return PPOAgent(actor, critic, loss, advantage, {"all": opt}, cfg, prior)
