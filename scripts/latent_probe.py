"""Which latent units set the macro length, and where a trained policy puts them.

Loads a run's checkpoint (SAC on a learned decoder, e.g. EASRL-SAC on Fetch), runs its
policy deterministically on the observations of the last --states transitions written to
its replay buffer, and prints, for the --units units that move the decoded length most
(easrl.latent_probe): the mean decoded length with that unit at the box's low end, 0 and
high end (the other units from the prior N(0, 1)), the policy's mean value of the unit,
and how often the policy puts it near the box's boundary. It ends with the decoded length
of the policy's own latents against latents drawn from the prior.

python scripts/latent_probe.py runs/FetchPickAndPlace/sac-latent/<date> [--states 1024]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402
from torchrl.envs.utils import ExplorationType, set_exploration_type  # noqa: E402

from easrl.agents.sac import latest_transitions  # noqa: E402
from easrl.latent_probe import decoded_lengths, edge_fraction, length_by_unit  # noqa: E402
from easrl.probe_records import record_probe  # noqa: E402
from easrl.training import Trainer  # noqa: E402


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
    parser.add_argument(
        "--out",
        help="also add the result to this probe record (results/paper_fetch/"
        "macro_length_probes.json, rendered by scripts/report.py)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer = Trainer.from_checkpoint(args.run)
    decoder = trainer.decoder
    if trainer.cfg.algo.name != "sac" or decoder is None or not hasattr(decoder, "latent_dim"):
        raise SystemExit(
            f"{args.run}: latent_probe needs a SAC run with a decoder; this one is "
            f"algo={trainer.cfg.algo.name} action_space={trainer.cfg.action_space.name}"
        )
    if len(trainer.agent.buffer) == 0:
        raise SystemExit(f"{args.run}: the checkpoint's replay buffer is empty")
    states = latest_transitions(trainer.agent.buffer, args.states)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        latents = trainer.agent.actor(states.clone())["action"]
    space = trainer.env.action_spec_unbatched.space
    low, high = float(space.low.min()), float(space.high.max())
    values = args.values or (low, 0.0, high)
    profile = length_by_unit(decoder, values, samples=args.samples)
    spread = {u: max(v.values()) - min(v.values()) for u, v in profile.items()}
    ranked = sorted(spread, key=spread.get, reverse=True)[: args.units]
    at_edge = edge_fraction(latents, low, high)
    policy_length = decoded_lengths(decoder, latents)
    prior = torch.randn(
        args.samples, decoder.latent_dim, generator=torch.Generator().manual_seed(0)
    )
    prior_length = decoded_lengths(decoder, prior.clamp(low, high))
    result = {
        "run": args.run,
        "env_steps": trainer.state["env_steps"],
        "states": int(latents.shape[0]),
        "box": [low, high],
        "units": [
            {
                "unit": u,
                "length_at": {str(v): round(m, 3) for v, m in profile[u].items()},
                "policy_mean": round(float(latents[:, u].mean()), 3),
                "policy_at_edge": round(float(at_edge[u]), 3),
            }
            for u in ranked
        ],
        "policy_at_edge_all_units": round(float(at_edge.mean()), 3),
        "policy_length_mean": round(float(policy_length.mean()), 3),
        "policy_length_le2": round(float((policy_length <= 2).float().mean()), 3),
        "prior_at_edge_all_units": round(float(edge_fraction(prior, low, high).mean()), 3),
        "prior_length_mean": round(float(prior_length.mean()), 3),
        "prior_length_le2": round(float((prior_length <= 2).float().mean()), 3),
    }
    if args.out:
        recorded = {k: v for k, v in result.items() if k != "run"}
        record_probe(
            args.out,
            "latent",
            trainer.cfg,
            trainer.state["env_steps"],
            recorded,
            [a for a in sys.argv[1:] if a != args.run],
        )
        print(f"recorded in {args.out}", file=sys.stderr)
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"{args.run}: deterministic policy on the latest {result['states']} replayed states "
        f"({result['env_steps']} env steps), latent box [{low:g}, {high:g}]"
    )
    header = " / ".join(f"{v:+g}" for v in values)
    print(f"  unit  length at {header}   policy mean   policy near the edge")
    for row in result["units"]:
        at = "  ".join(f"{m:5.1f}" for m in row["length_at"].values())
        print(
            f"  {row['unit']:4d}  {at}          {row['policy_mean']:+6.2f}"
            f"        {row['policy_at_edge']:.2f}"
        )
    print(
        f"  all units: policy near the edge {result['policy_at_edge_all_units']:.2f} "
        f" (prior: {result['prior_at_edge_all_units']:.2f})"
    )
    print(
        f"  decoded length: policy {result['policy_length_mean']:.1f} steps "
        f"({result['policy_length_le2']:.0%} <= 2), prior {result['prior_length_mean']:.1f} "
        f"({result['prior_length_le2']:.0%} <= 2)"
    )


if __name__ == "__main__":
    main()
