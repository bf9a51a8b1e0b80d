"""SAC from TorchRL parts: SACLoss, a TD(0) target with SMDP discounting, a replay buffer.

Examples:
    >>> import torch
    >>> from torchrl.data import Bounded
    >>> from easrl.agents.sac import make_sac
    >>> from easrl.config import SACConfig
    >>> agent = make_sac({"observation": 6}, Bounded(-1.0, 1.0, shape=(2,)),
    ...                  SACConfig(hidden=[16], batch_size=4, buffer_size=32))
    >>> sorted(agent.optimizers)
    ['actor', 'alpha', 'critic']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, ReplayBuffer, TensorSpec
from torchrl.data.replay_buffers.samplers import RandomSampler
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SACLoss, SoftUpdate, ValueEstimators
from torchrl.objectives.sac import compute_rsample_log_prob

from easrl.agents.demo_bc import QFilteredBC
from easrl.agents.networks import MacroFeatures, make_actor, make_qvalue, summarise_macro
from easrl.agents.prior_kl import configure_prior_kl, kl_parts
from easrl.agents.smdp import use_smdp_discount
from easrl.agents.sub_macro import MACRO_FEATURES_KEY
from easrl.config import ADAM_IMPLEMENTATIONS, SACConfig


@dataclass
class SACAgent:
    """Everything SAC trains: the policy, the loss (critics, alpha), optimisers, buffer.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from easrl.agents.sac import make_sac
        >>> from easrl.config import SACConfig
        >>> agent = make_sac({"observation": 3}, Bounded(-1.0, 1.0, shape=(2,)),
        ...                  SACConfig(hidden=[8]))
        >>> batch = TensorDict({"observation": torch.zeros(4, 3), "action": torch.zeros(4, 2),
        ...     ("next", "observation"): torch.zeros(4, 3),
        ...     ("next", "reward"): -torch.ones(4, 1),
        ...     ("next", "done"): torch.zeros(4, 1, dtype=torch.bool),
        ...     ("next", "terminated"): torch.zeros(4, 1, dtype=torch.bool)}, [4])
        >>> sorted(agent.update(batch))
        ['alpha', 'entropy', 'loss_actor', 'loss_qvalue']
    """

    actor: nn.Module
    loss: SACLoss
    optimizers: dict[str, torch.optim.Optimizer]
    target_updater: SoftUpdate
    buffer: ReplayBuffer
    cfg: SACConfig
    prior: nn.Module | None = None
    bc: QFilteredBC | None = None

    def update(
        self, batch: TensorDictBase, update_actor: bool = True, diagnostics: bool = True
    ) -> dict[str, float]:
        """One gradient step on each of critic, actor and alpha, then a soft target update.

        With ``update_actor=False`` only the critics step (and the targets follow): the
        delayed policy updates of TD3 (``algo.schedule.actor_every``). That skips the actor's
        forward and backward pass, which for a critic reading macro features includes a
        decode of fresh latents with its backward pass; the stats then hold
        ``loss_qvalue`` only.

        With a prior the stats report ``kl_prior`` (the divergence alpha is tuned on,
        ``algo.prior.kl_space``'s) in place of ``entropy``, and as ``prior_*`` the box-space
        ``KL_hat`` of one fresh draw split into its parts (:func:`~easrl.agents.prior_kl.kl_parts`);
        ``diagnostics=False`` skips those parts (an extra actor pass; the loop logs only the
        last update of each batch). With behaviour cloning (``algo.demos.bc_weight``) the actor's
        loss also carries :class:`~easrl.agents.demo_bc.QFilteredBC`'s term, reported as
        ``bc_loss`` and ``bc_kept`` (the share of demo rows the Q-filter kept).
        """
        if not update_actor:
            loss_qvalue, _ = self.loss.qvalue_v2_loss(batch)
            critic = self.optimizers["critic"]
            critic.zero_grad(set_to_none=True)
            loss_qvalue.backward()
            critic.step()
            self.target_updater.step()
            return {"loss_qvalue": float(loss_qvalue.detach())}
        losses = self.loss(batch)
        total = losses["loss_qvalue"] + losses["loss_actor"] + losses["loss_alpha"]
        bc_stats: dict[str, float] = {}
        if self.bc is not None:  # Q-filtered behaviour cloning on the batch's demo rows
            fused = self.loss.behaviour_cloning is not None  # computed in the actor loss
            bc_loss, bc_stats = self.loss.take_bc_result() if fused else self.bc(batch)
            total = total + bc_loss
        for opt in self.optimizers.values():
            opt.zero_grad(set_to_none=True)
        total.backward()
        for opt in self.optimizers.values():
            opt.step()
        self.target_updater.step()
        stats = {
            "loss_qvalue": float(losses["loss_qvalue"].detach()),
            "loss_actor": float(losses["loss_actor"].detach()),
            "alpha": float(losses["alpha"].detach()),
            **bc_stats,
        }
        if self.prior is None:
            stats["entropy"] = float(losses["entropy"].detach())
        else:  # SACLoss's "entropy" is -log_prob = -(log pi - log p)
            stats["kl_prior"] = -float(losses["entropy"].detach())
            if not diagnostics:
                return stats
            # its own draw, off the global random stream the run's sampling follows
            with torch.no_grad(), torch.random.fork_rng(devices=[]):
                parts = kl_parts(self.actor.get_dist(batch))
            stats.update({f"prior_{k}": v for k, v in parts.items()})
        return stats

    def modules(self) -> dict[str, nn.Module]:
        return {"loss": self.loss}

    def fit_actor_to_prior(self, sample: Callable[[], TensorDictBase], steps: int) -> float:
        """Start the policy at the skill prior: ``steps`` Adam steps on ``KL(pi || p)``.

        SPiRL starts its policy as the prior; here the actor (which reads other inputs than
        the prior) is fitted to it by minimising the closed-form pre-tanh KL
        (:func:`~easrl.agents.prior_kl.pre_tanh_kl`) over the states ``sample()`` returns
        (replayed batches), with its own Adam so the actor's optimiser state starts clean.
        Returns the mean KL over the last step.

        Examples:
            >>> import torch
            >>> from tensordict import TensorDict
            >>> from torchrl.data import Bounded
            >>> from easrl.decoders.skill_prior import StandardNormalPrior
            >>> agent = make_sac({"observation": 3}, Bounded(-3.0, 3.0, shape=(2,)),
            ...     SACConfig(hidden=[16]), prior=StandardNormalPrior(2))
            >>> batch = lambda: TensorDict({"observation": torch.randn(64, 3)}, [64])
            >>> first = agent.fit_actor_to_prior(batch, 1)
            >>> agent.fit_actor_to_prior(batch, 300) < first / 10
            True
        """
        from easrl.agents.prior_kl import pre_tanh_kl

        if self.prior is None:
            raise ValueError("fit_actor_to_prior needs a prior; set algo.prior.kind")
        params = [p for p in self.actor.parameters() if p.requires_grad]
        opt = torch.optim.Adam(params, lr=self.cfg.lr)
        kl = torch.zeros(())
        for _ in range(int(steps)):
            kl = pre_tanh_kl(self.actor.get_dist(sample())).mean()
            opt.zero_grad(set_to_none=True)
            kl.backward()
            opt.step()
        return float(kl.detach())


class BoundedTargetSACLoss(SACLoss):
    """:class:`~torchrl.objectives.SACLoss` whose TD targets are clipped to the task's value range.

    When the per-step reward is known to lie in ``[r_min, r_max]``, every discounted return
    (semi-MDP ones included: ``sum_j gamma**j r_j + gamma**k V``) lies in
    ``[r_min / (1 - gamma), r_max / (1 - gamma)]``. Clipping the bootstrapped target to that
    range (as the original HER implementation does for Fetch, ``[-1 / (1 - gamma), 0]``)
    stops overestimated Q-values of rarely visited actions from propagating through the
    targets; it matters most in a latent action box that the replay data covers thinly.

    With ``soft_target=False`` the bootstrapped value is ``min_i Q_i(s', a')`` without SAC's
    ``-alpha * log_prob`` term (with a skill prior, ``log_prob`` is the KL to the prior): the
    entropy or divergence then shapes the policy only, never the critics' targets.

    Args:
        value_bounds: ``(low, high)``; either may be ``None`` (unbounded on that side).
        soft_target: keep ``-alpha * log_prob`` in the TD target (SAC's soft value).
        *args, **kwargs: :class:`~torchrl.objectives.SACLoss`'s.

    Examples:
        >>> from torchrl.data import Bounded
        >>> from easrl.agents.networks import make_actor, make_qvalue
        >>> spec = Bounded(-1.0, 1.0, shape=(2,))
        >>> loss = BoundedTargetSACLoss(make_actor({"observation": 3}, spec, [8]),
        ...     make_qvalue({"observation": 3}, 2, [8]), value_bounds=(-20.0, 0.0),
        ...     action_spec=spec)
        >>> loss.value_bounds
        (-20.0, 0.0)
    """

    def __init__(
        self,
        *args: Any,
        value_bounds: tuple[float | None, float | None] | None = None,
        soft_target: bool = True,
        **kwargs,
    ) -> None:
        super().__init__(*args, **kwargs)
        self.soft_target = bool(soft_target)
        self._in_hard_target = False
        if value_bounds is not None:
            low, high = value_bounds
            if low is not None and high is not None and low > high:
                raise ValueError(f"value_bounds low {low} > high {high}")
        self.value_bounds = value_bounds

    behaviour_cloning: QFilteredBC | None = None
    """Set (by :func:`make_sac`, ``algo.demos.bc_fused``): the actor loss also computes this
    behaviour-cloning term from its own policy pass; :meth:`take_bc_result` hands it over."""

    def actor_loss(self, tensordict: TensorDictBase):
        # the actor scores fresh latents: precomputed sub-macro features must not stand in
        td = tensordict.exclude(MACRO_FEATURES_KEY)
        bc = self.behaviour_cloning
        if bc is None:
            return super().actor_loss(td)
        rows = bc.demo_rows(td)
        if rows is None:
            self._bc_result = (torch.zeros(()), {})
            return super().actor_loss(td)
        if bc.decodes and MACRO_FEATURES_KEY in self.qvalue_network.in_keys:
            return self._actor_loss_decoding_once(tensordict, rows, bc)
        loss, metadata = super().actor_loss(td)  # its policy pass leaves loc, scale in td
        action = self.actor_network.build_dist_from_params(td[rows]).deterministic_sample
        self._bc_result = bc.term(tensordict[rows], action, bc.decode(action))
        return loss, metadata

    def _actor_loss_decoding_once(
        self, batch: TensorDictBase, rows: torch.Tensor, bc: QFilteredBC
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """SAC's actor loss ``alpha * log pi(a|s) - min_i Q_i(s, a)``, ``a`` reparameterised,
        with the critics reading ``a``'s macro features, decoded in one decoder call together
        with the demo rows' deterministic latents for ``bc``'s term (which scores the demo
        rows by ``batch``'s own macro features)."""
        td = batch.exclude(MACRO_FEATURES_KEY)
        weights = self._maybe_get_priority_weight(td)
        with (
            set_exploration_type(ExplorationType.RANDOM),
            self.actor_network_params.to_module(self.actor_network, preserve_module_state=False),
        ):
            dist = self.actor_network.get_dist(td)
            sampled, log_prob = compute_rsample_log_prob(dist)
        deterministic = dist.deterministic_sample[rows]  # the policy mean on the demo rows
        n = sampled.shape[0]
        features = bc.features
        steps, running = features.decoder.decode_with_mask(
            torch.cat([sampled, deterministic.to(sampled.dtype)]), features.horizon
        )
        td_q = td.select(*self.qvalue_network.in_keys, strict=False)
        td_q.set(self.tensor_keys.action, sampled)
        td_q.set(MACRO_FEATURES_KEY, summarise_macro(steps[:n], running[:n]).to(sampled.dtype))
        td_q = self._vmap_qnetworkN0(td_q, self._cached_detached_qvalue_params)
        min_q = td_q.get(self.tensor_keys.state_action_value).min(0)[0].squeeze(-1)
        loss = self._reduce_loss(self._alpha * log_prob - min_q, tensordict=td, weights=weights)
        self._bc_result = bc.term(batch[rows], deterministic, (steps[n:], running[n:]))
        return loss, {"log_prob": log_prob.detach()}

    def take_bc_result(self) -> tuple[torch.Tensor, dict[str, float]]:
        """The behaviour-cloning term and stats of the last :meth:`actor_loss` (once)."""
        result = getattr(self, "_bc_result", None)
        if result is None:
            raise RuntimeError("no behaviour-cloning term: run the loss on a batch first")
        self._bc_result = None
        return result

    @property
    def _alpha(self) -> torch.Tensor:
        alpha = super()._alpha
        # SACLoss's target reads alpha here: zero drops -alpha * log_prob from it
        return torch.zeros_like(alpha) if getattr(self, "_in_hard_target", False) else alpha

    def _compute_target_v2(self, tensordict: TensorDictBase) -> torch.Tensor:
        self._in_hard_target = not self.soft_target
        try:
            target = super()._compute_target_v2(tensordict)
        finally:
            self._in_hard_target = False
        if self.value_bounds is None:
            return target
        low, high = self.value_bounds
        return target.clamp(min=low, max=high)


def box_target_entropy(action_spec: TensorSpec) -> float:
    """SAC's entropy target for a box: ``-dim + sum_i log((high_i - low_i) / 2)``.

    TorchRL's ``"auto"`` is ``-dim``, which assumes a ``[-1, 1]`` box. A latent box such as
    ``[-3, 3]^d`` holds ``d log 3`` more nats at the same *relative* spread, so ``-dim`` asks
    a latent policy to be about three times narrower than a primitive one. Scaling by the
    box keeps the heuristic the same in relative terms; for ``[-1, 1]`` it is ``-dim``.

    Examples:
        >>> from torchrl.data import Bounded
        >>> box_target_entropy(Bounded(-1.0, 1.0, shape=(4,)))
        -4.0
        >>> round(box_target_entropy(Bounded(-3.0, 3.0, shape=(7,))), 2)
        0.69
    """
    low, high = action_spec.space.low, action_spec.space.high
    half = ((high - low) / 2).reshape(-1)
    return float(-half.numel() + torch.log(half).sum())


def adam_options(implementation: str) -> dict[str, bool]:
    """``torch.optim.Adam`` keyword arguments for ``algo.schedule.optimizer``.

    Examples:
        >>> adam_options("fused")
        {'fused': True}
        >>> adam_options("default")
        {}
    """
    if implementation not in ADAM_IMPLEMENTATIONS:
        raise ValueError(
            f"algo.schedule.optimizer={implementation!r} is not one of {ADAM_IMPLEMENTATIONS}"
        )
    return {} if implementation == "default" else {implementation: True}


def make_replay_buffer(cfg: SACConfig, scratch_dir: str | None = None) -> ReplayBuffer:
    """A uniform replay buffer over a lazy tensor (or memmap) storage."""
    if cfg.memmap_buffer:
        storage = LazyMemmapStorage(cfg.buffer_size, scratch_dir=scratch_dir)
    else:
        storage = LazyTensorStorage(cfg.buffer_size)
    # no batch_size here: the trainer passes one to sample() (smaller while the buffer fills)
    return ReplayBuffer(storage=storage, sampler=RandomSampler())


def latest_transitions(buffer: ReplayBuffer, count: int) -> TensorDictBase:
    """The ``count`` transitions written last to ``buffer`` (oldest first), also once its
    storage has wrapped around; fewer if it holds fewer.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, ReplayBuffer
        >>> rb = ReplayBuffer(storage=LazyTensorStorage(5))
        >>> _ = rb.extend(TensorDict({"x": torch.arange(7.0)}, [7]))  # 0, 1 overwritten
        >>> latest_transitions(rb, 3)["x"].tolist()
        [4.0, 5.0, 6.0]
    """
    held = len(buffer)
    if held == 0 or count < 1:
        raise ValueError(f"asked for the latest {count} of {held} transitions in the replay buffer")
    count = min(int(count), held)
    first = buffer.write_count - count
    index = (torch.arange(first, first + count) % held).tolist()
    return buffer.storage[index]


def make_sac(
    obs_sizes: Mapping[str, int],
    action_spec: TensorSpec,
    cfg: SACConfig,
    smdp: bool = True,
    scratch_dir: str | None = None,
    macro_decoder: nn.Module | None = None,
    macro_only: bool = False,
    precomputed_features: bool = False,
    value_bounds: tuple[float | None, float | None] | None = None,
    prior: nn.Module | None = None,
) -> SACAgent:
    """Build SAC for policies reading ``obs_sizes``' keys and acting in ``action_spec``.

    Args:
        smdp: bootstrap with ``gamma ** ("next", "chunk_length")`` (constant gamma if False
            or if the data has no chunk lengths, i.e. primitive actions).
        macro_decoder: the env's latent decoder: the critics then also see each latent
            action's decoded macro action (:class:`~easrl.agents.networks.MacroFeatures`;
            the decoder stays frozen).
        macro_only: with ``macro_decoder``, the critics see only the macro action, not ``z``.
        precomputed_features: the critics score a replayed transition from its
            ``"macro_features"`` entry (sub-macro relabelling; needs ``macro_only``).
        value_bounds: clip TD targets to ``(low, high)`` (:class:`BoundedTargetSACLoss`).
        prior: a skill prior ``p(z | s)`` over the latent box (:mod:`easrl.decoders.skill_prior`):
            SAC's entropy terms become ``-KL(pi || p)`` and alpha is tuned toward
            ``cfg.prior.target_kl`` nats (:mod:`easrl.agents.prior_kl`); ``None``: plain SAC.

    Examples:
        >>> from torchrl.data import Bounded
        >>> from easrl.config import SACPriorConfig
        >>> from easrl.decoders.skill_prior import StandardNormalPrior
        >>> agent = make_sac({"observation": 3}, Bounded(-3.0, 3.0, shape=(2,)),
        ...     SACConfig(hidden=[8], prior=SACPriorConfig(target_kl=2.0)),
        ...     prior=StandardNormalPrior(2))
        >>> float(agent.loss.target_entropy)
        -2.0
    """
    actor = make_actor(obs_sizes, action_spec, cfg.hidden, prior=prior)
    if prior is not None:
        configure_prior_kl(
            actor,
            cfg.prior.kl_space,
            float(cfg.prior.min_std),
            cfg.prior.obs_clip,
        )
    features = None
    if macro_decoder is not None:
        features = MacroFeatures(
            macro_decoder, include_latent=not macro_only, horizon=cfg.critic.decode_horizon
        )
    qvalue = make_qvalue(
        obs_sizes,
        int(action_spec.shape[-1]),
        cfg.hidden,
        features,
        features_key=MACRO_FEATURES_KEY if precomputed_features else None,
        init_value=cfg.critic.q_init,
    )
    if prior is not None:  # alpha * log_prob is alpha * KL_hat: tune it toward target_kl
        target_entropy = -float(cfg.prior.target_kl)
    elif cfg.target_entropy == "auto":
        target_entropy = box_target_entropy(action_spec)
    else:
        target_entropy = float(cfg.target_entropy)
    loss = BoundedTargetSACLoss(
        actor,
        qvalue,
        num_qvalue_nets=2,
        loss_function="l2",
        alpha_init=cfg.alpha_init,
        max_alpha=cfg.prior.max_alpha,
        action_spec=action_spec,
        target_entropy=target_entropy,
        delay_qvalue=True,
        value_bounds=value_bounds,
        soft_target=bool(cfg.critic.kl_in_target),
    )
    loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.gamma)
    use_smdp_discount(loss.value_estimator, smdp)
    impl = adam_options(cfg.schedule.optimizer)
    alpha_lr = cfg.prior.alpha_lr
    alpha_lr = cfg.lr if alpha_lr is None else float(alpha_lr)
    optimizers = {
        "actor": torch.optim.Adam(
            loss.actor_network_params.flatten_keys().values(), lr=cfg.lr, **impl
        ),
        "critic": torch.optim.Adam(
            loss.qvalue_network_params.flatten_keys().values(), lr=cfg.lr, **impl
        ),
        "alpha": torch.optim.Adam([loss.log_alpha], lr=alpha_lr, **impl),
    }
    updater = SoftUpdate(loss, tau=cfg.tau)
    buffer = make_replay_buffer(cfg, scratch_dir)
    bc = None
    if float(cfg.demos.bc_weight) > 0.0:
        bc = QFilteredBC(
            loss, cfg.demos.bc_weight, bool(cfg.demos.bc_q_filter), features, cfg.demos.bc_target
        )
        if cfg.demos.bc_fused:
            loss.behaviour_cloning = bc
    return SACAgent(actor, loss, optimizers, updater, buffer, cfg, prior, bc)
