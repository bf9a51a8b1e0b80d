"""Q-filtered behaviour cloning on the demo share of SAC's batches (``algo.demos.bc_weight``).

Demo replay (:mod:`easrl.agents.demo_replay`) gives the critics the demos' transitions, but
the actor only learns from them through the critic's gradient. Nair et al. ("Overcoming
Exploration in Reinforcement Learning with Demonstrations", ICRA 2018), who solved Fetch
pick-and-place from demos, add a behaviour-cloning term on the demo transitions of each
batch, kept only where the critic rates the demo's action above the policy's own (the
*Q-filter*), so the policy may outgrow an imperfect demonstrator:

``L_BC = mean_demo [ 1{Q(s, a_demo) > Q(s, pi(s))} * || f(pi(s)) - f(a_demo) ||^2 ]``

with ``pi(s)`` the policy's deterministic action (the tanh of its mean). For primitive
actions ``f`` is the identity. A latent policy has no demo latent to clone (demo windows
are action sequences); its latent is decoded, through the frozen decoder, and ``target``
says what the decoded macro is pulled toward:

- ``"window"``: the demo window's macro features, what the critics read of a macro action
  (:class:`~easrl.agents.networks.MacroFeatures` without the latent: summed actions and
  relative length). The window's length is drawn from the decoder's segments, whatever the
  policy's macro length, so the target is a blur of windows of several lengths.
- ``"steps"``: the demo's own actions over the steps the policy's macro runs,
  ``sum_j m_j ||a_j - a_demo_{t+j}||^2 / sum_j m_j`` with ``m`` the executed-step mask
  (straight-through from the decoder's length, steps past the demo's end left out): from
  this state, do what the expert did for as long as the macro runs.

``Q`` is the minimum of the critics, without gradient; the filter compares the demo window's
features with the policy's macro's. The term is added to SAC's actor loss times ``weight``;
only the actor receives its gradient.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from torchrl.data import Bounded
    >>> from easrl.agents.sac import make_sac
    >>> from easrl.agents.demo_bc import DEMO_KEY
    >>> from easrl.config import SACConfig, SACDemosConfig
    >>> agent = make_sac({"observation": 3}, Bounded(-1.0, 1.0, shape=(2,)),
    ...                  SACConfig(hidden=[8], demos=SACDemosConfig(bc_weight=1.0)))
    >>> batch = TensorDict({"observation": torch.zeros(4, 3), "action": torch.zeros(4, 2),
    ...     DEMO_KEY: torch.tensor([[False], [False], [True], [True]]),
    ...     ("next", "observation"): torch.zeros(4, 3),
    ...     ("next", "reward"): -torch.ones(4, 1),
    ...     ("next", "done"): torch.zeros(4, 1, dtype=torch.bool),
    ...     ("next", "terminated"): torch.zeros(4, 1, dtype=torch.bool)}, [4])
    >>> sorted(k for k in agent.update(batch) if k.startswith("bc"))
    ['bc_kept', 'bc_loss']
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.objectives import SACLoss

from easrl.agents.networks import MacroFeatures, summarise_macro
from easrl.agents.sub_macro import MACRO_FEATURES_KEY
from easrl.config import BC_TARGETS

DEMO_KEY = "from_demo"
"""The ``[N, 1]`` bool entry :class:`~easrl.agents.demo_replay.DemoReplay` marks demo rows with."""

DEMO_ACTIONS_KEY = "demo_actions"
"""``[N, L_max, A]``: a demo row's own next ``L_max`` actions from its state
(``bc_target="steps"``)."""

DEMO_VALID_KEY = "demo_valid"
"""``[N, L_max]`` bool: which of ``DEMO_ACTIONS_KEY``'s steps lie inside the demo episode."""

DEMO_ONLY_KEYS = (DEMO_ACTIONS_KEY, DEMO_VALID_KEY)
"""Entries only demo rows carry (online rows get zeros in a mixed batch)."""


class QFilteredBC:
    """Behaviour cloning toward the demo rows of a batch, Q-filtered (Nair et al. 2018).

    Args:
        loss: the agent's SAC loss (its actor and critics are used as they are now).
        weight: the term's factor in the actor's loss (> 0).
        q_filter: keep only the demo rows whose action the critics score above the policy's
            (``False``: clone every demo row).
        features: the critics' :class:`~easrl.agents.networks.MacroFeatures` for a latent
            action space (macro features only: demo windows have no latent); ``None``: the
            actions themselves are compared (primitive actions).
        target: one of :data:`BC_TARGETS` (a latent action space only; see above). With
            ``"steps"`` the demo rows must carry ``DEMO_ACTIONS_KEY`` and ``DEMO_VALID_KEY``
            (:func:`~easrl.agents.demo_replay.demo_transitions` with ``continuation``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from easrl.agents.sac import make_sac
        >>> from easrl.config import SACConfig
        >>> agent = make_sac({"observation": 3}, Bounded(-1.0, 1.0, shape=(2,)),
        ...                  SACConfig(hidden=[8]))
        >>> bc = QFilteredBC(agent.loss, weight=1.0, q_filter=False)
        >>> demo = TensorDict({"observation": torch.zeros(2, 3), "action": torch.ones(2, 2),
        ...     DEMO_KEY: torch.ones(2, 1, dtype=torch.bool)}, [2])
        >>> loss, stats = bc(demo)
        >>> loss.requires_grad, stats["bc_kept"]
        (True, 1.0)
    """

    def __init__(
        self,
        loss: SACLoss,
        weight: float,
        q_filter: bool = True,
        features: MacroFeatures | None = None,
        target: str = "window",
    ) -> None:
        if not float(weight) > 0.0:
            raise ValueError(f"the behaviour-cloning weight must be > 0, got {weight}")
        if target not in BC_TARGETS:
            raise ValueError(f"algo.demos.bc_target={target!r} is not one of {BC_TARGETS}")
        if features is not None and features.include_latent:
            raise ValueError(
                "behaviour cloning of demo windows needs critics that read macro features "
                "only (demo windows have no latent); set algo.critic.input=macro"
            )
        self.loss = loss
        self.weight = float(weight)
        self.q_filter = bool(q_filter)
        self.features = features
        self.target = target

    def _min_q(self, td: TensorDictBase) -> Tensor:
        """``min_i Q_i`` over the loss's critics at their current parameters, ``[N]``: one
        vmapped call, as SACLoss scores its own actions."""
        out = self.loss._vmap_qnetworkN0(td, self.loss.qvalue_network_params)
        return out.get("state_action_value").min(0).values.reshape(-1)

    def demo_rows(self, batch: TensorDictBase) -> Tensor | None:
        """``[N]`` bool: ``batch``'s demo rows (``None`` when it has none)."""
        mask = batch.get(DEMO_KEY, None)
        if mask is None or not bool(mask.any()):
            return None
        return mask.reshape(-1)

    @property
    def decodes(self) -> bool:
        """Whether the term needs the decoded steps of the policy's latents (``steps``)."""
        return self.features is not None and self.target == "steps"

    def decode(self, action: Tensor) -> tuple[Tensor, Tensor] | None:
        """The policy's decoded ``(steps, running)`` where :attr:`decodes` (else ``None``)."""
        if not self.decodes:
            return None
        return self.features.decoder.decode_with_mask(action, self.features.horizon)

    def __call__(self, batch: TensorDictBase) -> tuple[Tensor, dict[str, float]]:
        """``(weight * L_BC, stats)`` over ``batch``'s demo rows (zero without any), with
        its own pass of the policy (and decode) over them."""
        rows = self.demo_rows(batch)
        if rows is None:
            return torch.zeros(()), {}
        demo = batch[rows].exclude(DEMO_KEY)
        fresh = demo.exclude(MACRO_FEATURES_KEY, "action")
        action = self.loss.actor_network.get_dist(fresh).deterministic_sample
        return self.term(demo, action, self.decode(action))

    def term(
        self,
        demo: TensorDictBase,
        action: Tensor,
        decoded: tuple[Tensor, Tensor] | None = None,
    ) -> tuple[Tensor, dict[str, float]]:
        """``(weight * L_BC, stats)`` for the demo rows ``demo`` given the policy's
        deterministic ``action`` on them (with the gradient to the actor) and, where
        :attr:`decodes`, its ``decoded`` ``(steps, running)``.

        The actor loss calls this with its own pass's actions and decode
        (``algo.demos.bc_fused``); :meth:`__call__` with a pass of its own.
        """
        demo = demo.exclude(DEMO_KEY)
        fresh = demo.exclude(MACRO_FEATURES_KEY, "action")
        if self.features is None:
            mine, target = action, demo.get("action").to(action.dtype)
            error = (mine - target).pow(2).sum(-1)
        elif self.target == "window":
            mine = self.features(action)
            target = demo.get(MACRO_FEATURES_KEY).to(mine.dtype)
            error = (mine - target).pow(2).sum(-1)
        else:  # the demo's own actions over the steps the policy's macro runs
            if decoded is None:
                raise ValueError("behaviour cloning toward the demo's steps needs them decoded")
            steps, running = decoded
            mine = summarise_macro(steps, running).to(action.dtype)  # for the Q-filter
            expert = demo.get(DEMO_ACTIONS_KEY).to(steps.dtype)
            running = running * demo.get(DEMO_VALID_KEY).to(steps.dtype)
            per_step = (steps - expert).pow(2).sum(-1)
            error = (running * per_step).sum(-1) / running.sum(-1).clamp(min=1.0)
        keep = torch.ones_like(error)
        if self.q_filter:
            with torch.no_grad():
                fresh.set("action", action.detach())
                if self.features is not None:  # scored from its features: no second decode
                    fresh.set(MACRO_FEATURES_KEY, mine.detach())
                keys = self.loss.qvalue_network.in_keys  # both halves in one critic call
                both = [td.select(*keys, strict=False) for td in (demo, fresh)]
                q = self._min_q(torch.cat(both))
                demo_q, policy_q = q[: error.shape[0]], q[error.shape[0] :]
                keep = (demo_q > policy_q).to(error.dtype)
        bc = (keep * error).mean()
        stats = {"bc_loss": float(bc.detach()), "bc_kept": float(keep.mean())}
        return self.weight * bc, stats
