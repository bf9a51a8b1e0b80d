"""Collect finished training runs into small result files, and render docs/results.md.

    python paper/scripts/report.py collect paper_smdp multirun/paper_smdp/<date> [--note TEXT]
    python paper/scripts/report.py collect paper_search multirun/paper_smdp/<date> \\
        multirun/paper_search/<date> --where action_space.smdp=True
    python paper/scripts/report.py collect paper_fetch multirun/paper_fetch/<date> --append
    python paper/scripts/report.py render             # results/ -> docs/results.md (+ PNGs)

See paper/report.py for the file formats and the statistics (mean ± 95% t CI over seeds).
"""

from __future__ import annotations

import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`

import argparse
import sys

from paper.report import EXPERIMENTS, collect, render


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect", help="run folders -> results/<experiment>/")
    c.add_argument("experiment", choices=sorted(EXPERIMENTS))
    c.add_argument("runs", nargs="+", help="sweep folders (or run folders)")
    c.add_argument("--out", default="paper/results")
    c.add_argument(
        "--command",
        action="append",
        default=None,
        help="the command that made the runs (default: from multirun.yaml)",
    )
    c.add_argument("--note", default="", help="shown with the table (budget caveats, ...)")
    c.add_argument("--hardware", default=None, help="default: this machine")
    c.add_argument(
        "--where",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keep runs whose config KEY (dotted) equals VALUE (A|B: either)",
    )
    c.add_argument(
        "--append",
        action="store_true",
        help="add these runs to the experiment's collected ones (whose run "
        "folders may be gone) instead of replacing them",
    )
    r = sub.add_parser("render", help="results/ -> docs/results.md")
    r.add_argument("--results", default="paper/results")
    r.add_argument("--docs", default="docs")
    args = parser.parse_args(argv)
    if args.cmd == "collect":
        where = {}
        for item in args.where:
            if "=" not in item:
                parser.error(f"--where {item!r}: use KEY=VALUE, e.g. action_space.smdp=True")
            key, value = item.split("=", 1)
            where[key] = value
        out = collect(
            args.experiment,
            args.runs,
            args.out,
            command=args.command,
            note=args.note,
            hardware=args.hardware,
            where=where,
            append=args.append,
        )
        print(f"wrote {out}/runs.csv, curves.csv, meta.json")
    else:
        path = render(args.results, args.docs)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
