"""``Trainer`` (deprecated): one object over a run's parts; use the functions it wraps.

A run is built with :func:`easrl.train.builders.make_run`, trained with
:func:`easrl.train.loop.train` and rebuilt from its checkpoint with
:func:`easrl.train.checkpointing.restore_run`. ``Trainer`` bundles those behind one object
(``trainer.cfg``, ``.agent``, ``.env``, ``.decoder``, ``.state``); it warns once and goes in
the next release.

Examples:
    >>> import tempfile, warnings
    >>> from easrl.config import PPOConfig, TrainConfig, EnvConfig, ActionSpaceConfig
    >>> cfg = TrainConfig(env=EnvConfig(name="ContinuousWorld-DownOnly", goal_conditioned=False),
    ...     algo=PPOConfig(hidden=[8]), action_space=ActionSpaceConfig(name="primitive",
    ...     kind="primitive"))
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore", DeprecationWarning)
    ...     trainer = Trainer(cfg, tempfile.mkdtemp())
    >>> trainer.state.env_steps, type(trainer.agent).__name__
    (0, 'PPOAgent')
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

from easrl.config import TrainConfig
from easrl.decoders.base import ActionSequenceDecoder
from easrl.train import checkpointing, loop
from easrl.train.builders import RunParts, make_run

_warned = False


def _warn_once() -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            "easrl.train.trainer.Trainer is deprecated and goes in the next release; use "
            "easrl.train.builders.make_run, easrl.train.loop.train and "
            "easrl.train.checkpointing.restore_run",
            DeprecationWarning,
            stacklevel=3,
        )


class Trainer:
    """One run's :class:`~easrl.train.builders.RunParts` behind attribute names and methods.

    Args:
        cfg: a :class:`~easrl.config.TrainConfig`-shaped config.
        run_dir: the run's folder (logs, ``checkpoint.pt``, ``metrics.json``, plot).
        decoder: the decoder for non-primitive action spaces.
        decoder_info: where it came from (recorded in the summary).

    Examples:
        >>> Trainer.__name__
        'Trainer'
    """

    def __init__(
        self,
        cfg: TrainConfig,
        run_dir: str | os.PathLike,
        decoder: ActionSequenceDecoder | None = None,
        decoder_info: dict[str, Any] | None = None,
        run: RunParts | None = None,
    ) -> None:
        _warn_once()
        self.run = run or make_run(cfg, run_dir, decoder, decoder_info)

    @classmethod
    def from_checkpoint(
        cls, path: str | os.PathLike, run_dir: str | os.PathLike | None = None
    ) -> Trainer:
        """Rebuild a run from a checkpoint or run folder (:func:`~.checkpointing.restore_run`)."""
        run = checkpointing.restore_run(path, run_dir)
        return cls(run.cfg, run.run_dir, run=run)

    cfg = property(lambda self: self.run.cfg)
    run_dir = property(lambda self: self.run.run_dir)
    decoder = property(lambda self: self.run.decoder)
    env = property(lambda self: self.run.env)
    eval_env = property(lambda self: self.run.eval_env)
    agent = property(lambda self: self.run.agent)
    state = property(lambda self: self.run.progress)
    history = property(lambda self: self.run.history)
    sub_macro = property(lambda self: self.run.relabel.sub_macro)
    success_fn = property(lambda self: self.run.success_fn)

    @property
    def checkpoint_path(self) -> Path:
        return checkpointing.checkpoint_path(self.run)

    def state_dict(self) -> dict[str, Any]:
        return checkpointing.state_dict(self.run)

    def save(self, path: str | os.PathLike | None = None) -> Path:
        return checkpointing.save(self.run, path)

    def load(self, path: str | os.PathLike) -> None:
        checkpointing.load(self.run, path)

    def train(self) -> dict[str, Any]:
        return loop.train(self.run)
