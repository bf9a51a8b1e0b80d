"""How often an untrained policy reaches each search-ladder level's goal (its first
episode, per world): uniform random primitive actions against latents drawn as the initial
latent policy draws them, through the level's decoder (built and cached if missing).

    python paper/scripts/random_reach.py [worlds=1000] [spaces=[primitive,latent,raw_chunk]]
    python paper/scripts/random_reach.py --help
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`

from omegaconf import DictConfig  # noqa: E402

from paper.cli import run_script  # noqa: E402


def task(cfg: DictConfig) -> None:
    """Print the table (see paper/conf/random_reach.yaml)."""
    import torch

    from paper.experiments.search_ladder import level_settings
    from paper.probes.random_reach import ladder_random_reach

    torch.set_num_threads(1)
    settings = level_settings()
    spaces = tuple(str(s) for s in cfg.spaces)
    table = ladder_random_reach(sorted(settings), spaces, worlds=int(cfg.worlds))
    print("| level | setting | " + " | ".join(f"random {s}" for s in spaces) + " |")
    print("|---|---|" + "---|" * len(spaces))
    for level, row in table.items():
        cells = " | ".join(f"{row[s]:.3f}" for s in spaces)
        print(f"| {level} | {settings[level]} | {cells} |")


if __name__ == "__main__":
    run_script(task, "random_reach")
