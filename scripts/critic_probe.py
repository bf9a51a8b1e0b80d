"""How a trained EASRL-SAC macro critic scores macro length (easrl.critic_probe).

Loads a run's checkpoint, takes the observations of the last --states transitions
written to its replay buffer, and prints the critics' Q for a macro action of each length
with the same summed actions (zeros by default). A profile that falls with length, or sits above the
task's return bound (0 for sparse Fetch), is what drives the policy to short macros.

python scripts/critic_probe.py runs/FetchPickAndPlace/sac-latent/<date> [--states 256]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

from easrl.agents.sac import latest_transitions  # noqa: E402
from easrl.critic_probe import critic_length_profile  # noqa: E402
from easrl.probe_records import record_probe  # noqa: E402
from easrl.training import Trainer  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Needs a run with algo.critic_input=macro (the Fetch preset's critic).",
    )
    parser.add_argument("run", help="a run folder or its checkpoint.pt")
    parser.add_argument("--states", type=int, default=256, help="replayed states to average")
    parser.add_argument(
        "--lengths", type=int, nargs="+", default=[1, 2, 4, 8, 15, 25], help="macro lengths k"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument(
        "--out",
        help="also add the result to this probe record (results/paper_fetch/"
        "macro_length_probes.json, rendered by scripts/report.py)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer = Trainer.from_checkpoint(args.run)
    buffer = trainer.agent.buffer
    if len(buffer) == 0:
        raise SystemExit(f"{args.run}: the checkpoint's replay buffer is empty")
    stored = latest_transitions(buffer, args.states)
    profile = critic_length_profile(
        trainer.agent.loss,
        stored,
        action_dim=int(trainer.env.base_env.action_spec.shape[-1]),
        max_length=int(trainer.decoder.max_length),
        lengths=args.lengths,
    )
    result = {
        "states": int(stored.shape[0]),
        "q_by_length": {str(k): q for k, q in profile.items()},
    }
    if args.out:
        record_probe(
            args.out,
            "critic",
            trainer.cfg,
            trainer.state["env_steps"],
            result,
            [a for a in sys.argv[1:] if a != args.run],
        )
        print(f"recorded in {args.out}", file=sys.stderr)
    if args.json:
        print(json.dumps({"run": args.run, "states": stored.shape[0], "q_by_length": profile}))
        return
    print(f"{args.run}: critics' min Q for a macro with zero summed actions")
    steps = trainer.state["env_steps"]
    print(f"(mean over the last {stored.shape[0]} replayed states, {steps} env steps)")
    for k, q in profile.items():
        print(f"  length {k:3d}: Q {q:8.3f}")


if __name__ == "__main__":
    main()
