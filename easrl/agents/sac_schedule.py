"""SAC's update schedule: warm-up, updates per unit of collected data, actor delay, prior start.

:class:`SACUpdateSchedule` is what a SAC run calls after each collected batch has been
stored in the replay buffer: once past the warm-up (``algo.schedule.init_random_frames``
policy steps, and a buffer of at least :data:`MIN_UPDATE_BATCH` transitions), it takes
``utd_ratio`` gradient steps per unit of ``utd_basis`` (env steps, decisions or stored
transitions; the fraction left over is carried to the next batch in
:attr:`easrl.train.progress.Progress.update_carry`); the actor and alpha step on every
``actor_every``-th update only. With ``algo.prior.init_steps``, the first update is
preceded by that many steps fitting the actor to the skill prior (SPiRL's start). A share
of every gradient batch can come from the demos (:class:`~easrl.agents.demo_replay.DemoReplay`).

Examples:
    >>> units_of_data("decisions", env_steps=40, decisions=8, transitions=[])
    8
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from tensordict import TensorDictBase
from torchrl.data import ReplayBuffer

from easrl.agents.demo_replay import DemoReplay
from easrl.agents.sac import SACAgent
from easrl.config import UTD_BASES, SACConfig

MIN_UPDATE_BATCH = 32
"""SAC updates start once the buffer holds this many transitions."""


class UpdateCounters(Protocol):
    """The counters the schedule reads and writes (:class:`easrl.train.progress.Progress`).

    Examples:
        >>> from easrl.train.progress import Progress
        >>> counters: UpdateCounters = Progress()
        >>> counters.updates, counters.update_carry
        (0, 0.0)
    """

    policy_steps: int
    updates: int
    update_carry: float


def units_of_data(
    basis: str, env_steps: int, decisions: int, transitions: Sequence[TensorDictBase]
) -> int:
    """How many units of ``algo.schedule.utd_basis`` a collected batch brought."""
    if basis == "env_steps":
        return env_steps
    if basis == "decisions":
        return decisions
    if basis == "transitions":
        return sum(int(part.shape[0]) for part in transitions)
    raise ValueError(f"algo.schedule.utd_basis={basis!r} is not one of {UTD_BASES}")


class SACUpdateSchedule:
    """SAC's gradient updates after each stored batch (see the module docstring).

    Args:
        agent: the SAC agent (its replay buffer already holds the batch).
        cfg: its config (``batch_size``, ``schedule``, ``prior.init_steps``).
        counters: the run's :class:`~easrl.train.progress.Progress` (checkpointed, so a
            resumed run keeps the carried fraction and the actor's phase).
        device: where a sampled batch goes.
        demo_replay: mixes demo windows into every gradient batch (``None``: off).

    Examples:
        >>> from torchrl.data import Bounded
        >>> from easrl.agents.sac import make_sac
        >>> from easrl.train.progress import Progress
        >>> agent = make_sac({"observation": 3}, Bounded(-1.0, 1.0, shape=(2,)),
        ...     SACConfig(hidden=[8]))
        >>> schedule = SACUpdateSchedule(agent, agent.cfg, Progress())
        >>> schedule([], env_steps=8, decisions=8)  # still in the warm-up: no update
        {}
    """

    def __init__(
        self,
        agent: SACAgent,
        cfg: SACConfig,
        counters: UpdateCounters,
        device: str = "cpu",
        demo_replay: DemoReplay | None = None,
    ) -> None:
        self.agent, self.cfg, self.counters = agent, cfg, counters
        self.device, self.demo_replay = device, demo_replay

    def _sample(self, buffer: ReplayBuffer, batch_size: int) -> TensorDictBase:
        if self.demo_replay is None:
            return buffer.sample(batch_size)
        return self.demo_replay.sample(buffer, batch_size)

    def __call__(
        self, transitions: Sequence[TensorDictBase], env_steps: int, decisions: int
    ) -> dict[str, float]:
        """Take the updates this batch earned; returns the last update's ``train/...`` stats."""
        cfg, schedule, counters = self.cfg, self.cfg.schedule, self.counters
        buffer = self.agent.buffer
        warm = counters.policy_steps >= schedule.init_random_frames
        if not warm or len(buffer) < min(cfg.batch_size, MIN_UPDATE_BATCH):
            return {}
        counters.update_carry += schedule.utd_ratio * units_of_data(
            schedule.utd_basis, env_steps, decisions, transitions
        )
        n_updates = int(counters.update_carry)
        counters.update_carry -= n_updates
        stats: dict[str, float] = {}
        init_steps = int(cfg.prior.init_steps)
        if init_steps and counters.updates == 0 and n_updates:
            # SPiRL's start: the policy begins as the prior (on the warm-up's states)
            batch_size = min(cfg.batch_size, len(buffer))
            kl = self.agent.fit_actor_to_prior(
                lambda: buffer.sample(batch_size).to(self.device), init_steps
            )
            stats["prior_init_kl"] = kl
        actor_every = max(1, int(schedule.actor_every))
        for index in range(n_updates):
            # long macro actions give few transitions: sample what there is until the
            # buffer holds a full batch
            batch_size = min(cfg.batch_size, len(buffer))
            step = self.agent.update(
                self._sample(buffer, batch_size).to(self.device),
                update_actor=counters.updates % actor_every == 0,
                diagnostics=index == n_updates - 1,  # only the batch's last update is logged
            )
            stats = {**stats, **step}
            counters.updates += 1
        return {f"train/{k}": v for k, v in stats.items()}
