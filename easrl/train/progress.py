"""A run's counters: :class:`Progress`, saved as its checkpoint's ``"state"``.

Examples:
    >>> progress = Progress()
    >>> progress.env_steps += 40
    >>> Progress.from_state(progress.state()).env_steps
    40
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields


@dataclass
class Progress:
    """How far a run has got; the loop, the update schedule and the checkpoints write it.

    Attributes:
        env_steps: primitive env steps taken.
        policy_steps: decisions taken (one per macro action).
        updates: gradient updates taken (PPO: one per batch).
        episodes: training episodes finished.
        iteration: collector batches taken.
        wall_time: training seconds so far (over every resume).
        resumed: how many times the run was resumed.
        update_carry: the fraction of an update SAC's schedule carries to the next batch.
        finished: the run reached its budget.
        timing: collection and update seconds once the first update ran
            (:func:`easrl.train.loop.train` adds them; ``metrics.json``'s ``timing``).

    Examples:
        >>> Progress(env_steps=10, updates=2).state()["updates"]
        2
    """

    env_steps: int = 0
    policy_steps: int = 0
    updates: int = 0
    episodes: int = 0
    iteration: int = 0
    wall_time: float = 0.0
    resumed: int = 0
    update_carry: float = 0.0
    finished: bool = False
    timing: dict[str, float] = field(default_factory=dict)

    def state(self) -> dict[str, object]:
        """The plain form a checkpoint stores."""
        return asdict(self)

    def load(self, state: dict[str, object]) -> None:
        """Take a checkpoint's ``"state"``, in place (the update schedule holds this object);
        keys an older checkpoint lacks keep their values."""
        known = {f.name for f in fields(self)}
        for key, value in state.items():
            if key in known:
                setattr(self, key, dict(value) if key == "timing" else value)  # type: ignore[call-overload]

    @classmethod
    def from_state(cls, state: dict[str, object]) -> Progress:
        """A new :class:`Progress` from a checkpoint's ``"state"``."""
        progress = cls()
        progress.load(state)
        return progress
