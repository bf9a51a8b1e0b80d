"""Train a policy in a learned latent action space (EASRL) or a baseline.

python scripts/train.py env=FetchReach
python scripts/train.py -m env=ContinuousWorld-DownOnly algo=ppo,sac seed=0,1,2
python scripts/train.py --help

A bad setting ends the run before any work with one line on stderr (``error: ...``). A
sweep (``-m``) runs every job even when some fail, then lists the failed ones and exits 1.
SIGINT / SIGTERM stop training at its next checkpoint, print the command that resumes it
and exit 130 / 143.
"""

from __future__ import annotations

import contextlib
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from hydra.experimental.callback import Callback  # noqa: E402
from hydra.types import RunMode  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from easrl.checkpoint import check_writable_dir  # noqa: E402
from easrl.config import register_configs  # noqa: E402
from easrl.errors import CheckpointError, one_line_errors, run_script  # noqa: E402
from easrl.locks import run_folder_lock  # noqa: E402
from easrl.train.metrics import read_metrics  # noqa: E402
from easrl.train.run import format_summary, run_from_config  # noqa: E402

register_configs()


def sweep_failures(sweep_dir: Path, since: float) -> list[tuple[str, str]]:
    """``(run folder, what went wrong)`` for each job of the sweep in ``sweep_dir`` started
    after ``since`` whose ``metrics.json`` is missing or does not say ``status: ok``."""
    jobs = sorted({p.parent for p in sweep_dir.rglob(".hydra") if p.is_dir()})
    if not jobs:  # hydra.output_subdir=null: every sub-folder is a job
        jobs = sorted(p for p in sweep_dir.iterdir() if p.is_dir())
    failed = []
    for job in jobs:
        if job.stat().st_mtime < since:
            continue  # a job of an earlier sweep into the same folder
        try:
            summary = read_metrics(job / "metrics.json")
        except FileNotFoundError:
            failed.append((str(job), "no metrics.json: the run died"))
            continue
        except CheckpointError as err:
            failed.append((str(job), str(err)))
            continue
        if summary.get("status") != "ok":
            failed.append((str(job), str(summary.get("error", summary.get("status")))))
    return failed


class SweepReport(Callback):
    """Hydra callback (added to every ``-m`` run): after the sweep, find its failed jobs."""

    failures: list[tuple[str, str]] = []

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self.start = time.time() - 1.0

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        found = sweep_failures(Path(str(config.hydra.sweep.dir)), getattr(self, "start", 0.0))
        SweepReport.failures[:] = found


def resume_command(task_overrides: list[str], run_dir: str) -> str:
    """The command that continues the run in ``run_dir`` (printed when a signal stops it).

    Examples:
        >>> resume_command(["algo=ppo", "seed=3", "resume=false"], "runs/a b")
        "python scripts/train.py algo=ppo seed=3 'hydra.run.dir=runs/a b'"
    """
    kept = [o for o in task_overrides if not o.startswith(("resume=", "+resume="))]
    return shlex.join(["python", "scripts/train.py", *kept, f"hydra.run.dir={run_dir}"])


def _train(cfg: DictConfig, run_dir: str, multirun: bool) -> float | None:
    command = resume_command(list(HydraConfig.get().overrides.task), run_dir)
    summary = run_from_config(cfg, run_dir, catch_errors=multirun, resume_command=command)
    if summary["status"] != "ok":  # multirun: recorded in metrics.json, the sweep goes on
        print(
            f"[easrl] run failed: {summary['error']} (see {summary['run_dir']}/metrics.json)",
            file=sys.stderr,
        )
        return None
    print(format_summary(summary))
    return float(summary["success_rate"])


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    hc = HydraConfig.get()
    run_dir = hc.runtime.output_dir
    if hc.mode == RunMode.MULTIRUN:
        return _train(cfg, run_dir, multirun=True)
    with one_line_errors(cfg):
        check_writable_dir(run_dir, "run folder (hydra.run.dir)")
        return _train(cfg, run_dir, multirun=False)


def _is_multirun(argv: list[str]) -> bool:
    return any(a in ("-m", "--multirun") or a.lower() == "hydra.mode=multirun" for a in argv)


def _given_run_dir(argv: list[str]) -> str | None:
    """The ``hydra.run.dir=`` given on the command line (``None``: not given, or computed).

    Examples:
        >>> _given_run_dir(["seed=1", "hydra.run.dir=runs/a"]), _given_run_dir(["seed=1"])
        ('runs/a', None)
    """
    if any(a in ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i") for a in argv):
        return None  # nothing runs: nothing to lock (and no folder to create)
    dirs = [a.split("=", 1)[1] for a in argv if a.startswith("hydra.run.dir=")]
    return dirs[-1] if dirs and "${" not in dirs[-1] else None


if __name__ == "__main__":
    sweep = _is_multirun(sys.argv[1:])
    if sweep:
        sys.argv.append(f"+hydra.callbacks.easrl_sweep_report._target_={__name__}.SweepReport")
    with contextlib.ExitStack() as held:
        given = None if sweep else _given_run_dir(sys.argv[1:])
        if given is not None:  # lock it before Hydra writes its .hydra/ files there
            with one_line_errors():
                held.enter_context(run_folder_lock(given))
        run_script(main, "scripts/train.py")
    if sweep and SweepReport.failures:
        for job, error in SweepReport.failures:
            print(f"[easrl] failed: {job}: {error}", file=sys.stderr)
        print(
            f"error: {len(SweepReport.failures)} run(s) of the sweep failed (listed above; "
            "each folder's metrics.json holds the traceback); the other runs finished",
            file=sys.stderr,
        )
        sys.exit(1)
