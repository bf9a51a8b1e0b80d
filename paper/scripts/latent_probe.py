"""Which latent units set the macro length, and where a trained policy puts them.

Loads a run's checkpoint (SAC on a learned decoder, e.g. EASRL-SAC on Fetch), runs its
policy deterministically on the observations of the last ``states`` transitions written to
its replay buffer, and prints, for the ``units`` units that move the decoded length most
(paper.probes.latent): the mean decoded length with that unit at the box's low end, 0 and
high end (the other units from the prior N(0, 1)), the policy's mean value of the unit,
and how often the policy puts it near the box's boundary. It ends with the decoded length
of the policy's own latents against latents drawn from the prior.

    python paper/scripts/latent_probe.py runs/FetchPickAndPlace/sac-latent/<date> [states=1024]
    python paper/scripts/latent_probe.py RUN out=paper/results/paper_fetch/macro_length_probes.json
    python paper/scripts/latent_probe.py --help
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`
os.environ.setdefault("MUJOCO_GL", "egl")

import json  # noqa: E402

from omegaconf import DictConfig  # noqa: E402

from paper.cli import UsageError, run_script, task_overrides  # noqa: E402


def _print_table(run: str, steps: int, low: float, high: float, result: dict) -> None:
    print(
        f"{run}: deterministic policy on the latest {result['states']} replayed states "
        f"({steps} env steps), latent box [{low:g}, {high:g}]"
    )
    header = " / ".join(f"{float(v):+g}" for v in result["units"][0]["length_at"])
    print(f"  unit  length at {header}   policy mean   policy near the edge")
    for row in result["units"]:
        at = "  ".join(f"{m:5.1f}" for m in row["length_at"].values())
        print(
            f"  {row['unit']:4d}  {at}       {row['policy_mean']:+6.2f}"
            f"   {row['policy_at_edge']:.2f}"
        )
    print(
        f"  all units: policy near the edge {result['policy_at_edge_all_units']:.2f}"
        f" (prior: {result['prior_at_edge_all_units']:.2f})"
    )
    print(
        f"  decoded length: policy {result['policy_length_mean']:.1f} steps "
        f"({result['policy_length_le2']:.0%} <= 2), prior {result['prior_length_mean']:.1f} "
        f"({result['prior_length_le2']:.0%} <= 2)"
    )


def task(cfg: DictConfig) -> None:
    """Probe ``cfg.run`` (see paper/conf/latent_probe.yaml)."""
    import torch

    from easrl.errors import CheckpointError
    from paper.probes.latent import latent_usage
    from paper.probes.probed_run import load_probed_run
    from paper.probes.records import record_probe

    if not cfg.run:
        raise UsageError("name the run: python paper/scripts/latent_probe.py <run folder>")
    torch.set_num_threads(1)
    try:
        trainer, states = load_probed_run(cfg.run, int(cfg.states))
    except (CheckpointError, ValueError) as err:
        raise UsageError(str(err)) from None
    if trainer.decoder is None:
        raise UsageError(f"{cfg.run}: a primitive-action run has no latent to probe")
    space = trainer.env.action_spec_unbatched.space
    low, high = float(space.low.min()), float(space.high.max())
    values = [float(v) for v in cfg["values"]] if cfg["values"] else None  # not cfg.values()
    try:
        result = latent_usage(
            trainer.agent.actor,
            trainer.decoder,
            states,
            low,
            high,
            values,
            int(cfg.units),
            int(cfg.samples),
        )
    except ValueError as err:
        raise UsageError(str(err)) from None
    steps = trainer.state.env_steps
    if cfg.out:
        record_probe(cfg.out, "latent", trainer.cfg, steps, result, task_overrides())
        print(f"recorded in {cfg.out}", file=sys.stderr)
    if cfg.json:
        print(json.dumps({"run": str(cfg.run), "env_steps": steps, **result}))
        return
    _print_table(str(cfg.run), steps, low, high, result)


def main(argv: list[str] | None = None) -> int:
    return run_script(task, "latent_probe", ("run",), argv)


if __name__ == "__main__":
    sys.exit(main())
