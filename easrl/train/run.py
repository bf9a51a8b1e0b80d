"""One run from a config: validate, build the decoder (cached), train, write ``metrics.json``.

:func:`run_from_config` is what ``scripts/train.py`` calls; :func:`format_summary` is what it
prints at the end (both have runnable examples).
"""

from __future__ import annotations

import os
import time
from typing import Any

import torch

from easrl.config import TrainConfig, to_plain
from easrl.locks import RunFolderInUseError, run_folder_lock
from easrl.train.builders import make_run
from easrl.train.checkpointing import keep_decoder_in_run, saved_decoder_path
from easrl.train.decoder_builder import action_space_of, make_decoder
from easrl.train.loop import train
from easrl.train.metrics import read_metrics, write_metrics

__all__ = ["format_summary", "read_metrics", "run_from_config", "write_metrics"]


def format_summary(summary: dict[str, Any]) -> str:
    """The end-of-run summary printed by ``scripts/train.py``."""
    dec = summary.get("decoder") or {}
    lines = [
        "",
        f"== easrl: {summary['env']} / {summary['algo']} / {summary['action_space']} "
        f"(seed {summary['seed']}) ==",
        f"  eval success rate   {summary['success_rate']:.3f}",
        f"  eval return         {summary['return_mean']:.2f}",
        f"  mean macro length   {summary['macro_length_mean']:.2f} env steps per policy step",
        f"  env steps           {summary['env_steps']} ({summary['policy_steps']} policy steps, "
        f"{summary['updates']} updates)",
        f"  wall time           {summary.get('total_wall_time_s', 0.0):.1f} s total, "
        f"{summary['train_wall_time_s']:.1f} s training",
    ]
    if dec.get("path"):
        how = "reused" if dec.get("cached") else f"built in {dec.get('build_seconds', 0):.1f} s"
        lines.append(f"  decoder             {dec['path']} ({how})")
    lines += [
        f"  logs                {summary['logs']}",
        f"  checkpoint          {summary['checkpoint']}",
        f"  metrics             {summary['run_dir']}/metrics.json",
    ]
    if summary.get("learning_curve"):
        lines.append(f"  learning curve      {summary['learning_curve']}")
    if summary.get("resumed"):
        lines.append(f"  resumed             {summary['resumed']} time(s)")
    return "\n".join(lines)


def run_from_config(
    cfg: TrainConfig,
    run_dir: str | os.PathLike,
    catch_errors: bool = False,
    resume_command: str | None = None,
) -> dict:
    """Validate, build the decoder (cached), train, evaluate, write ``metrics.json``.

    The run folder is locked for the run's life (:func:`easrl.locks.run_folder_lock`): a
    second run in the same folder fails at once, naming the first one's PID.

    Args:
        catch_errors: on an exception, write ``metrics.json`` with ``status: "error"`` and
            the traceback and return it instead of raising (one failed job of a sweep must
            not stop the others); a folder held by another run is left untouched.
        resume_command: printed when SIGINT/SIGTERM stop the run (see
            :func:`easrl.train.loop.train`).

    Examples:
        >>> import tempfile
        >>> from easrl.config import (ActionSpaceConfig, EnvConfig, LoggerConfig, SACConfig,
        ...     SACScheduleConfig, TrainConfig)
        >>> cfg = TrainConfig(env=EnvConfig(name="ContinuousWorld-DownOnly",
        ...     goal_conditioned=False, max_episode_steps=20, num_envs=2),
        ...     algo=SACConfig(hidden=[8], batch_size=8,
        ...     schedule=SACScheduleConfig(init_random_frames=8)),
        ...     action_space=ActionSpaceConfig(name="primitive", kind="primitive"),
        ...     logger=LoggerConfig(wandb=False), total_env_steps=32, eval_every=0,
        ...     eval_episodes=1, checkpoint_every=0, progress=False, plot=False)
        >>> summary = run_from_config(cfg, tempfile.mkdtemp())
        >>> summary["status"], summary["env_steps"]
        ('ok', 32)
        >>> format_summary(summary).splitlines()[1]
        '== easrl: ContinuousWorld-DownOnly / sac / primitive (seed 0) =='
    """
    import traceback

    from easrl.config_validation import validate

    start = time.perf_counter()
    try:
        validate(cfg)
        with run_folder_lock(run_dir):  # held for the run's life: one run per folder
            torch.set_num_threads(int(cfg.threads))
            low, high, action_dim = action_space_of(cfg)
            decoder, info = make_decoder(
                cfg,
                low,
                high,
                action_dim,
                progress=cfg.progress,
                decoder_path=saved_decoder_path(cfg, run_dir),  # a resume: the stored file
            )
            keep_decoder_in_run(run_dir, info)  # the run folder stays whole if artifacts/ moves
            summary = train(make_run(cfg, run_dir, decoder, info), resume_command)
            if summary.get("already_finished"):
                return summary  # its metrics.json stays as the run wrote it
            summary["total_wall_time_s"] = round(time.perf_counter() - start, 2)
            summary["config"] = to_plain(cfg)
            write_metrics(run_dir, summary)
            return summary
    except Exception as err:
        if not catch_errors:
            raise
        summary = {
            "status": "error",
            "error": f"{type(err).__name__}: {err}",
            "traceback": traceback.format_exc(),
            "total_wall_time_s": round(time.perf_counter() - start, 2),
            "run_dir": str(run_dir),
        }
        if not isinstance(err, RunFolderInUseError):  # that folder is another run's
            write_metrics(run_dir, summary)
        return summary
