"""Collect finished training runs into small result files, and render docs/results.md.

    python paper/scripts/report.py render             # results/ -> docs/results.md (+ PNGs)
    python paper/scripts/report.py collect paper_smdp multirun/paper_smdp/<date> 'note=...'
    python paper/scripts/report.py collect paper_search multirun/paper_smdp/<date> \\
        multirun/paper_search/<date> 'where={action_space.smdp: True}'
    python paper/scripts/report.py collect paper_fetch multirun/paper_fetch/<date> append=true
    python paper/scripts/report.py migrate fetch_pick_and_place  # runs.csv -> today's columns
    python paper/scripts/report.py --help

Options are Hydra overrides of paper/conf/report.yaml. See paper/runs.py for the file
formats and paper/stats.py for the statistics (mean ± 95% t CI over seeds).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`

from omegaconf import DictConfig, OmegaConf  # noqa: E402

from paper.cli import UsageError, run_script  # noqa: E402
from paper.experiments import EXPERIMENTS  # noqa: E402
from paper.report import collect, migrate, render  # noqa: E402

ACTIONS = ("collect", "render", "migrate")


def _as_list(value: object) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    return [str(v) for v in value]


def task(cfg: DictConfig) -> None:
    """Run ``cfg.action`` (see paper/conf/report.yaml)."""
    if cfg.action not in ACTIONS:
        raise UsageError(
            f"action={cfg.action}: name the action, {', '.join(ACTIONS[:-1])} or "
            f"{ACTIONS[-1]}, e.g. python paper/scripts/report.py render"
        )
    if cfg.action == "render":
        print(f"wrote {render(cfg.results, cfg.docs)}")
        return
    if cfg.experiment not in EXPERIMENTS:
        raise UsageError(
            f"experiment={cfg.experiment}: pick one of {', '.join(EXPERIMENTS)}, e.g. "
            "python paper/scripts/report.py collect paper_smdp multirun/<date>"
        )
    if cfg.action == "migrate":
        try:
            path, filled = migrate(cfg.experiment, cfg.results)
        except FileNotFoundError as err:
            raise UsageError(str(err)) from None
        print(f"wrote {path} ({filled} arms backfilled)")
        return
    runs = _as_list(cfg.runs)
    if not runs:
        raise UsageError(
            "collect needs the sweep folders: python paper/scripts/report.py collect "
            f"{cfg.experiment} multirun/<date> (or runs=[a,b])"
        )
    where = OmegaConf.to_container(cfg.where) if cfg.where is not None else {}
    if not isinstance(where, dict):
        raise UsageError(f"where={cfg.where}: write a mapping, 'where={{dotted.key: value}}'")
    try:
        out = collect(
            cfg.experiment,
            runs,
            cfg.results,
            command=_as_list(cfg.command) or None,
            note=str(cfg.note or ""),
            hardware=cfg.hardware,
            where={str(k): str(v) for k, v in where.items()},
            append=bool(cfg.append),
        )
    except (FileNotFoundError, ValueError) as err:
        raise UsageError(str(err)) from None
    print(f"wrote {out}/runs.csv, curves.csv, meta.json")


def main(argv: list[str] | None = None) -> int:
    return run_script(task, "report", ("action", "experiment", "runs..."), argv)


if __name__ == "__main__":
    sys.exit(main())
