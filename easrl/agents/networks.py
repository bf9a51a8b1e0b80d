"""Actor and critic networks from TorchRL parts (MLP, ProbabilisticActor, ValueOperator).

Policies read one or more observation keys (``"observation"``, plus ``"desired_goal"`` and
``"achieved_goal"`` on goal-conditioned tasks, fed as ``desired - achieved``), concatenate
them inside the module (so hindsight relabelling only has to rewrite ``"desired_goal"``)
and act in whatever box the env's action spec is: the latent box of
:class:`~easrl.transform.LatentActionTransform` or the primitive one.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from torchrl.data import Bounded
    >>> from easrl.agents.networks import make_actor
    >>> spec = Bounded(-3.0, 3.0, shape=(7,))
    >>> actor = make_actor({"observation": 6}, spec, hidden=[16])
    >>> td = actor(TensorDict({"observation": torch.zeros(5, 6)}, [5]))
    >>> td["action"].shape
    torch.Size([5, 7])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import Tensor, nn
from torchrl.data import TensorSpec
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator


class ConcatMLP(nn.Module):
    """An MLP over the concatenation of its inputs (last dimension).

    Examples:
        >>> import torch
        >>> net = ConcatMLP(5, 2, hidden=[8])
        >>> net(torch.zeros(3, 2), torch.zeros(3, 3)).shape
        torch.Size([3, 2])
    """

    def __init__(self, in_features: int, out_features: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.mlp = MLP(
            in_features=in_features,
            out_features=out_features,
            num_cells=list(hidden),
            activation_class=nn.ReLU,
        )

    def forward(self, *inputs: Tensor) -> Tensor:
        x = inputs[0] if len(inputs) == 1 else torch.cat(inputs, dim=-1)
        return self.mlp(x)


class GoalRelative(nn.Module):
    """``(observation, desired_goal, achieved_goal) -> cat(observation, desired - achieved)``.

    Goal-conditioned inputs for the Fetch tasks: the offset to the goal is what matters,
    and it is small and centred where the absolute positions are not. Hindsight
    relabelling rewrites ``desired_goal`` only, so the feature follows the new goal.

    Examples:
        >>> import torch
        >>> GoalRelative()(torch.zeros(2, 4), torch.ones(2, 3), torch.zeros(2, 3)).shape
        torch.Size([2, 7])
    """

    def forward(
        self, observation: Tensor, desired: Tensor, achieved: Tensor, *rest: Tensor
    ) -> Tensor:
        return torch.cat([observation, desired - achieved, *rest], dim=-1)


GOAL_KEYS = ["observation", "desired_goal", "achieved_goal"]


def _input_size(obs_sizes: Mapping[str, int]) -> int:
    """Feature size after the optional goal-relative preprocessing."""
    if list(obs_sizes)[:3] == GOAL_KEYS:
        return sum(obs_sizes.values()) - obs_sizes["achieved_goal"]
    return sum(obs_sizes.values())


class _Body(nn.Module):
    """Goal-relative preprocessing (when the keys are :data:`GOAL_KEYS`) then a ConcatMLP."""

    def __init__(self, obs_sizes: Mapping[str, int], extra: int, out: int, hidden) -> None:
        super().__init__()
        self.goal = GoalRelative() if list(obs_sizes)[:3] == GOAL_KEYS else None
        self.mlp = ConcatMLP(_input_size(obs_sizes) + extra, out, hidden)

    def forward(self, *inputs: Tensor) -> Tensor:
        if self.goal is not None:
            inputs = (self.goal(*inputs),)
        return self.mlp(*inputs)


class _GaussianHead(nn.Module):
    """``(loc, scale)`` from an MLP's output (TorchRL's NormalParamExtractor)."""

    def __init__(self, body: nn.Module) -> None:
        super().__init__()
        self.body = body
        self.extractor = NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4)

    def forward(self, *inputs: Tensor) -> tuple[Tensor, Tensor]:
        return self.extractor(self.body(*inputs))


def observation_sizes(env, keys: Sequence[str]) -> dict[str, int]:
    """``{key: feature size}`` for the policy's input keys, read from the env's spec."""
    spec = env.observation_spec
    sizes = {}
    for key in keys:
        if key not in spec.keys(True):
            raise KeyError(
                f"the policy needs observation key {key!r} but the env provides "
                f"{sorted(map(str, spec.keys(True, True)))}; fix env.goal_conditioned"
            )
        sizes[key] = int(spec[key].shape[-1])
    return sizes


def make_actor(
    obs_sizes: Mapping[str, int],
    action_spec: TensorSpec,
    hidden: Sequence[int] = (256, 256),
    prior: nn.Module | None = None,
    prior_key: str = "observation",
) -> ProbabilisticActor:
    """A TanhNormal policy over ``action_spec``'s box, reading ``obs_sizes``' keys.

    With a ``prior`` (an ``observation -> (loc, scale)`` module over the same latents, see
    :mod:`easrl.decoders.skill_prior`), the prior runs inside the actor on ``prior_key`` and the
    distribution is a :class:`~easrl.agents.prior_kl.PriorRegularisedTanhNormal`: its
    ``log_prob`` is ``log pi - log p``, which turns SAC's entropy terms and PPO's entropy
    bonus into KL-to-prior ones. Sampling is unchanged.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from easrl.decoders.skill_prior import StandardNormalPrior
        >>> actor = make_actor({"observation": 4}, Bounded(-3.0, 3.0, shape=(2,)), [8],
        ...                    prior=StandardNormalPrior(2))
        >>> td = actor(TensorDict({"observation": torch.zeros(5, 4)}, [5]))
        >>> td["action"].shape, td["prior_loc"].shape
        (torch.Size([5, 2]), torch.Size([5, 2]))
    """
    action_dim = int(action_spec.shape[-1])
    net = _GaussianHead(_Body(obs_sizes, 0, 2 * action_dim, hidden))
    module = TensorDictModule(net, in_keys=list(obs_sizes), out_keys=["loc", "scale"])
    dist_keys = ["loc", "scale"]
    distribution_class = TanhNormal
    if prior is not None:
        from tensordict.nn import TensorDictSequential

        from easrl.agents.prior_kl import PRIOR_KEYS, PriorParameters, PriorRegularisedTanhNormal

        if int(prior.latent_dim) != action_dim:
            raise ValueError(
                f"the prior is over {prior.latent_dim}-d latents but the policy acts in "
                f"{action_dim}-d ones; build the prior for this decoder"
            )
        if prior_key not in obs_sizes:
            raise KeyError(f"the prior reads {prior_key!r}, which the policy's inputs lack")
        prior_module = TensorDictModule(
            PriorParameters(prior), in_keys=[prior_key], out_keys=list(PRIOR_KEYS)
        )
        module = TensorDictSequential(module, prior_module)
        dist_keys += list(PRIOR_KEYS)
        distribution_class = PriorRegularisedTanhNormal
    return ProbabilisticActor(
        module,
        in_keys=dist_keys,
        spec=action_spec,
        distribution_class=distribution_class,
        distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high},
        return_log_prob=True,
        default_interaction_type="random",
    )


def summarise_macro(actions: Tensor, running: Tensor) -> Tensor:
    """``cat(sum_j running_j a_j, sum_j running_j / L)``: what a macro action does.

    Args:
        actions: ``[*B, L, A]`` decoded (env-unit) actions.
        running: ``[*B, L]`` 1.0 on the steps that run (may carry a straight-through
            gradient, see :meth:`~easrl.decoders.base.ActionSequenceDecoder.decode_with_mask`).

    Examples:
        >>> import torch
        >>> summarise_macro(torch.ones(1, 4, 2), torch.tensor([[1.0, 1.0, 0.0, 0.0]]))
        tensor([[2.0000, 2.0000, 0.5000]])
    """
    summed = (actions * running.unsqueeze(-1)).sum(-2)
    return torch.cat([summed, running.sum(-1, keepdim=True) / running.shape[-1]], dim=-1)


class MacroFeatures(nn.Module):
    """``z -> cat(z, sum_j a_j, k / L_max)``: a latent action plus what its macro action does.

    The decoder's map from a latent ``z`` to its macro action is fixed (trained once on the
    base task) but nonlinear and entangled with the macro's length, so a critic that sees
    only ``z`` must relearn it from the few macro transitions RL collects. This module
    decodes ``z`` (``a_0 .. a_{k-1}``, ``k`` steps) and appends the macro's *integrated
    command* ``sum_{j<k} a_j`` (env action units x steps: for Fetch position control it is
    the commanded displacement / 0.05 m) and its relative length ``k / L_max``. Gradients
    flow through the decoder to ``z`` (the actor's reparameterised gradient), but the
    decoder's weights stay frozen: it is held outside the module tree, so critic optimisers,
    target copies and state dicts never see it.

    Args:
        decoder: the :class:`~easrl.decoders.base.ActionSequenceDecoder` the env's
            :class:`~easrl.transform.LatentActionTransform` uses.
        include_latent: prepend ``z`` itself (``False``: the macro's features only).
        horizon: decode that many steps of a macro that stops well before them, the whole
            sequence of the others (``decode_with_mask``'s ``horizon``; ``None``: always whole).

    Examples:
        >>> import torch
        >>> from easrl.decoders import ActionRepeatDecoder
        >>> feats = MacroFeatures(ActionRepeatDecoder(action_dim=2, max_repeat=4))
        >>> feats.out_features
        6
        >>> feats(torch.zeros(5, 3)).shape
        torch.Size([5, 6])
    """

    def __init__(
        self, decoder: nn.Module, include_latent: bool = True, horizon: int | None = None
    ) -> None:
        super().__init__()
        # a plain attribute outside nn.Module's registry: frozen, not a critic parameter
        # (and no weight gradients: backward only goes through it, to z)
        object.__setattr__(self, "_decoder", decoder)
        decoder.requires_grad_(False)
        self.latent_dim = int(decoder.latent_dim)
        self.include_latent = bool(include_latent)
        self.horizon = None if horizon is None else int(horizon)
        self.out_features = self.latent_dim * self.include_latent + int(decoder.action_dim) + 1

    @property
    def decoder(self) -> nn.Module:
        return self._decoder

    def forward(self, z: Tensor) -> Tensor:
        dec = self._decoder
        actions, running = dec.decode_with_mask(z, self.horizon)  # straight-through if learned
        macro = summarise_macro(actions, running).to(z.dtype)
        return torch.cat([z, macro], dim=-1) if self.include_latent else macro


class _CriticBody(nn.Module):
    """``(*obs, action[, features]) -> Q``; the action may be expanded by :class:`MacroFeatures`.

    With ``precomputed`` (sub-macro relabelling), a non-``None`` last input holds the
    macro's features already and is used in place of ``features(action)``.
    """

    def __init__(
        self,
        obs_sizes: Mapping[str, int],
        action_dim: int,
        hidden: Sequence[int],
        macro_features: MacroFeatures | None,
        precomputed: bool = False,
    ) -> None:
        super().__init__()
        self.features = macro_features
        self.precomputed = precomputed
        extra = macro_features.out_features if macro_features is not None else action_dim
        self.body = _Body(obs_sizes, extra, 1, hidden)

    def forward(self, *inputs: Tensor | None) -> Tensor:
        given = None
        if self.precomputed:
            *inputs, given = inputs
        *obs, action = inputs
        if given is not None:
            action = given
        elif self.features is not None:
            action = self.features(action)
        return self.body(*obs, action)


def make_qvalue(
    obs_sizes: Mapping[str, int],
    action_dim: int,
    hidden: Sequence[int] = (256, 256),
    macro_features: MacroFeatures | None = None,
    features_key: str | None = None,
    init_value: float | None = None,
) -> ValueOperator:
    """Q(s, a): an MLP over the observation keys and ``"action"``.

    ``init_value`` sets the output layer's bias, so the untrained critic scores every
    action about that much (``None``: PyTorch's initialisation, outputs near 0).

    With ``macro_features`` the critic also sees what the latent action's macro action does
    (see :class:`MacroFeatures`). With ``features_key`` too, a transition that carries that
    entry (a sub-macro transition, see :mod:`easrl.agents.sub_macro`) is scored from it
    instead of from its ``"action"``.
    """
    if features_key is not None and (macro_features is None or macro_features.include_latent):
        raise ValueError(
            "precomputed macro features need a critic that sees only the macro action "
            "(MacroFeatures(decoder, include_latent=False)): sub-macro transitions have no z"
        )
    net = _CriticBody(obs_sizes, action_dim, hidden, macro_features, features_key is not None)
    if init_value is not None:
        last = [m for m in net.body.modules() if isinstance(m, nn.Linear)][-1]
        nn.init.constant_(last.bias, float(init_value))
    in_keys = [*obs_sizes, "action", *([features_key] if features_key is not None else [])]
    return ValueOperator(net, in_keys=in_keys)


def make_value(obs_sizes: Mapping[str, int], hidden: Sequence[int] = (64, 64)) -> ValueOperator:
    """V(s): an MLP over the observation keys."""
    return ValueOperator(_Body(obs_sizes, 0, 1, hidden), in_keys=list(obs_sizes))
