"""How a trained EASRL-SAC macro critic scores macro length (paper.probes.critic).

Loads a run's checkpoint, takes the observations of the last --states transitions
written to its replay buffer, and prints the critics' Q for a macro action of each length
with the same summed actions (zeros by default). A profile that falls with length, or sits above the
task's return bound (0 for sparse Fetch), is what drives the policy to short macros.

python paper/scripts/critic_probe.py runs/FetchPickAndPlace/sac-latent/<date> [--states 256]
"""

from __future__ import annotations

import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

from paper.probes.critic import critic_length_profile  # noqa: E402
from paper.probes.records import add_out_argument, load_probed_run, record_from_cli  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Needs a run with algo.critic_input=macro (the Fetch preset's critic).",
    )
    parser.add_argument("run", help="a run folder or its checkpoint.pt")
    parser.add_argument("--states", type=int, default=256, help="latest replayed states to use")
    parser.add_argument(
        "--lengths", type=int, nargs="+", default=[1, 2, 4, 8, 15, 25], help="macro lengths k"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_out_argument(parser)
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer, stored = load_probed_run(args.run, args.states)
    profile = critic_length_profile(
        trainer.agent.loss,
        stored,
        action_dim=int(trainer.env.base_env.action_spec.shape[-1]),
        max_length=int(trainer.decoder.max_length),
        lengths=args.lengths,
    )
    states = int(stored.shape[0])
    record_from_cli(
        args,
        "critic",
        trainer,
        {"states": states, "q_by_length": {str(k): q for k, q in profile.items()}},
    )
    if args.json:
        print(json.dumps({"run": args.run, "states": states, "q_by_length": profile}))
        return
    print(f"{args.run}: critics' min Q for a macro with zero summed actions")
    steps = trainer.state["env_steps"]
    print(f"(mean over the last {states} replayed states, {steps} env steps)")
    for k, q in profile.items():
        print(f"  length {k:3d}: Q {q:8.3f}")


if __name__ == "__main__":
    main()
