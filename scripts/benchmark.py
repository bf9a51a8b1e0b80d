"""easrl benchmarks: each compares against a baseline in the same run and prints ratios.

python scripts/benchmark.py env [quick=true]
python scripts/benchmark.py transform | sac | segmentation | training | profile | all
python scripts/benchmark.py --help
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repo root: `import benchmarks`

import hydra  # noqa: E402
import torch  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

SUITES = ("env", "transform", "sac", "segmentation", "training", "profile")
SLOW_SUITES = ("segmentation", "training", "profile")  # left out of suite=all


def _suite_word_as_override(argv: list[str]) -> list[str]:
    """``benchmark.py env quick=true`` -> ``benchmark.py suite=env quick=true``."""
    if len(argv) > 1 and not argv[1].startswith("-") and "=" not in argv[1]:
        return [argv[0], f"suite={argv[1]}", *argv[2:]]
    return argv


@hydra.main(version_base="1.3", config_path="../conf", config_name="benchmark")
def main(cfg: DictConfig) -> None:
    import importlib

    if cfg.suite not in (*SUITES, "all"):
        sys.exit(
            f"[easrl] unknown benchmark {cfg.suite!r}; choose one of: {', '.join(SUITES)}, all"
        )
    torch.set_num_threads(int(cfg.threads))
    names = [s for s in SUITES if s not in SLOW_SUITES] if cfg.suite == "all" else [cfg.suite]
    for name in names:
        print(f"\n=== benchmark: {name} ===", flush=True)
        module = importlib.import_module(f"benchmarks.{name}")
        module.main(cfg[name], quick=bool(cfg.quick))


if __name__ == "__main__":
    sys.argv = _suite_word_as_override(sys.argv)
    main()
