"""How a trained Fetch object-task policy fails (paper.probes.failures).

Loads a run's checkpoint, runs ``episodes`` deterministic evaluation episodes (the same
seed and rule as ``scripts/evaluate.py``; ``policy=prior_mean`` plays the skill prior's mean
instead of the trained actor) and sorts each into success, left the goal,
untouched, lifted elsewhere or pushed not lifted; prints the shares, the success rate for
goals in the air and on the table, and each outcome's macro length and final distance.

    python paper/scripts/failure_probe.py multirun/fetch_pick_and_place/<arm>/<run> [episodes=100]
    python paper/scripts/failure_probe.py RUN \
        out=paper/results/fetch_pick_and_place/macro_length_probes.json
    python paper/scripts/failure_probe.py --help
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

OBJECT_TASKS = ("FetchPush", "FetchPickAndPlace")
"""The Fetch tasks whose ``achieved_goal`` is the object's position."""


def _print_table(run: str, steps: int, result: dict) -> None:
    from paper.probes.failures import OUTCOMES

    print(
        f"{run}: {result['episodes']} deterministic episodes after {steps:,} env steps "
        f"({result['goals_in_air']} goals in the air)"
    )
    print("  outcome              share   macro length   final distance (m)")
    for name in OUTCOMES:
        per = result["per_outcome"][name]
        length, final = (
            (f"{per['macro_length']:12.1f}", f"{per['final_distance']:.3f}")
            if per["episodes"]
            else (f"{'-':>12}", "-")
        )
        print(f"  {name:<19}  {result['shares'][name]:6.3f}   {length}   {final}")
    print(
        f"  success with the goal in the air {result['success_goal_in_air']:.3f}, "
        f"on the table {result['success_goal_on_table']:.3f}"
    )


def task(cfg: DictConfig) -> None:
    """Probe ``cfg.run`` (see paper/conf/failure_probe.yaml)."""
    import torch

    from easrl.errors import CheckpointError
    from easrl.train.checkpointing import restore_run
    from easrl.train.evaluation import rollout_episodes
    from paper.probes.failures import episode_outcome, summarise
    from paper.probes.records import add_probe_entry, probe_command, probe_run_identity

    if not cfg.run:
        raise UsageError("name the run: python paper/scripts/failure_probe.py <run folder>")
    if int(cfg.episodes) < 1:
        raise UsageError(f"episodes={cfg.episodes} sorts nothing; pass episodes=N, N >= 1")
    if cfg.policy not in ("actor", "prior_mean"):
        raise UsageError(f"policy={cfg.policy} is not one of actor, prior_mean")
    torch.set_num_threads(1)
    try:
        run = restore_run(cfg.run)
    except (CheckpointError, ValueError) as err:
        raise UsageError(str(err)) from None
    if run.cfg.env.name not in OBJECT_TASKS:
        raise UsageError(
            f"{cfg.run} trained on {run.cfg.env.name}; the probe reads the object's path, "
            f"so it needs one of {', '.join(OBJECT_TASKS)}"
        )
    policy = run.agent.actor
    if cfg.policy == "prior_mean":
        from paper.probes.failures import prior_mean_policy

        if getattr(run.agent, "prior", None) is None:
            raise UsageError(
                f"{cfg.run} trained without a skill prior (algo.prior.kind=none); "
                "policy=prior_mean needs a run with algo.prior.kind=learned or standard"
            )
        box = run.eval_env.action_spec_unbatched.space
        policy = prior_mean_policy(run.agent.prior, box.low, box.high)
    episodes = rollout_episodes(
        run.eval_env,
        policy,
        int(cfg.episodes),
        int(cfg.seed),
        int(run.cfg.env.max_episode_steps) + 1,
        progress=bool(cfg.progress),
    )
    result = {
        **summarise([episode_outcome(ep) for ep in episodes]),
        "seed": int(cfg.seed),
        "policy": str(cfg.policy),
    }
    steps = int(run.progress.env_steps)
    if cfg.out:
        identity = probe_run_identity(run.cfg, steps)
        if cfg.policy == "prior_mean":  # its own row beside the trained actor's
            identity["setting"] += "; policy: the skill prior's mean"
        command = probe_command("failure", task_overrides())
        add_probe_entry(cfg.out, "failure", identity, result, command)
        print(f"recorded in {cfg.out}", file=sys.stderr)
    if cfg.json:
        print(json.dumps({"run": str(cfg.run), "env_steps": steps, **result}))
        return
    _print_table(str(cfg.run), steps, result)


def main(argv: list[str] | None = None) -> int:
    return run_script(task, "failure_probe", ("run",), argv)


if __name__ == "__main__":
    sys.exit(main())
