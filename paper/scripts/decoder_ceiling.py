"""Decoder ceiling: the scripted Fetch expert acting through a decoder's macro actions.

    python paper/scripts/decoder_ceiling.py artifacts/decoders/favae-FetchPickAndPlace-<key>.pt
    python paper/scripts/decoder_ceiling.py DECODER.pt env=[FetchPickAndPlace] \\
        'chunks=[phase,5]' through=[fitted] out=paper/results/paper_fetch/decoder_ceiling.json
    python paper/scripts/decoder_ceiling.py --help

At each decision point the expert plans its next macro action in a copy of the simulator
state; the plan is executed as is (``raw``), through its encoded latent (``encoded``), or
through the latent that best reproduces it (``fitted``: the decoder's expressive ceiling for
any latent policy). Prints a Markdown table and the decoder's commandable action range;
``out=PATH`` stores them for ``paper/scripts/report.py render``: one entry per decoder file,
whose rows measured again are replaced and the others kept. See paper/probes/ceiling.py.
"""

from __future__ import annotations

import os
import shlex
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: `import paper`
os.environ.setdefault("MUJOCO_GL", "egl")

from omegaconf import DictConfig  # noqa: E402

from paper.cli import UsageError, run_script, task_overrides  # noqa: E402

THROUGH = ("raw", "encoded", "fitted")


def _chunk(value: object) -> int | str:
    """A ``chunks`` entry: ``"phase"`` or a plan length >= 1."""
    if value == "phase":
        return "phase"
    try:
        length = int(str(value))
    except ValueError:
        length = 0
    if length < 1:
        raise UsageError(
            f"chunks entry {value!r}: use 'phase' or a length >= 1, e.g. 'chunks=[phase,5]'"
        )
    return length


def _names(value: object) -> list[str]:
    return [value] if isinstance(value, str) else [str(v) for v in value]


def command_line(overrides: list[str], decoder: str) -> str:
    """The command recorded with the rows: the decoder first, then the other overrides."""
    rest = [o for o in overrides if not o.startswith("decoder=")]
    return shlex.join(["python", "paper/scripts/decoder_ceiling.py", decoder, *rest])


def task(cfg: DictConfig) -> None:
    """Measure ``cfg.decoder``'s ceiling (see paper/conf/decoder_ceiling.yaml)."""
    if not cfg.decoder:
        raise UsageError("name the decoder: python paper/scripts/decoder_ceiling.py DECODER.pt")
    chunks = [_chunk(c) for c in _names(cfg.chunks)]
    through = _names(cfg.through)
    bad = [t for t in through if t not in THROUGH]
    if bad:
        raise UsageError(f"through={through}: use some of {', '.join(THROUGH)}")
    if int(cfg.episodes) < 1:
        raise UsageError(f"episodes={cfg.episodes}: use at least 1")
    import torch

    from easrl.decoders.base import load_decoder
    from paper.probes.ceiling import decoded_action_range, decoder_ceiling
    from paper.probes.ceiling_record import add_ceiling_entry, format_ceiling

    torch.set_num_threads(1)
    try:
        decoder = load_decoder(str(cfg.decoder))
    except (OSError, ValueError) as err:
        raise UsageError(f"decoder={cfg.decoder}: {err}") from None
    start = time.perf_counter()
    rows = decoder_ceiling(
        decoder,
        _names(cfg.env),
        chunks,
        int(cfg.episodes),
        int(cfg.seed),
        float(cfg.latent_bound),
        through,
        progress=bool(cfg.progress),
    )
    reach = decoded_action_range(decoder, float(cfg.latent_bound))
    print(format_ceiling(rows))
    print(
        f"commandable actions (1st-99th percentile over uniform latents): low {reach['low']}"
        f", high {reach['high']}; lengths {reach['length_low']:.0f}-{reach['length_high']:.0f}"
        f" (mean {reach['length_mean']:.1f}; {reach['length_short']:.0%} of latents decode to "
        "1-2 steps)"
    )
    if cfg.out:
        model_cfg = decoder.checkpoint_meta.get("decoder_config", {}).get("model", {})
        add_ceiling_entry(
            cfg.out,
            Path(str(cfg.decoder)).name,
            decoder.config().get("units"),
            model_cfg.get("epochs"),
            reach,
            rows,
            command_line(task_overrides(), str(cfg.decoder)),
            time.perf_counter() - start,
        )
        print(f"wrote {cfg.out}")


def main(argv: list[str] | None = None) -> int:
    return run_script(task, "decoder_ceiling", ("decoder",), argv)


if __name__ == "__main__":
    sys.exit(main())
