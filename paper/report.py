"""The paper's results report, in three calls: :func:`collect` a sweep's run folders into an
experiment's small result files, :func:`load_results` to read them back, and :func:`render`
``docs/results.md`` from them; :func:`migrate` brings an experiment's collected ``runs.csv``
to today's columns (the ``arm`` column backfilled for rows collected before it).

The work is done in modules of one job each: :mod:`paper.runs` (run folders and result
files), :mod:`paper.stats` (mean ± 95% t CI over seeds), :mod:`paper.experiments` (the
paper's experiments, each with its table and verdicts), :mod:`paper.tables`,
:mod:`paper.plots`, :mod:`paper.notes` (the page's prose kept beside the results) and
:mod:`paper.render` (the page). Light to import: no torch, no MuJoCo.

Examples:
    >>> import tempfile
    >>> from pathlib import Path
    >>> docs = Path(tempfile.mkdtemp())
    >>> render(docs / "results", docs).name
    'results.md'
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from paper.experiments import EXPERIMENTS, PAPER_SEEDS, spec_of
from paper.render import load_results, render
from paper.runs import collect_runs, migrate_results

__all__ = ["EXPERIMENTS", "PAPER_SEEDS", "collect", "load_results", "migrate", "render"]


def collect(
    name: str,
    run_roots: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike = "paper/results",
    command: str | Sequence[str] | None = None,
    note: str = "",
    hardware: str | None = None,
    where: Mapping[str, str] | None = None,
    append: bool = False,
) -> Path:
    """Save the result files of experiment ``name`` (a key of :data:`EXPERIMENTS`) from its
    run folders under ``run_roots``, grouped by the experiment's compared settings; the
    arguments are :func:`paper.runs.collect_runs`'.

    Raises:
        ValueError: unknown experiment, or with ``append``, a run already collected.
        FileNotFoundError: no finished run folder under ``run_roots``.
    """
    spec = spec_of(name)
    return collect_runs(
        name,
        spec.group_by,
        run_roots,
        out_dir,
        command=command,
        note=note,
        hardware=hardware,
        where=where,
        append=append,
        pin=spec.pinned,
    )


def migrate(name: str, out_dir: str | os.PathLike = "paper/results") -> tuple[Path, int]:
    """Rewrite experiment ``name``'s ``runs.csv`` under ``out_dir`` with a column for each of
    its group keys, filled in for rows collected before the key existed (the ``arm`` of such
    rows backfilled from their recorded settings, :func:`paper.runs.fill_arms`); curves and
    meta are left as they are. Rendering reads old files the same way, so this only writes
    down what the page already shows. Returns the file and how many arms it backfilled.

    Raises:
        ValueError: unknown experiment.
        FileNotFoundError: the experiment has no collected ``runs.csv``.
    """
    spec = spec_of(name)
    folder = Path(out_dir) / name
    filled = migrate_results(folder, spec.group_by)
    return folder / "runs.csv", filled
