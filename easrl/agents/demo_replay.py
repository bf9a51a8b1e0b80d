"""Demonstration replay: the base-task demos as SAC critic transitions, mixed into every batch.

The demos a latent action space is learned from are also valid experience. A critic that
reads what a macro action *does* (``critic_input="macro"``: its summed actions and relative
length, :class:`~easrl.agents.networks.MacroFeatures`) scores any executed action sequence,
so every window ``a_t .. a_{t+k-1}`` of a demo is an exact macro transition: from the
demo's state ``s_t``, the window's features, the rewards of its ``k`` steps, to
``s_{t+k}``, bootstrapped with ``gamma ** k``. No latent is needed for it (its ``"action"``
entry is a zero placeholder, as for sub-macro pieces). Primitive actions take the windows of
length 1, with the demo's action itself.

:func:`demo_transitions` cuts the windows: ``windows_per_step`` per demo step, their lengths
drawn from the decoder's own demo segments (what a macro action of this decoder looks
like), each with the demo's goal and ``her_k`` hindsight goals (achieved goals of later demo
steps, HER's "future" strategy; rewards recomputed with the task's reward function). On a
task whose episodes end at success (PointMaze: the reward function's ``terminal_success``), a
window, or a hindsight copy, whose goal is reached inside it ends at that step, as the env
would have ended it: ``terminated``, its length, next state and features cut there
(:meth:`~easrl.agents.her.HindsightRelabeller.chunk_outcome`); Fetch's windows are as before.
:class:`DemoReplay` keeps them apart from the replay buffer (they are never overwritten) and
fills a fixed fraction of every gradient batch with them, as RLPD (Ball et al. 2023,
symmetric sampling) and DDPGfD-style methods do.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from easrl.agents.demo_replay import demo_transitions
    >>> T = 6
    >>> demos = TensorDict({
    ...     "observation": torch.randn(T, 4), "action": torch.ones(T, 2),
    ...     "achieved_goal": torch.zeros(T, 3), "desired_goal": torch.ones(T, 3),
    ...     "episode": torch.zeros(T, dtype=torch.long),
    ...     ("next", "observation"): torch.randn(T, 4),
    ...     ("next", "achieved_goal"): torch.arange(T).float()[:, None].expand(T, 3),
    ...     ("next", "desired_goal"): torch.ones(T, 3),
    ...     ("next", "done"): (torch.arange(T) == T - 1)[:, None],
    ...     ("next", "terminated"): torch.zeros(T, 1, dtype=torch.bool),
    ...     ("next", "truncated"): (torch.arange(T) == T - 1)[:, None],
    ... }, [T])
    >>> reward_fn = lambda ag, g: -(torch.linalg.vector_norm(ag - g, dim=-1) > 0.05).float()
    >>> out = demo_transitions(demos, reward_fn, segment_lengths=[3], max_length=4,
    ...     latent_dim=5, windows_per_step=1, her_k=1, gamma=1.0, reward_mode="sum")
    >>> out.shape, out["macro_features"].shape, out["next", "chunk_length"][:T].flatten().tolist()
    (torch.Size([12]), torch.Size([12, 3]), [3, 3, 3, 3, 2, 1])
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor
from torchrl.data import ReplayBuffer

from easrl.agents.demo_bc import DEMO_ACTIONS_KEY, DEMO_KEY, DEMO_ONLY_KEYS, DEMO_VALID_KEY
from easrl.agents.her import HindsightRelabeller
from easrl.agents.sub_macro import MACRO_FEATURES_KEY, macro_features
from easrl.errors import DatasetError

RewardFn = Callable[[Tensor, Tensor], Tensor]
_FLAGS = ("done", "terminated", "truncated")


def _episode_bounds(episode: Tensor) -> tuple[Tensor, Tensor]:
    """Per flat step: the index of its episode's first step and one past its last."""
    if episode.numel() == 0:
        raise DatasetError("the demos hold no steps; collect demos first (demos.n_episodes)")
    change = torch.ones_like(episode, dtype=torch.bool)
    change[1:] = episode[1:] != episode[:-1]
    starts = torch.nonzero(change).flatten()
    ends = torch.cat([starts[1:], torch.tensor([episode.numel()])])
    owner = torch.cumsum(change.long(), 0) - 1
    return starts[owner], ends[owner]


def demo_transitions(
    demos: TensorDictBase,
    reward_fn: RewardFn,
    segment_lengths: Sequence[int] | None,
    max_length: int,
    latent_dim: int | None,
    windows_per_step: int = 2,
    her_k: int = 4,
    gamma: float = 0.99,
    reward_mode: str = "discounted",
    generator: torch.Generator | None = None,
    continuation: bool = False,
) -> TensorDict:
    """Macro (or primitive) transitions cut from demo episodes, with hindsight goals.

    Args:
        demos: a flat demo TensorDict (:class:`~easrl.demos.dataset.DemoDataset`'s layout:
            ``"observation"``, ``"achieved_goal"``, ``"desired_goal"``, ``"action"``,
            ``"episode"`` and their ``"next"`` entries, episodes one after another).
        reward_fn: ``(achieved, desired) -> reward`` per primitive step.
        segment_lengths: the lengths windows are drawn from (the decoder's demo segments);
            ``None`` for primitive actions (every window is one step).
        max_length: the decoder's ``L_max``: the padding the critic's features are computed
            over (their relative length is ``k / L_max``, as for executed macros).
        latent_dim: the size of the placeholder ``"action"`` of macro transitions.
        windows_per_step: windows starting at each demo step (macro transitions).
        her_k: hindsight copies per window, besides the demo's own goal.
        gamma, reward_mode: how the window's rewards are summed (the transform's).
        generator: for the lengths and the hindsight goals (reproducible).
        continuation: macro transitions also carry the demo's own next ``max_length``
            actions from the window's start, ``DEMO_ACTIONS_KEY`` ``[N, max_length, A]``,
            and which of them lie inside the demo episode, ``DEMO_VALID_KEY``
            ``[N, max_length]`` (behaviour cloning of the steps a macro runs,
            :mod:`easrl.agents.demo_bc`).

    Returns:
        ``[steps * windows_per_step * (1 + her_k)]`` transitions (``windows_per_step`` is 1
        for primitive actions), demo goals first.
    """
    macro = segment_lengths is not None
    if macro and len(segment_lengths) == 0:
        raise DatasetError("no demo segments to draw window lengths from; refit the decoder")
    # the window's reward: HER's chunk reward (it checks reward_mode), over the demo's steps
    hindsight = HindsightRelabeller(reward_fn, k=0, reward_mode=reward_mode, gamma=gamma)
    first, end = _episode_bounds(demos.get("episode").reshape(-1))
    n = first.numel()
    per = int(windows_per_step) if macro else 1
    start = torch.arange(n).repeat(per)
    if macro:
        pool = torch.as_tensor(list(segment_lengths), dtype=torch.long)
        draw = torch.randint(pool.numel(), start.shape, generator=generator)
        length = pool[draw].clamp(min=1, max=int(max_length))
    else:
        length = torch.ones_like(start)
    length = torch.minimum(length, end[start] - start)
    width = int(max_length) if macro else 1
    steps = torch.arange(width)
    index = torch.minimum(start[:, None] + steps, (start + length - 1)[:, None])
    last = start + length - 1
    # the demo's goal, then her_k future achieved goals (HER's "future": at or after the end)
    goals = [demos.get("desired_goal")[start]]
    future_ag = demos.get(("next", "achieved_goal"))
    for _ in range(int(her_k)):
        u = torch.rand(start.shape, generator=generator)
        span = end[start] - last
        pick = last + (u * span).long().clamp(max=span - 1)
        goals.append(future_ag[pick])
    copies = len(goals)
    goal = torch.cat(goals, 0)
    rep = lambda x: x.repeat(copies, *[1] * (x.ndim - 1))  # noqa: E731
    windows = TensorDict(
        {("next", "chunk", "achieved_goal"): rep(future_ag[index]),  # [W', L, G]
         ("next", "chunk_length"): rep(length[:, None])},
        batch_size=[goal.shape[0]],
    )  # fmt: skip
    nxt = demos.get("next")
    actions = demos.get("action").float()
    success = None
    if hindsight.terminates:  # a task ending at success: each copy ends at its first one
        reward, success, cut = hindsight.chunk_outcome(windows, goal)
        reward = reward.float()
        start, length = rep(start), cut.reshape(-1).to(length.dtype)
        last = start + length - 1
        index = torch.minimum(start[:, None] + steps, last[:, None])
        rep = lambda x: x  # noqa: E731  (every entry is per copy already)
    else:
        reward = hindsight.chunk_reward(windows, goal).float()
    out = TensorDict(
        {
            "observation": rep(demos.get("observation")[start]).float(),
            "achieved_goal": rep(demos.get("achieved_goal")[start]).float(),
            "desired_goal": goal.float(),
            ("next", "observation"): rep(nxt.get("observation")[last]).float(),
            ("next", "achieved_goal"): rep(future_ag[last]).float(),
            ("next", "desired_goal"): goal.float(),
            ("next", "reward"): reward,
        },
        batch_size=[goal.shape[0]],
    )
    for flag in _FLAGS:
        out.set(("next", flag), rep(nxt.get(flag)[last].reshape(-1, 1).bool()))
    if success is not None:  # terminated where the copy's goal is reached, else as the demo
        truncated = out.get(("next", "truncated")) & ~success
        out.set(("next", "terminated"), success)
        out.set(("next", "truncated"), truncated)
        out.set(("next", "done"), success | truncated)
    if macro:
        features = macro_features(actions[index], torch.zeros_like(length), length)
        out.set(MACRO_FEATURES_KEY, rep(features))
        out.set("action", torch.zeros(goal.shape[0], int(latent_dim)))
        out.set(("next", "chunk_length"), rep(length[:, None]))
        if continuation:
            ahead = start[:, None] + steps  # the demo's own steps from the window's start
            valid = ahead < end[start][:, None]
            ahead = torch.minimum(ahead, (end[start] - 1)[:, None])
            out.set(DEMO_ACTIONS_KEY, rep(actions[ahead]))
            out.set(DEMO_VALID_KEY, rep(valid))
    else:
        out.set("action", rep(actions[start]))
    return out


class DemoReplay:
    """A fixed set of demo transitions mixed into every SAC batch at ``fraction``.

    Args:
        transitions: what :func:`demo_transitions` cut.
        fraction: the share of each gradient batch drawn from the demos (``[0, 1)``); the
            rest comes from the replay buffer. Draws use torch's global generator, which a
            checkpoint restores, so a resumed run draws as an uninterrupted one.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, ReplayBuffer
        >>> online = ReplayBuffer(storage=LazyTensorStorage(10))
        >>> _ = online.extend(TensorDict({"x": torch.zeros(10), "y": torch.ones(10)}, [10]))
        >>> demo = DemoReplay(TensorDict({"x": torch.ones(4)}, [4]), fraction=0.25)
        >>> batch = demo.sample(online, 8)
        >>> batch.shape, sorted(batch.keys()), batch["x"].sum().item()
        (torch.Size([8]), ['from_demo', 'x'], 2.0)
    """

    def __init__(self, transitions: TensorDictBase, fraction: float) -> None:
        if not 0.0 <= float(fraction) < 1.0:
            raise ValueError(f"the demo fraction must be in [0, 1), got {fraction}")
        if transitions.shape[0] == 0:
            raise DatasetError("no demo transitions to replay; collect demos first")
        self.transitions = transitions
        self.fraction = float(fraction)
        keys = list(transitions.keys(True, True))
        # what only demo rows carry (behaviour cloning's targets): zeros on online rows
        self._demo_only = [k for k in keys if k in DEMO_ONLY_KEYS]
        self._keys = [k for k in keys if k not in DEMO_ONLY_KEYS]

    def __len__(self) -> int:
        return int(self.transitions.shape[0])

    def sample(self, buffer: ReplayBuffer, batch_size: int) -> TensorDictBase:
        """``batch_size`` transitions: ``round(fraction * batch_size)`` demo ones last.

        Each row's ``DEMO_KEY`` entry (``[N, 1]`` bool) says whether it is a demo one, for
        behaviour cloning (:mod:`easrl.agents.demo_bc`).
        """
        n_demo = int(round(self.fraction * batch_size))
        online = buffer.sample(batch_size - n_demo).select(*self._keys)
        if n_demo == 0:
            return online
        demo = self.transitions[torch.randint(len(self), (n_demo,))]
        only = demo.select(*self._demo_only)
        demo = demo.select(*self._keys).apply(lambda d, o: d.to(o.dtype), online)
        batch = torch.cat([online, demo], 0)
        for key in self._demo_only:
            value = only.get(key)
            blank = torch.zeros(batch_size - n_demo, *value.shape[1:], dtype=value.dtype)
            batch.set(key, torch.cat([blank, value], 0))
        mark = torch.zeros(batch_size, 1, dtype=torch.bool)
        mark[batch_size - n_demo :] = True
        batch.set(DEMO_KEY, mark)
        return batch
