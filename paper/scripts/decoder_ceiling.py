"""Decoder ceiling: the scripted Fetch expert acting through a decoder's macro actions.

    python paper/scripts/decoder_ceiling.py artifacts/decoders/favae-FetchPickAndPlace-<key>.pt
    python paper/scripts/decoder_ceiling.py DECODER.pt --env FetchPickAndPlace --chunks phase 5 \\
        --through raw encoded fitted --episodes 20 --out results/paper_fetch/decoder_ceiling.json

At each decision point the expert plans its next macro action in a copy of the simulator
state; the plan is executed as is (``raw``), through its encoded latent (``encoded``), or
through the latent that best reproduces it (``fitted``: the decoder's expressive ceiling for
any latent policy). Prints a Markdown table and the decoder's commandable action range;
``--out`` stores them for ``paper/scripts/report.py render``: one entry per decoder file, whose
rows measured again are replaced and the others kept. See easrl/ceiling.py.
"""

from __future__ import annotations

import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`

import argparse
import shlex
import sys
import time
from pathlib import Path

import torch

from easrl.decoders.base import load_decoder
from paper.probes.ceiling import THROUGH, decoded_action_range, decoder_ceiling
from paper.report import add_ceiling_entry, format_ceiling


def _chunk(text: str) -> int | str:
    if text == "phase":
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: use 'phase' or a positive integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a chunk length must be >= 1")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("decoder", help="a decoder checkpoint with an encoder (FAVAE, VAE)")
    parser.add_argument(
        "--env", nargs="+", default=["FetchReach", "FetchPush", "FetchPickAndPlace"]
    )
    parser.add_argument(
        "--chunks",
        nargs="+",
        type=_chunk,
        default=["phase", 10, 5],
        help="where plans end: 'phase' (expert phase change) or a length",
    )
    parser.add_argument("--through", nargs="+", choices=THROUGH, default=list(THROUGH))
    parser.add_argument("--episodes", type=int, default=20, help="episodes per row")
    parser.add_argument(
        "--seed",
        type=int,
        default=1000,
        help="episode i resets with seed + i (default 1000; the demos come from "
        "one env stream seeded with demos.seed=0)",
    )
    parser.add_argument(
        "--latent-bound",
        type=float,
        default=3.0,
        help="latents are clamped to [-B, B] (action_space.latent_high)",
    )
    parser.add_argument("--out", default=None, help="JSON file to add this decoder's rows to")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    torch.set_num_threads(1)
    decoder = load_decoder(args.decoder)
    start = time.perf_counter()
    rows = decoder_ceiling(
        decoder,
        args.env,
        args.chunks,
        args.episodes,
        args.seed,
        args.latent_bound,
        args.through,
        progress=not args.no_progress,
    )
    reach = decoded_action_range(decoder, args.latent_bound)
    print(format_ceiling(rows))
    print(
        f"commandable actions (1st-99th percentile over uniform latents): low {reach['low']}"
        f", high {reach['high']}; lengths {reach['length_low']:.0f}-{reach['length_high']:.0f}"
        f" (mean {reach['length_mean']:.1f}; {reach['length_short']:.0%} of latents decode to "
        "1-2 steps)"
    )
    if args.out:
        command = "python paper/scripts/decoder_ceiling.py " + shlex.join(
            sys.argv[1:] if argv is None else argv
        )
        model_cfg = decoder.checkpoint_meta.get("decoder_config", {}).get("model", {})
        add_ceiling_entry(
            args.out,
            Path(args.decoder).name,
            decoder.config().get("units"),
            model_cfg.get("epochs"),
            reach,
            rows,
            command,
            time.perf_counter() - start,
        )
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
