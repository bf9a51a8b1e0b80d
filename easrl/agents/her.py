"""Hindsight experience replay at the macro-action level.

A macro transition executes ``k`` primitive steps; its reward is the (discounted) sum of
``k`` per-step rewards. Relabelling it with a new goal ``g`` therefore needs every step's
achieved goal: the transform's per-step stacks ``("next", "chunk", "achieved_goal")``
``[L, G]`` (valid for ``j < chunk_length``). The chunk reward is recomputed as
``sum_j w_j r(ag_j, g)`` with ``w_j = gamma**j`` (``reward_mode="discounted"``) or 1
(``"sum"``). Transitions without stacks (primitive actions) use ``("next", "achieved_goal")``.

Tasks whose episodes end at success (PointMaze; the reward function's ``terminal_success``,
:class:`easrl.envs.GoalReward`, or ``success_fn=``): a copy is relabelled as the env would
have run it for the new goal. With stacks, its first executed step that reaches the goal
ends it: the reward sums the steps up to and including that one (the transform stops a
chunk at its first done the same way), and ``("next", "terminated")`` / ``("next", "done")``
say whether such a step exists (``done = terminated | truncated``, the original truncation
kept); without stacks the success is the one of ``("next", "achieved_goal")``. A copy that
ends early also gets the length it would have run: ``("next", "chunk_length")`` (and
``chunk_discount``, the stacks' ``mask``) stop at that step, so the macro critic's features
and sub-macro pieces (:mod:`easrl.agents.sub_macro`) see the macro as executed up to the
success; its next observations stay the macro's last (a terminated target does not read
them). Tasks that never terminate (Fetch: no ``terminal_success``) keep every flag of the
original transition, and their copies are computed exactly as before.

Strategy "future" (Andrychowicz et al. 2017): each transition of a finished episode gets
``k`` copies whose goal is the achieved goal at the end of a uniformly drawn later (or the
same) transition of that episode. :class:`EpisodeSplitter` cuts collector batches into
finished episodes.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from easrl.agents.her import HindsightRelabeller
    >>> reward_fn = lambda ag, g: -(torch.linalg.vector_norm(ag - g, dim=-1) > 0.05).float()
    >>> T, L = 3, 2
    >>> ep = TensorDict({
    ...     "desired_goal": torch.full((T, 3), 9.0),
    ...     ("next", "desired_goal"): torch.full((T, 3), 9.0),
    ...     ("next", "achieved_goal"): torch.arange(T).float()[:, None].expand(T, 3),
    ...     ("next", "chunk", "achieved_goal"): torch.zeros(T, L, 3),
    ...     ("next", "chunk_length"): torch.full((T, 1), 2),
    ...     ("next", "reward"): torch.full((T, 1), -2.0),
    ... }, [T])
    >>> out = HindsightRelabeller(reward_fn, k=2, reward_mode="sum").relabel_episode(ep)
    >>> out.shape
    torch.Size([6])
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from torch import Tensor

RewardFn = Callable[[Tensor, Tensor], Tensor]


class HindsightRelabeller:
    """Relabel finished episodes of macro transitions with future achieved goals.

    Args:
        reward_fn: ``(achieved [..., G], desired [..., G]) -> reward [...]`` per primitive
            step (e.g. ``functools.partial(fetch_compute_reward, "FetchReach-v4")``).
        k: relabelled copies per transition.
        reward_mode: how the transform combined per-step rewards: ``"sum"`` or
            ``"discounted"`` (``sum_j gamma**j r_j``).
        gamma: the discount of ``"discounted"``.
        generator: a torch generator for the goal draws (reproducible relabelling).
        success_fn: ``(achieved, desired) -> bool [...]``, the success test of a task whose
            episodes end at success: copies terminate at their relabelled success. ``None``:
            ``reward_fn.terminal_success`` if it has one (:func:`easrl.envs.relabel_reward_fn`
            gives PointMaze's), else the copies keep the original flags (Fetch).

    Examples:
        >>> import torch
        >>> from easrl.agents.her import HindsightRelabeller
        >>> r = HindsightRelabeller(lambda a, g: -(a - g).norm(dim=-1), k=1)
        >>> r.k
        1
    """

    def __init__(
        self,
        reward_fn: RewardFn,
        k: int = 4,
        reward_mode: str = "discounted",
        gamma: float = 0.99,
        generator: torch.Generator | None = None,
        success_fn: RewardFn | None = None,
    ) -> None:
        if k < 0:
            raise ValueError(f"HER k must be >= 0, got {k}")
        if reward_mode not in ("sum", "discounted"):
            raise ValueError(f"reward_mode must be 'sum' or 'discounted', got {reward_mode!r}")
        self.reward_fn = reward_fn
        self.k = int(k)
        self.reward_mode = reward_mode
        self.gamma = float(gamma)
        self.generator = generator
        if success_fn is None:
            success_fn = getattr(reward_fn, "terminal_success", None)
        self.success_fn = success_fn

    @property
    def terminates(self) -> bool:
        """Whether copies terminate at their relabelled success (a task ending at success)."""
        return self.success_fn is not None

    def chunk_reward(self, episode: TensorDictBase, goal: Tensor) -> Tensor:
        """The reward ``[T, 1]`` each transition of ``episode`` would get for ``goal [T, G]``."""
        if self.terminates:
            return self.chunk_outcome(episode, goal)[0]
        stacks = episode.get(("next", "chunk", "achieved_goal"), None)
        if stacks is None:
            return self.reward_fn(episode.get(("next", "achieved_goal")), goal).unsqueeze(-1)
        L = stacks.shape[-2]
        lengths = episode.get(("next", "chunk_length")).reshape(-1, 1)
        steps = torch.arange(L, device=stacks.device)
        valid = (steps < lengths).to(stacks.dtype)  # [T, L]
        per_step = self.reward_fn(stacks, goal.unsqueeze(-2).expand_as(stacks))  # [T, L]
        weights = valid
        if self.reward_mode == "discounted":
            weights = valid * self.gamma ** steps.to(stacks.dtype)
        return (per_step * weights).sum(-1, keepdim=True)

    def chunk_outcome(
        self, episode: TensorDictBase, goal: Tensor
    ) -> tuple[Tensor, Tensor, Tensor | None]:
        """For a task ending at success: the reward ``[T, 1]``, the success ``[T, 1]`` (bool)
        and the executed length ``[T, 1]`` (``None`` without per-step stacks) each transition
        of ``episode`` would have had with ``goal [T, G]``: its steps after the first
        successful one cut off (the episode would have ended there).

        Examples:
            >>> import torch
            >>> from tensordict import TensorDict
            >>> from easrl.envs import relabel_reward_fn
            >>> her = HindsightRelabeller(relabel_reward_fn("PointMaze-Medium"), reward_mode="sum")
            >>> stacks = torch.tensor([[[5.0, 0], [0, 0], [0.1, 0]]])  # [T=1, L=3, G=2]
            >>> ep = TensorDict({("next", "chunk", "achieved_goal"): stacks,
            ...                  ("next", "chunk_length"): torch.tensor([[3]])}, [1])
            >>> reward, success, length = her.chunk_outcome(ep, torch.zeros(1, 2))
            >>> reward.tolist(), success.tolist(), length.tolist()  # steps 1, 2 reach it: ends at 1
            ([[1.0]], [[True]], [[2]])
        """
        if self.success_fn is None:
            raise ValueError("chunk_outcome needs a success_fn (a task that ends at success)")
        stacks = episode.get(("next", "chunk", "achieved_goal"), None)
        if stacks is None:
            achieved = episode.get(("next", "achieved_goal"))
            reward = self.reward_fn(achieved, goal).unsqueeze(-1)
            return reward, self.success_fn(achieved, goal).bool().unsqueeze(-1), None
        L = stacks.shape[-2]
        lengths = episode.get(("next", "chunk_length")).reshape(-1, 1)
        steps = torch.arange(L, device=stacks.device)
        valid = steps < lengths  # [T, L]
        goals = goal.unsqueeze(-2).expand_as(stacks)
        hit = self.success_fn(stacks, goals).bool() & valid  # [T, L]
        # steps up to and including the first hit (all valid steps when none)
        before = (hit.long().cumsum(-1) - hit.long()) == 0
        weights = (valid & before).to(stacks.dtype)
        if self.reward_mode == "discounted":
            weights = weights * self.gamma ** steps.to(stacks.dtype)
        per_step = self.reward_fn(stacks, goals)  # [T, L]
        reward = (per_step * weights).sum(-1, keepdim=True)
        success = hit.any(-1, keepdim=True)
        first = hit.long().argmax(-1, keepdim=True)  # the first hit (0 when none)
        length = torch.where(success, first + 1, lengths.to(first.dtype))
        return reward, success, length

    def relabel_episode(self, episode: TensorDictBase) -> TensorDictBase:
        """``k * T`` relabelled copies of the ``T`` transitions of one finished episode."""
        T = episode.shape[0]
        if self.k == 0 or T == 0:
            return episode[:0]
        idx = torch.arange(T).repeat(self.k)
        # future transition t' in [t, T-1]
        u = torch.rand(idx.shape, generator=self.generator)
        future = idx + (u * (T - idx)).long().clamp(max=T - 1 - idx)
        out = episode[idx].clone()
        goal = episode.get(("next", "achieved_goal"))[future]
        out.set("desired_goal", goal.clone())
        out.set(("next", "desired_goal"), goal.clone())
        if not self.terminates:  # Fetch: the original flags, as before
            reward = self.chunk_reward(out, goal)
            out.set(("next", "reward"), reward.to(out.get(("next", "reward")).dtype))
            return out
        reward, success, length = self.chunk_outcome(out, goal)
        out.set(("next", "reward"), reward.to(out.get(("next", "reward")).dtype))
        if length is not None:
            self._stop_at(out, length)
        terminated = out.get(("next", "terminated"), None)
        shape = terminated.shape if terminated is not None else success.shape
        terminated = success.reshape(shape)
        out.set(("next", "terminated"), terminated)
        truncated = out.get(("next", "truncated"), None)
        done = terminated if truncated is None else terminated | truncated.reshape(shape).bool()
        out.set(("next", "done"), done)
        return out

    def _stop_at(self, out: TensorDictBase, length: Tensor) -> None:
        """Set ``out``'s executed length to ``length [T, 1]`` (at most the recorded one): the
        chunk length, its discount and the stacks' mask."""
        recorded = out.get(("next", "chunk_length"))
        out.set(("next", "chunk_length"), length.to(recorded.dtype).reshape(recorded.shape))
        discount = out.get(("next", "chunk_discount"), None)
        if discount is not None:
            value = self.gamma ** length.to(discount.dtype)
            out.set(("next", "chunk_discount"), value.reshape(discount.shape))
        mask = out.get(("next", "chunk", "mask"), None)
        if mask is not None:
            steps = torch.arange(mask.shape[-1], device=mask.device)
            out.set(("next", "chunk", "mask"), mask & (steps < length.reshape(-1, 1)))


class EpisodeSplitter:
    """Cut collector batches into finished episodes, keeping unfinished tails per env.

    Batches are ``[T]`` (one env) or ``[N, T]`` (``N`` envs, time last), as TorchRL
    collectors return them.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> done = torch.tensor([0, 1, 0, 0, 1, 0], dtype=torch.bool)[:, None]
        >>> td = TensorDict({("next", "done"): done, "x": torch.arange(6)}, [6])
        >>> [ep["x"].tolist() for ep in EpisodeSplitter().add(td)]
        [[0, 1], [2, 3, 4]]
    """

    def __init__(self) -> None:
        self._pending: dict[int, list[TensorDictBase]] = {}

    def add(self, batch: TensorDictBase) -> list[TensorDictBase]:
        if batch.ndim == 1:
            batch = batch.unsqueeze(0)
        batch = batch.reshape(-1, batch.shape[-1])
        episodes = []
        for env in range(batch.shape[0]):
            seq = batch[env]
            done = seq.get(("next", "done")).reshape(-1)
            start = 0
            for end in torch.nonzero(done).flatten().tolist():
                parts = self._pending.pop(env, []) + [seq[start : end + 1]]
                episodes.append(torch.cat(parts, 0) if len(parts) > 1 else parts[0])
                start = end + 1
            if start < seq.shape[0]:
                self._pending.setdefault(env, []).append(seq[start:])
        return episodes

    def reset(self) -> None:
        self._pending.clear()

    def drain(self) -> list[TensorDictBase]:
        """The unfinished tails (one per env that has one), forgotten here."""
        tails = [
            torch.cat(parts, 0) if len(parts) > 1 else parts[0] for parts in self._pending.values()
        ]
        self._pending.clear()
        return tails
