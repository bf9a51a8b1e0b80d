"""Which latent units set the macro length, and where a trained policy puts them.

Loads a run's checkpoint (SAC on a learned decoder, e.g. EASRL-SAC on Fetch), runs its
policy deterministically on the observations of the last --states transitions written to
its replay buffer, and prints, for the --units units that move the decoded length most
(paper.probes.latent): the mean decoded length with that unit at the box's low end, 0 and
high end (the other units from the prior N(0, 1)), the policy's mean value of the unit,
and how often the policy puts it near the box's boundary. It ends with the decoded length
of the policy's own latents against latents drawn from the prior.

python paper/scripts/latent_probe.py runs/FetchPickAndPlace/sac-latent/<date> [--states 1024]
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

from paper.probes.latent import latent_usage  # noqa: E402
from paper.probes.records import add_out_argument, load_probed_run, record_from_cli  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Needs a SAC run on a learned decoder (action_space=latent, vae or fixed_vae).",
    )
    parser.add_argument("run", help="a run folder or its checkpoint.pt")
    parser.add_argument("--states", type=int, default=1024, help="latest replayed states to use")
    parser.add_argument("--units", type=int, default=6, help="length units to list (most first)")
    parser.add_argument("--samples", type=int, default=1000, help="prior draws per unit value")
    parser.add_argument(
        "--values", type=float, nargs="+", help="unit values to score (default: low, 0, high)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_out_argument(parser)
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer, states = load_probed_run(args.run, args.states)
    if trainer.decoder is None:
        raise SystemExit(f"{args.run}: a primitive-action run has no latent to probe")
    space = trainer.env.action_spec_unbatched.space
    low, high = float(space.low.min()), float(space.high.max())
    result = latent_usage(
        trainer.agent.actor,
        trainer.decoder,
        states,
        low,
        high,
        args.values,
        args.units,
        args.samples,
    )
    record_from_cli(args, "latent", trainer, result)
    steps = trainer.state["env_steps"]
    if args.json:
        print(json.dumps({"run": args.run, "env_steps": steps, **result}))
        return
    print(
        f"{args.run}: deterministic policy on the latest {result['states']} replayed states "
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


if __name__ == "__main__":
    main()
