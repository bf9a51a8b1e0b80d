"""Train a policy in a learned latent action space (EASRL) or a baseline.

python scripts/train.py env=FetchReach
python scripts/train.py -m env=ContinuousWorld-DownOnly algo=ppo,sac seed=0,1,2
python scripts/train.py --help
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from hydra.types import RunMode  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from easrl.config import register_configs  # noqa: E402
from easrl.train.run import format_summary, run_from_config  # noqa: E402

register_configs()


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    summary = run_from_config(cfg, hc.runtime.output_dir, catch_errors=multirun)
    if summary["status"] != "ok":  # multirun: recorded in metrics.json, the sweep goes on
        print(
            f"[easrl] run failed: {summary['error']} (see {summary['run_dir']}/metrics.json)",
            file=sys.stderr,
        )
        return None
    print(format_summary(summary))
    return float(summary["success_rate"])


if __name__ == "__main__":
    main()
