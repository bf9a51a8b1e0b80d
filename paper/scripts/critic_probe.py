"""How a trained EASRL-SAC macro critic scores macro length (paper.probes.critic).

Loads a run's checkpoint, takes the observations of the last ``states`` transitions written
to its replay buffer, and prints the critics' Q for a macro action of each length with the
same summed actions (zeros). A profile that falls with length, or sits above the task's
return bound (0 for sparse Fetch), is what drives the policy to short macros.

    python paper/scripts/critic_probe.py runs/FetchPickAndPlace/sac-latent/<date> [states=256]
    python paper/scripts/critic_probe.py RUN out=paper/results/paper_fetch/macro_length_probes.json
    python paper/scripts/critic_probe.py --help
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


def task(cfg: DictConfig) -> None:
    """Probe ``cfg.run`` (see paper/conf/critic_probe.yaml)."""
    import torch

    from easrl.errors import CheckpointError
    from paper.probes.critic import critic_length_profile
    from paper.probes.probed_run import load_probed_run
    from paper.probes.records import record_probe

    if not cfg.run:
        raise UsageError("name the run: python paper/scripts/critic_probe.py <run folder>")
    torch.set_num_threads(1)
    try:
        trainer, stored = load_probed_run(cfg.run, int(cfg.states))
        profile = critic_length_profile(
            trainer.agent.loss,
            stored,
            action_dim=int(trainer.env.base_env.action_spec.shape[-1]),
            max_length=int(trainer.decoder.max_length),
            lengths=[int(k) for k in cfg.lengths],
        )
    except (CheckpointError, ValueError) as err:
        raise UsageError(str(err)) from None
    states = int(stored.shape[0])
    steps = trainer.state.env_steps
    if cfg.out:
        result = {"states": states, "q_by_length": {str(k): q for k, q in profile.items()}}
        record_probe(cfg.out, "critic", trainer.cfg, steps, result, task_overrides())
        print(f"recorded in {cfg.out}", file=sys.stderr)
    if cfg.json:
        print(json.dumps({"run": str(cfg.run), "states": states, "q_by_length": profile}))
        return
    print(f"{cfg.run}: critics' min Q for a macro with zero summed actions")
    print(f"(mean over the last {states} replayed states, {steps} env steps)")
    for k, q in profile.items():
        print(f"  length {k:3d}: Q {q:8.3f}")


def main(argv: list[str] | None = None) -> int:
    return run_script(task, "critic_probe", ("run",), argv)


if __name__ == "__main__":
    sys.exit(main())
