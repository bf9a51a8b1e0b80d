"""The run's loggers: CSV always; wandb (offline by default) and TensorBoard as configured.

Examples:
    >>> import tempfile
    >>> from pathlib import Path
    >>> from easrl.config import LoggerConfig, TrainConfig
    >>> loggers = make_loggers(TrainConfig(logger=LoggerConfig(wandb=False)),
    ...                        Path(tempfile.mkdtemp()), "demo")
    >>> [type(logger).__name__ for logger in loggers], wandb_run_id(loggers, default="kept")
    (['CSVLogger'], 'kept')
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from easrl.config import TrainConfig, to_plain


def make_loggers(
    cfg: TrainConfig, run_dir: Path, exp_name: str, wandb_id: str | None = None, start_step: int = 0
) -> list:
    """CSV always; wandb (offline by default) and TensorBoard as configured.

    ``start_step`` is the env step the run (re)starts from: TensorBoard hides what an
    earlier run in this folder logged past it (``SummaryWriter(purge_step=...)``), as
    :func:`easrl.train.scalar_logs.trim_scalar_logs` does for the CSV logs.
    """
    from torchrl.record.loggers import CSVLogger

    loggers: list = [CSVLogger(exp_name, log_dir=str(run_dir / "logs"))]
    mode = os.environ.get("WANDB_MODE") if os.environ.get("WANDB_MODE") == "disabled" else None
    mode = mode or cfg.logger.mode
    if cfg.logger.wandb and mode != "disabled":
        from torchrl.record.loggers.wandb import WandbLogger

        loggers.append(
            WandbLogger(
                exp_name,
                offline=mode == "offline",
                save_dir=str(run_dir),
                project=cfg.logger.project,
                id=wandb_id,
                mode=mode,
                config=to_plain(cfg),
                log_env_packages=False,
            )
        )
    if cfg.logger.tensorboard:
        try:
            import tensorboard  # noqa: F401
        except ImportError as err:
            raise ImportError(
                "logger=tensorboard needs the tensorboard package: pip install -e '.[tensorboard]' "
                "(or use logger=csv / logger=wandb)"
            ) from err
        loggers.append(
            _resumable_tensorboard_logger(exp_name, run_dir / "tensorboard", start_step + 1)
        )
    return loggers


def _resumable_tensorboard_logger(exp_name: str, log_dir: Path, purge_step: int) -> Any:
    """TorchRL's TensorBoard logger whose writer hides earlier events at ``purge_step`` or
    later (TorchRL's own creates its ``SummaryWriter`` without one)."""
    from torch.utils.tensorboard import SummaryWriter
    from torchrl.record.loggers.tensorboard import TensorboardLogger

    class _PurgingTensorboardLogger(TensorboardLogger):
        def _create_experiment(self) -> SummaryWriter:
            return SummaryWriter(
                log_dir=os.path.join(self.log_dir, self.exp_name), purge_step=purge_step
            )

    return _PurgingTensorboardLogger(exp_name, log_dir=str(log_dir))


def wandb_run_id(loggers: list, default: str | None = None) -> str | None:
    """The wandb run's id (a resumed run logs to the same wandb run), or ``default``."""
    for logger in loggers:
        if type(logger).__name__ == "WandbLogger":
            return getattr(logger.experiment, "id", None)
    return default


def finish_loggers(loggers: list) -> None:
    """End the wandb run, if any (the CSV and TensorBoard loggers write as they go)."""
    for logger in loggers:
        if type(logger).__name__ == "WandbLogger":
            logger.experiment.finish()
