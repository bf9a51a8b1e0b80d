"""The run a probe reads: a SAC run's trainer, rebuilt from its checkpoint, and the latest
transitions of its replay buffer (the states it last trained on).

Examples:
    >>> import tempfile
    >>> from easrl.errors import CheckpointError
    >>> try:
    ...     load_probed_run(tempfile.mkdtemp() + "/missing", states=8)
    ... except CheckpointError as err:
    ...     print("does not exist" in str(err))
    True
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tensordict import TensorDictBase

    from easrl.train.trainer import Trainer

__all__ = ["load_probed_run"]


def load_probed_run(run: str | os.PathLike, states: int) -> tuple[Trainer, TensorDictBase]:
    """The SAC :class:`~easrl.train.trainer.Trainer` rebuilt from ``run`` (a folder or its
    checkpoint) and the latest ``states`` transitions of its replay buffer.

    Raises:
        easrl.errors.CheckpointError: ``run`` holds no readable checkpoint.
        ValueError: the run is not a SAC run, or its replay buffer is empty.
    """
    from easrl.agents.sac import latest_transitions
    from easrl.train.trainer import Trainer

    trainer = Trainer.from_checkpoint(run)
    if trainer.cfg.algo.name != "sac":
        raise ValueError(
            f"{run}: the probes read a SAC run's critics, actor and replay buffer; this run "
            f"is algo={trainer.cfg.algo.name}"
        )
    if len(trainer.agent.buffer) == 0:
        raise ValueError(f"{run}: the checkpoint's replay buffer is empty")
    return trainer, latest_transitions(trainer.agent.buffer, states)
