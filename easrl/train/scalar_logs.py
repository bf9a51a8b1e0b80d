"""The CSV scalar logs a run leaves (``logs/<exp>/scalars/**.csv``, one ``step,value`` row per
logged value, as :class:`torchrl.record.loggers.CSVLogger` writes them), kept consistent
across resumes.

A run that stops between checkpoints has logged rows past its last checkpoint. When it
resumes it redoes those steps and logs them again, so without care its curves hold two
overlapping stretches. :func:`trim_scalar_logs` drops the rows past the restored step
before a resumed run logs anything; :func:`read_scalar_log` reads a file with the last
write winning, so logs written before the trim existed read cleanly as well.

Examples:
    >>> import tempfile
    >>> from pathlib import Path
    >>> root = Path(tempfile.mkdtemp())
    >>> log = root / "exp" / "scalars" / "train" / "success_rate.csv"
    >>> log.parent.mkdir(parents=True)
    >>> _ = log.write_text("10,0.1\\n20,0.2\\n30,0.3\\n")
    >>> trim_scalar_logs(root, max_step=20)
    1
    >>> read_scalar_log(log)
    [(10.0, 0.1), (20.0, 0.2)]
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["read_scalar_log", "superseded_removed", "trim_scalar_logs"]


def _parse_rows(text: str) -> list[tuple[float, float, str]]:
    rows = []
    for line in text.splitlines():
        parts = line.strip().split(",")
        if len(parts) != 2:
            continue
        try:
            rows.append((float(parts[0]), float(parts[1]), line.strip()))
        except ValueError:  # a header or a line cut short by a crash
            continue
    return rows


def superseded_removed(rows: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """``rows`` in file order, without those a later restart logged again.

    A step lower than the one before it marks a resumed run; every earlier row at that
    step or later is replaced by what the resumed run logged.

    Examples:
        >>> superseded_removed([(10, 1.0), (20, 2.0), (30, 3.0), (15, 9.0), (25, 9.5)])
        [(10, 1.0), (15, 9.0), (25, 9.5)]
    """
    kept: list[tuple[float, float]] = []
    for step, value in rows:
        if kept and step < kept[-1][0]:
            kept = [r for r in kept if r[0] < step]
        kept.append((step, value))
    return kept


def read_scalar_log(path: str | os.PathLike) -> list[tuple[float, float]]:
    """``(step, value)`` rows of one CSV scalar log, superseded rows removed."""
    rows = _parse_rows(Path(path).read_text())
    return superseded_removed([(step, value) for step, value, _ in rows])


def trim_scalar_logs(log_root: str | os.PathLike, max_step: float) -> int:
    """Drop every row logged past ``max_step`` from the CSV logs under ``log_root``.

    Call it before a resumed run (restored at ``max_step`` env steps) logs anything; with
    ``max_step=0`` it empties the logs of a run that starts over in the same folder. Each
    file is rewritten atomically. Returns the number of rows dropped.
    """
    from easrl.checkpoint import atomic_write_text  # torch: readers (the report) skip it

    dropped = 0
    root = Path(log_root)
    if not root.is_dir():
        return 0
    for file in sorted(root.glob("*/scalars/**/*.csv")):
        text = file.read_text()
        keep = [line for step, _, line in _parse_rows(text) if step <= max_step]
        lines = sum(1 for line in text.splitlines() if line.strip())
        if len(keep) < lines:  # rows past max_step, and lines cut short by a crash
            dropped += lines - len(keep)
            atomic_write_text(file, "".join(f"{line}\n" for line in keep))
    return dropped
