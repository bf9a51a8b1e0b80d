"""Decoder ceiling: the scripted Fetch expert acting through a decoder's macro actions.

    python scripts/decoder_ceiling.py artifacts/decoders/favae-FetchPickAndPlace-<key>.pt
    python scripts/decoder_ceiling.py DECODER.pt --env FetchPickAndPlace --chunks phase 5 \\
        --through raw encoded fitted --episodes 20 --out results/paper_fetch/decoder_ceiling.json

At each decision point the expert plans its next macro action in a copy of the simulator
state; the plan is executed as is (``raw``), through its encoded latent (``encoded``), or
through the latent that best reproduces it (``fitted``: the decoder's expressive ceiling for
any latent policy). Prints a Markdown table and the decoder's commandable action range;
``--out`` stores them for ``scripts/report.py render``: one entry per decoder file, whose
rows measured again are replaced and the others kept. See easrl/ceiling.py.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import torch

from easrl.ceiling import THROUGH, decoded_action_range, decoder_ceiling, format_ceiling
from easrl.checkpoint import atomic_write_text
from easrl.decoder import load_decoder
from easrl.report import hardware_info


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


def _row_key(row: dict) -> tuple[str, str, str]:
    return row["env"], row["chunk"], row["through"]


def write_entry(out: Path, decoder_path: str, decoder, reach: dict, rows: list[dict],
                command: str, seconds: float) -> None:
    """Add this decoder's rows to ``out`` (atomically): rows measured again replace the
    old ones, the others stay, and the commands that made them are all kept."""
    entries = json.loads(out.read_text()) if out.exists() else []
    name = Path(decoder_path).name
    old = next((e for e in entries if e.get("decoder") == name), {})
    fresh = {_row_key(r): r for r in rows}
    old_rows = old.get("rows", [])
    merged = [fresh.get(_row_key(r), r) for r in old_rows]
    merged += [r for r in rows if _row_key(r) not in {_row_key(o) for o in old_rows}]
    commands = [c for c in old.get("commands", []) if c != command] + [command]
    model_cfg = getattr(decoder, "checkpoint_meta", {}).get("decoder_config", {}).get("model", {})
    entry = {
        "decoder": name,
        "units": decoder.config().get("units"),
        "epochs": model_cfg.get("epochs"),
        "commands": commands,
        "hardware": hardware_info(),
        "wall_time_s": round(old.get("wall_time_s", 0.0) + seconds, 1),
        "action_range": reach,
        "rows": merged,
    }
    names = [e.get("decoder") for e in entries]
    if name in names:  # in place: the file keeps the order decoders were first measured in
        entries[names.index(name)] = entry
    else:
        entries.append(entry)
    atomic_write_text(out, json.dumps(entries, indent=2) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("decoder", help="a decoder checkpoint with an encoder (FAVAE, VAE)")
    parser.add_argument("--env", nargs="+",
                        default=["FetchReach", "FetchPush", "FetchPickAndPlace"])
    parser.add_argument("--chunks", nargs="+", type=_chunk, default=["phase", 10, 5],
                        help="where plans end: 'phase' (expert phase change) or a length")
    parser.add_argument("--through", nargs="+", choices=THROUGH, default=list(THROUGH))
    parser.add_argument("--episodes", type=int, default=20, help="episodes per row")
    parser.add_argument("--seed", type=int, default=1000,
                        help="episode i resets with seed + i (default 1000; the demos come from "
                             "one env stream seeded with demos.seed=0)")
    parser.add_argument("--latent-bound", type=float, default=3.0,
                        help="latents are clamped to [-B, B] (action_space.latent_high)")
    parser.add_argument("--out", default=None, help="JSON file to add this decoder's rows to")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    torch.set_num_threads(1)
    decoder = load_decoder(args.decoder)
    start = time.perf_counter()
    rows = decoder_ceiling(
        decoder, args.env, args.chunks, args.episodes, args.seed, args.latent_bound,
        args.through, progress=not args.no_progress,
    )
    reach = decoded_action_range(decoder, args.latent_bound)
    print(format_ceiling(rows))
    print(f"commandable actions (1st-99th percentile over uniform latents): low {reach['low']}"
          f", high {reach['high']}; lengths {reach['length_low']:.0f}-{reach['length_high']:.0f}")
    if args.out:
        command = "python scripts/decoder_ceiling.py " + shlex.join(
            sys.argv[1:] if argv is None else argv)
        write_entry(Path(args.out), args.decoder, decoder, reach, rows, command,
                    time.perf_counter() - start)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
