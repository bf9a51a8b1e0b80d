"""Sub-macro relabelling: extra critic data from the pieces of executed macro actions.

A latent action ``z`` decodes to a macro action ``a_0 .. a_{k-1}`` that runs ``k`` primitive
steps. When the critic does not read ``z`` itself but only what its macro action does,
``Q(s, phi(a_0 .. a_{k-1}))`` with ``phi`` = (summed actions, relative length) (see
:class:`~easrl.agents.networks.MacroFeatures` with ``include_latent=False``), then *every*
contiguous piece ``a_i .. a_{j-1}`` of an executed macro action is itself a valid critic
transition: from the state after step ``i`` (``s_i``), the piece's features, the rewards of
steps ``i .. j-1`` and the state ``s_j``, bootstrapped with ``gamma ** (j - i)``. The
transform's per-step stacks ``("next", "chunk", key)`` hold every ``s_j``, so one macro
transition of length ``k`` yields up to ``k (k + 1) / 2 - 1`` more; this draws ``samples``
of them at random per transition.

Such a transition has no latent action of its own (its ``"action"`` entry keeps the
executed ``z`` only as a placeholder), so the critic reads the precomputed
``"macro_features"`` entry instead; :class:`~easrl.agents.sac.BoundedTargetSACLoss` drops that
entry for the actor's loss, whose actions are freshly sampled latents.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from easrl.decoders import ActionRepeatDecoder
    >>> from easrl.agents.sub_macro import SubMacroRelabeller
    >>> dec = ActionRepeatDecoder(action_dim=1, max_repeat=3)
    >>> T, L = 2, dec.max_length
    >>> steps = torch.arange(L).float()[None, :, None].expand(T, L, 2)
    >>> td = TensorDict({
    ...     "observation": torch.zeros(T, 2),
    ...     "action": torch.ones(T, 2),   # repeat 1.0 for the longest count (3 steps)
    ...     ("next", "observation"): torch.ones(T, 2),
    ...     ("next", "reward"): torch.full((T, 1), -3.0),
    ...     ("next", "done"): torch.zeros(T, 1, dtype=torch.bool),
    ...     ("next", "terminated"): torch.zeros(T, 1, dtype=torch.bool),
    ...     ("next", "truncated"): torch.zeros(T, 1, dtype=torch.bool),
    ...     ("next", "chunk_length"): torch.full((T, 1), 3),
    ...     ("next", "chunk", "observation"): steps,
    ...     ("next", "chunk", "reward"): -torch.ones(T, L, 1),
    ...     ("next", "chunk", "mask"): torch.ones(T, L, dtype=torch.bool),
    ... }, [T])
    >>> out = SubMacroRelabeller(dec, samples=4, gamma=1.0, reward_mode="sum").relabel(td)
    >>> out.shape, out["macro_features"].shape
    (torch.Size([8]), torch.Size([8, 2]))
    >>> bool((out["next", "reward"] == -out["next", "chunk_length"].float()).all())
    True
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torch import Tensor, nn

from easrl.agents.her import RewardFn
from easrl.agents.networks import summarise_macro

MACRO_FEATURES_KEY = "macro_features"
STACK_KEYS = ("chunk", ("next", "chunk"))
"""The transform's per-step stacks (``"chunk"`` is the reset placeholder): not kept in replay."""
_DONE_KEYS = ("done", "terminated", "truncated")


def macro_features(actions: Tensor, start: Tensor, stop: Tensor) -> Tensor:
    """:func:`~easrl.agents.networks.summarise_macro` of the steps ``start <= j < stop``.

    Args:
        actions: ``[N, L, A]`` decoded (env-unit) actions.
        start, stop: ``[N]`` integer step bounds of each piece.
    """
    steps = torch.arange(actions.shape[-2], device=actions.device)
    running = (steps >= start.unsqueeze(-1)) & (steps < stop.unsqueeze(-1))
    return summarise_macro(actions, running.to(actions.dtype))


class SubMacroRelabeller:
    """Add ``"macro_features"`` to macro transitions and draw sub-macro transitions from them.

    Args:
        decoder: the env transform's decoder (it replays each ``z`` into its actions; it is
            deterministic, so these are the executed actions).
        samples: sub-macro transitions drawn per macro transition of length >= 2.
        gamma: the discount of ``reward_mode="discounted"``.
        reward_mode: how the transform combined per-step rewards, ``"sum"`` or
            ``"discounted"``.
        reward_fn: ``(achieved, desired) -> reward`` per primitive step for goal-conditioned
            tasks (recomputes the piece's rewards for hindsight-relabelled goals); ``None``
            uses the stacked per-step rewards ``("next", "chunk", "reward")``.
        goal_keys: ``(achieved, desired)`` observation keys used with ``reward_fn``.
        generator: a torch generator for the draws (reproducible).

    Examples:
        >>> from easrl.decoders import ActionRepeatDecoder
        >>> SubMacroRelabeller(ActionRepeatDecoder(action_dim=2, max_repeat=4), samples=8).samples
        8
    """

    def __init__(
        self,
        decoder: nn.Module,
        samples: int = 4,
        gamma: float = 0.99,
        reward_mode: str = "discounted",
        reward_fn: RewardFn | None = None,
        goal_keys: Sequence[str] = ("achieved_goal", "desired_goal"),
        generator: torch.Generator | None = None,
    ) -> None:
        if samples < 0:
            raise ValueError(f"sub-macro samples must be >= 0, got {samples}")
        if reward_mode not in ("sum", "discounted"):
            raise ValueError(f"reward_mode must be 'sum' or 'discounted', got {reward_mode!r}")
        self.decoder = decoder
        self.samples = int(samples)
        self.gamma = float(gamma)
        self.reward_mode = reward_mode
        self.reward_fn = reward_fn
        self.goal_keys = tuple(goal_keys)
        self.generator = generator

    @torch.no_grad()
    def _actions(self, z: Tensor) -> Tensor:
        actions, _ = self.decoder.decode(z)
        return actions

    def __call__(self, transitions: TensorDictBase) -> list[TensorDictBase]:
        """``[whole macros with features, their pieces]`` for replay (stacks dropped).

        Decodes each latent once for both (the decoder is the costly part).
        """
        actions = self._actions(transitions.get("action"))
        pieces = self.relabel(transitions, actions)
        whole = self.with_features(transitions.exclude(*STACK_KEYS), actions)
        return [whole, pieces] if pieces.shape[0] else [whole]

    def with_features(
        self, transitions: TensorDictBase, actions: Tensor | None = None
    ) -> TensorDictBase:
        """``transitions`` plus ``"macro_features"`` of each whole executed macro action.

        ``actions``: the decoded actions of ``transitions["action"]``, if already at hand.
        """
        lengths = transitions.get(("next", "chunk_length")).reshape(-1)
        if actions is None:
            actions = self._actions(transitions.get("action"))
        feats = macro_features(actions, torch.zeros_like(lengths), lengths)
        transitions.set(MACRO_FEATURES_KEY, feats.to(transitions.get("action").dtype))
        return transitions

    def relabel(self, transitions: TensorDictBase, actions: Tensor | None = None) -> TensorDictBase:
        """``samples`` random sub-macro transitions per transition of length >= 2 (flat ``[T]``).

        The result has the input's keys (the per-step stacks ``"chunk"`` and
        ``("next", "chunk")`` excluded) plus ``"macro_features"``. ``actions``: the decoded
        actions of ``transitions["action"]``, if already at hand.
        """
        lengths = transitions.get(("next", "chunk_length")).reshape(-1).long()
        src = torch.nonzero(lengths >= 2).flatten().repeat(self.samples)
        base = transitions.exclude(*STACK_KEYS)
        if src.numel() == 0:
            return self.with_features(base[:0].clone(), None if actions is None else actions[:0])
        k = lengths[src]
        u1 = torch.rand(src.shape, generator=self.generator)
        u2 = torch.rand(src.shape, generator=self.generator)
        piece = 1 + (u1 * (k - 1)).long().clamp(max=k - 2)  # length in [1, k - 1]
        start = (u2 * (k - piece + 1)).long().clamp(max=k - piece)  # in [0, k - piece]
        stop = start + piece
        out = base[src].clone()
        chunk = transitions.get(("next", "chunk"))[src]
        rows = torch.arange(src.numel())
        # the goal stays the transition's own (it may be a hindsight goal; stacks hold the old)
        skip = {"mask", "reward", self.goal_keys[1]}
        for key in chunk.keys():
            if key in skip or key not in out.keys():
                continue
            stack = chunk.get(key)
            first = stack[rows, (start - 1).clamp(min=0)]
            keep = (start == 0).reshape(-1, *[1] * (first.ndim - 1))
            out.set(key, torch.where(keep, out.get(key), first))
            out.set(("next", key), stack[rows, stop - 1])
        reward = out.get(("next", "reward"))
        rewards = self._rewards(out, chunk, start, stop)
        out.set(("next", "reward"), rewards.to(reward.dtype).reshape(reward.shape))
        length = out.get(("next", "chunk_length"))
        out.set(("next", "chunk_length"), piece.to(length.dtype).reshape(length.shape))
        ends = stop == k  # only a piece that ends with its macro inherits its done flags
        for key in _DONE_KEYS:
            if ("next", key) in out.keys(True):
                flag = out.get(("next", key))
                out.set(("next", key), flag & ends.reshape(flag.shape))
        if ("next", "chunk_discount") in out.keys(True):
            disc = out.get(("next", "chunk_discount"))
            out.set(
                ("next", "chunk_discount"), (self.gamma ** piece.to(disc.dtype)).reshape(disc.shape)
            )
        if actions is None:  # decode each macro once, then pick its pieces
            actions = self._actions(transitions.get("action"))
        feats = macro_features(actions[src], start, stop)
        out.set(MACRO_FEATURES_KEY, feats.to(out.get("action").dtype))
        return out

    def _rewards(
        self, out: TensorDictBase, chunk: TensorDictBase, start: Tensor, stop: Tensor
    ) -> Tensor:
        """``sum_{start <= j < stop} w_{j - start} r_j`` as ``[N, 1]``."""
        n, L = chunk.get("mask").shape[:2]
        steps = torch.arange(L)
        valid = (steps >= start.unsqueeze(-1)) & (steps < stop.unsqueeze(-1))
        achieved_key, desired_key = self.goal_keys
        if self.reward_fn is not None and achieved_key in chunk.keys():
            stacks = chunk.get(achieved_key)
            goal = out.get(desired_key).unsqueeze(-2).expand_as(stacks)
            per_step = self.reward_fn(stacks, goal)
        else:
            per_step = chunk.get("reward").reshape(n, L)
        weights = valid.to(per_step.dtype)
        if self.reward_mode == "discounted":
            offset = (steps - start.unsqueeze(-1)).clamp(min=0).to(per_step.dtype)
            weights = weights * self.gamma**offset
        return (per_step * weights).sum(-1, keepdim=True)
