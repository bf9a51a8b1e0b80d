"""The decoder-ceiling record: its file, how a measurement is added, and its Markdown.

``paper/scripts/decoder_ceiling.py out=<results>/<experiment>/decoder_ceiling.json`` adds the
rows it measured (:func:`paper.probes.ceiling.decoder_ceiling`) to a small committed JSON file,
one entry per decoder, and ``paper/scripts/report.py render`` shows the entries under their
experiment (:func:`ceiling_section`). Light to import: no torch, no MuJoCo.

Examples:
    >>> import json, tempfile
    >>> path = Path(tempfile.mkdtemp()) / CEILING_FILE
    >>> row = dict(env="FetchReach-v4", chunk="5", through="raw", success=1.0)
    >>> _ = add_ceiling_entry(path, "d.pt", [4, 2, 1], 150, {}, [row], "cmd a", 1.0)
    >>> _ = add_ceiling_entry(path, "d.pt", [4, 2, 1], 150, {}, [row], "cmd b", 2.0)
    >>> entry = load_ceiling_entries(path)[0]
    >>> len(entry["rows"]), entry["commands"], entry["wall_time_s"]
    (1, ['cmd a', 'cmd b'], 3.0)
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from paper.runs import hardware_info, sort_key
from paper.tables import markdown_table

__all__ = [
    "CEILING_FILE",
    "CEILING_INTRO",
    "add_ceiling_entry",
    "load_ceiling_entries",
    "format_ceiling",
    "ceiling_section",
]

CEILING_FILE = "decoder_ceiling.json"
"""Per experiment folder: the decoder-ceiling diagnostic's entries (one per decoder)."""

CEILING_INTRO = (
    "**Decoder ceiling** (no RL): the scripted expert plans each macro action in a copy "
    "of the simulator; the plan is executed as is (*raw*), through its encoded latent "
    "(*encoded*), or through the latent in the policy's box that best reproduces it "
    "(*fitted*, found by gradient descent: the best any latent policy could do with these "
    "plans). Plans end at the expert's phase change (*phase*) or after a fixed number of "
    "steps; the decoder picks the executed length. Success is the eval rule, over the same "
    "reset seeds in every row; 95% Wilson intervals."
)
"""The paragraph over the ceiling tables, where the results folder keeps none of its own."""


def add_ceiling_entry(
    path: str | os.PathLike,
    decoder: str,
    units: Any,
    epochs: Any,
    action_range: Mapping[str, Any],
    rows: Sequence[Mapping[str, Any]],
    command: str,
    seconds: float,
) -> Path:
    """Add one decoder's :func:`paper.probes.ceiling.decoder_ceiling` rows to a
    :data:`CEILING_FILE` (atomically). Rows measured again (same task, plan end and
    execution) replace the old ones in place, the others stay; every command is kept; a
    decoder keeps its place in the file."""
    path = Path(path)
    entries = load_ceiling_entries(path)
    names = [e.get("decoder") for e in entries]
    old = entries[names.index(decoder)] if decoder in names else {}

    def key(r: Mapping[str, Any]) -> tuple[str, str, str]:
        return r["env"], r["chunk"], r["through"]

    fresh = {key(r): dict(r) for r in rows}
    merged = [fresh.pop(key(r), r) for r in old.get("rows", [])] + list(fresh.values())
    entry = {
        "decoder": decoder,
        "units": units,
        "epochs": epochs,
        "commands": [c for c in old.get("commands", []) if c != command] + [command],
        "hardware": hardware_info(),
        "wall_time_s": round(old.get("wall_time_s", 0.0) + seconds, 1),
        "action_range": dict(action_range),
        "rows": merged,
    }
    if old:
        entries[names.index(decoder)] = entry
    else:
        entries.append(entry)
    from easrl.checkpoint import atomic_write_text

    return atomic_write_text(path, json.dumps(entries, indent=2) + "\n")


def load_ceiling_entries(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The entries of a :data:`CEILING_FILE` (``[]`` if there is none)."""
    path = Path(path)
    return json.loads(path.read_text()) if path.is_file() else []


def _ceiling_summary(
    entries: Sequence[Mapping[str, Any]], task: str = "FetchPickAndPlace-v4"
) -> str:
    """One row per decoder: its x-channel range and its success on ``task`` per
    (plan end, execution) measured through the decoder."""
    cols: list[tuple[str, str]] = []
    for e in entries:
        for r in e["rows"]:
            col = (r["chunk"], r["through"])
            if r["env"] == task and r["through"] != "raw" and col not in cols:
                cols.append(col)
    cols.sort(key=lambda c: (c[1] != "encoded", c[0] != "phase", sort_key(c[0])))
    rows = []
    for e in entries:
        found = {(r["chunk"], r["through"]): r for r in e["rows"] if r["env"] == task}
        lo, hi = e["action_range"]["low"][0], e["action_range"]["high"][0]
        rows.append(
            [
                f"{e['units']} x {e.get('epochs') or '?'}",
                f"{lo:+.2f}..{hi:+.2f}",
                *[f"{found[c]['success']:.2f}" if c in found else "-" for c in cols],
            ]
        )
    short = task.removesuffix("-v4")
    return markdown_table(
        [
            "decoder (units x epochs)",
            "x channel range",
            *[f"{short}: {c[1]}, plans end at {c[0]}" for c in cols],
        ],
        rows,
    )


def format_ceiling(rows: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of :func:`paper.probes.ceiling.decoder_ceiling` rows.

    Examples:
        >>> print(format_ceiling([dict(env="FetchReach-v4", chunk="5", through="raw",
        ...                            success=1.0, ci_low=0.84, ci_high=1.0, macro_length=5)]))
        | task | plan ends | executed as | success (95% CI) | mean chunk length | action MSE |
        |---|---|---|---|---|---|
        | FetchReach | 5 | raw | 1.00 (0.84-1.00) | 5.0 | - |
    """
    return markdown_table(
        ["task", "plan ends", "executed as", "success (95% CI)", "mean chunk length", "action MSE"],
        [
            [
                r["env"].removesuffix("-v4"),
                r["chunk"],
                r["through"],
                f"{r['success']:.2f} ({r['ci_low']:.2f}-{r['ci_high']:.2f})",
                f"{r['macro_length']:.1f}",
                f"{r['mse']:.4f}" if "mse" in r else "-",
            ]
            for r in rows
        ],
    )


def ceiling_section(entries: Sequence[Mapping[str, Any]], intro: str = CEILING_INTRO) -> str:
    """The decoder-ceiling record as Markdown: ``intro``, a summary row per decoder, then each
    decoder's commandable range, the commands that measured it and its rows."""
    lines = [intro, ""]
    lines += [_ceiling_summary(entries), ""]
    for e in entries:
        r = e["action_range"]
        chans = ", ".join(f"[{lo:+.2f}, {hi:+.2f}]" for lo, hi in zip(r["low"], r["high"]))
        short = (
            f", mean {r['length_mean']:.1f}, {r['length_short']:.0%} of latents decode to 1-2 steps"
            if "length_mean" in r
            else ""
        )
        lines += [
            f"Decoder `{e['decoder']}` (latent units {e['units']}, "
            f"{e.get('epochs') or '?'} epochs); commandable actions per channel (1st-99th "
            f"percentile over uniform latents, env bounds [-1, 1]): {chans}; lengths "
            f"{r['length_low']:.0f}-{r['length_high']:.0f}{short}. Produced by "
            + " and ".join(f"`{c}`" for c in e["commands"])
            + f" ({e.get('wall_time_s', 0) / 60:.0f} min, {e.get('hardware', '?')}):",
            "",
            format_ceiling(e["rows"]),
            "",
        ]
    return "\n".join(lines).rstrip()
