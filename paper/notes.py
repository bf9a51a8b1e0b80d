"""The page's prose that is data: notes kept as Markdown files beside the results.

``docs/results.md`` shows, around each experiment's numbers, text that belongs to the runs
rather than to the code: what the compared arms were and how their setup changed between
runs, why an experiment has not been run, and where our setup differs from the paper's.
It lives in ``paper/results/`` and is edited there:

- ``<experiment>/setup.md``: the section's *Setup* paragraph;
- ``<experiment>/not_run_yet.md``: why the experiment has not been run (shown until it is);
- ``<experiment>/decoder_ceiling.md``: the paragraph over the decoder-ceiling tables
  (default :data:`paper.probes.ceiling_record.CEILING_INTRO`);
- ``gaps.md``: the list at the end of the page, one ``- `` item per difference.

A file may be wrapped freely: its lines are joined with single spaces, paragraphs (blank
lines between) and list items (an unindented ``- ``, its further lines indented) stay apart,
and ``# `` title lines are for the reader.

Examples:
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "gaps.md").write_text("# Gaps\\n\\n- one\\n  item\\n- two\\n")
    >>> read_prose(folder / "gaps.md")
    ['- one item', '- two']
    >>> experiment_notes(folder, "paper_smdp").setup
    ''
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ExperimentNotes", "GAPS_FILE", "read_prose", "experiment_notes", "gaps"]

GAPS_FILE = "gaps.md"
"""In the results folder: where our setup differs from the paper's."""


@dataclass(frozen=True)
class ExperimentNotes:
    """An experiment's prose from its results folder (``""`` where it has none).

    Examples:
        >>> ExperimentNotes(setup="EASRL-PPO.").not_run_yet
        ''
    """

    setup: str = ""
    not_run_yet: str = ""
    ceiling_intro: str = ""


def read_prose(path: str | os.PathLike) -> list[str]:
    """The paragraphs and list items of a Markdown file, each on one line (``[]`` if the
    file does not exist)."""
    path = Path(path)
    if not path.is_file():
        return []
    blocks: list[list[str]] = []
    fresh = True  # the next line starts a new block
    for line in path.read_text().splitlines():
        text = line.strip()
        if not text or line.startswith("# "):
            fresh = True
            continue
        if fresh or line.startswith("- "):  # an item starts unindented; its lines are indented
            blocks.append([])
        blocks[-1].append(text)
        fresh = False
    return [" ".join(block) for block in blocks]


def _paragraph(path: Path) -> str:
    return "\n\n".join(read_prose(path))


def experiment_notes(results_dir: str | os.PathLike, name: str) -> ExperimentNotes:
    """The notes of experiment ``name`` under ``results_dir``."""
    folder = Path(results_dir) / name
    return ExperimentNotes(
        setup=_paragraph(folder / "setup.md"),
        not_run_yet=_paragraph(folder / "not_run_yet.md"),
        ceiling_intro=_paragraph(folder / "decoder_ceiling.md"),
    )


def gaps(results_dir: str | os.PathLike) -> list[str]:
    """The items of ``<results_dir>/gaps.md`` (without their ``- ``)."""
    return [item.removeprefix("- ") for item in read_prose(Path(results_dir) / GAPS_FILE)]
