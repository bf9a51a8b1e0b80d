"""easrl benchmarks: each compares against a baseline in the same run and prints ratios.

Usage:
    python scripts/benchmark.py env [--quick]        # ContinuousWorld N=1/64/1024, FetchReach
    python scripts/benchmark.py transform [--quick]  # transform vs raw gym, GymEnv, MultiAction
    python scripts/benchmark.py sac                  # SAC update cost per critic input
    python scripts/benchmark.py all [--quick]

Each sub-benchmark is also a script of its own (benchmarks/env.py,
benchmarks/transform.py, benchmarks/sac.py) with its own ``--help``.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

SUITES = {
    "env": "env.py",
    "transform": "transform.py",
    "sac": "sac.py",
}


def _run(script: str, argv: list[str]) -> None:
    path = Path(__file__).resolve().parents[1] / "benchmarks" / script
    old = sys.argv
    sys.argv = [str(path), *argv]
    try:
        runpy.run_path(str(path), run_name="__main__")
    finally:
        sys.argv = old


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in (*SUITES, "all"):
        print(__doc__)
        if argv and argv[0] not in ("-h", "--help"):
            sys.exit(f"unknown benchmark {argv[0]!r}; choose one of: {', '.join(SUITES)}, all")
        return
    names = list(SUITES) if argv[0] == "all" else [argv[0]]
    for name in names:
        print(f"\n=== benchmark: {name} ===", flush=True)
        _run(SUITES[name], argv[1:])


if __name__ == "__main__":
    main()
