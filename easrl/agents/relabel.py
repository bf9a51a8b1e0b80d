"""What a learner stores of one collected batch: the batch, its hindsight copies, their pieces.

Off-policy learners (SAC) store more than they collected. :class:`ReplayRelabelling` is the
whole chain, in this order:

1. the batch's transitions, flattened (``[N, T] -> [N * T]``), as collected;
2. hindsight relabelling (:class:`~easrl.agents.her.HindsightRelabeller`): each episode
   that finished in this batch (:class:`~easrl.agents.her.EpisodeSplitter` keeps the
   unfinished tails for the next one) adds ``k`` copies per transition with future
   achieved goals;
3. sub-macro relabelling (:class:`~easrl.agents.sub_macro.SubMacroRelabeller`): every
   transition of 1 and 2 gets the features of its macro action, and random pieces of each
   macro action become transitions of their own; the per-step stacks are dropped.

Steps 2 and 3 are off when their relabeller is ``None``. On-policy learners (PPO) learn from
the batch as collected: :class:`KeepBatch`.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from easrl.agents.her import HindsightRelabeller
    >>> from easrl.agents.relabel import ReplayRelabelling
    >>> reward_fn = lambda ag, g: -(torch.linalg.vector_norm(ag - g, dim=-1) > 0.05).float()
    >>> T = 4
    >>> batch = TensorDict({
    ...     "desired_goal": torch.zeros(T, 3),
    ...     ("next", "desired_goal"): torch.zeros(T, 3),
    ...     ("next", "achieved_goal"): torch.rand(T, 3),
    ...     ("next", "reward"): -torch.ones(T, 1),
    ...     ("next", "done"): torch.tensor([0, 1, 0, 0]).bool()[:, None],
    ... }, [T])
    >>> relabel = ReplayRelabelling(her=HindsightRelabeller(reward_fn, k=2))
    >>> [part.shape[0] for part in relabel(batch)]  # the batch; 2 copies of its 2-step episode
    [4, 4]
"""

from __future__ import annotations

from tensordict import TensorDictBase

from easrl.agents.her import EpisodeSplitter, HindsightRelabeller
from easrl.agents.sub_macro import SubMacroRelabeller


class ReplayRelabelling:
    """The replay data of one collected batch: the batch, then HER copies, then sub-macro pieces.

    Args:
        her: hindsight relabelling of finished episodes, or ``None``.
        sub_macro: macro features and sub-macro pieces of every transition, or ``None``.

    Examples:
        >>> ReplayRelabelling().needs_step_stacks
        False
    """

    def __init__(
        self,
        her: HindsightRelabeller | None = None,
        sub_macro: SubMacroRelabeller | None = None,
    ) -> None:
        self.her = her
        self.sub_macro = sub_macro
        self.splitter = EpisodeSplitter()

    @property
    def needs_step_stacks(self) -> bool:
        """Whether a step reads the transform's per-step stacks (``("next", "chunk", ...)``)."""
        return self.her is not None or self.sub_macro is not None

    def __call__(self, batch: TensorDictBase) -> list[TensorDictBase]:
        """The transitions to store, in the order they are written to replay."""
        transitions = [batch.reshape(-1).exclude("collector")]
        if self.her is not None:
            transitions += self.hindsight_copies(batch)
        if self.sub_macro is not None:
            transitions = self.with_pieces(transitions)
        return transitions

    def hindsight_copies(self, batch: TensorDictBase) -> list[TensorDictBase]:
        """HER copies of the episodes that finished in ``batch`` (one part per episode)."""
        copies = []
        for episode in self.splitter.add(batch):
            relabelled = self.her.relabel_episode(episode.exclude("collector"))
            if relabelled.shape[0]:  # (an empty TensorDict's numel() is 1)
                copies.append(relabelled)
        return copies

    def flush(self) -> list[TensorDictBase]:
        """What to store of the episodes still unfinished, as if they ended now.

        Their transitions are stored already; this adds their hindsight copies (and those
        copies' pieces) and forgets them, so a restart begins with no pending episode.

        Examples:
            >>> ReplayRelabelling().flush()
            []
        """
        tails = self.splitter.drain()
        if self.her is None or not tails:
            return []
        copies = []
        for episode in tails:
            relabelled = self.her.relabel_episode(episode.exclude("collector"))
            if relabelled.shape[0]:
                copies.append(relabelled)
        return self.with_pieces(copies) if self.sub_macro is not None and copies else copies

    def with_pieces(self, transitions: list[TensorDictBase]) -> list[TensorDictBase]:
        """Every part with its macro features (stacks dropped), then all their pieces."""
        parts = [self.sub_macro(part) for part in transitions]
        return [p[0] for p in parts] + [piece for p in parts for piece in p[1:]]


class KeepBatch:
    """On-policy learners' relabelling: none, the batch as collected (``[N, T]``, time last).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> batch = TensorDict({"x": torch.zeros(2, 5)}, [2, 5])
        >>> [part.shape for part in KeepBatch()(batch)]
        [torch.Size([2, 5])]
    """

    her: HindsightRelabeller | None = None
    sub_macro: SubMacroRelabeller | None = None
    needs_step_stacks = False

    def __call__(self, batch: TensorDictBase) -> list[TensorDictBase]:
        return [batch]

    def flush(self) -> list[TensorDictBase]:
        """Nothing is pending between batches."""
        return []
