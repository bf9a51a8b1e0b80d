"""Fit a macro-action decoder on demonstrations and save it as one checkpoint.

    python scripts/fit_decoder.py demos=artifacts/demos/FetchPickAndPlace
    python scripts/fit_decoder.py demos=demos.npz decoder=vae decoder.model.epochs=100 out=vae.pt

The decoder file is named after the dataset and the settings
(``artifacts/decoders/<kind>-<demos name>-<hash>.pt``) unless ``out`` is given; an existing
file is never replaced without ``overwrite=true``. Settings, the demos and the output
folders are checked before any training.

Runs segmentation -> macro-action dataset -> training (decoder kinds: favae, vae, fixed_vae,
segment_library), logs losses (per-ladder KL included) to CSV with TorchRL's CSVLogger, saves
the decoder with :func:`easrl.decoders.base.save_decoder` (config, weights, action normalisation,
action spec; meta: training config, dataset path, final losses and held-out scores), writes a
latent traversal plot (``traversal_ladder`` / ``traversal_unit``; plus ``*_grid.png`` with every
unit) and ``<out>.json`` (the full report).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers.csv import CSVLogger

from easrl.checkpoint import check_writable_dir
from easrl.config import register_configs  # noqa: E402
from easrl.config_validation import validate_decoder_config
from easrl.decoders.base import save_decoder
from easrl.decoders.build import build_decoder_from_demos, config_hash
from easrl.demos.dataset import check_action_bounds
from easrl.demos.segmentation import load_demos
from easrl.errors import ConfigError, one_line_errors, run_script

register_configs()  # the schemas the decoder group names (schema_segmentation)


def decoder_path(cfg: DictConfig, dcfg: dict[str, Any]) -> Path:
    """``cfg.out``, or a name made of the kind, the demos' name and a hash of both."""
    if cfg.out:
        return Path(str(cfg.out))
    demos = Path(str(cfg.demos)).resolve()
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", demos.stem or demos.name) or "demos"
    key = config_hash({"demos": str(demos), "decoder": dcfg})
    return Path(str(cfg.out_dir)) / f"{dcfg['kind']}-{name}-{key}.pt"


@hydra.main(config_path="../conf", config_name="fit_decoder", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with one_line_errors(cfg):  # a bad input ends the script with one line
        fit(cfg)


def fit(cfg: DictConfig) -> None:
    torch.set_num_threads(1)
    dcfg = OmegaConf.to_container(cfg.decoder, resolve=True)
    validate_decoder_config(dcfg)
    out = decoder_path(cfg, dcfg)
    if out.exists() and not cfg.overwrite:
        raise ConfigError(
            f"{out} already exists (a decoder fit on these demos with these settings, or "
            "the out= you gave); pass overwrite=true to replace it or out=OTHER.pt"
        )
    plot = None
    if cfg.traversal_plot and dcfg["kind"] != "segment_library":
        auto = str(cfg.traversal_plot) == "auto"
        plot = out.with_name(out.stem + "_traversal.png") if auto else Path(cfg.traversal_plot)
    for folder, what in ((out.parent, "out"), (Path(cfg.log_dir), "log_dir")):
        check_writable_dir(folder, what)
    if plot is not None:
        check_writable_dir(plot.parent, "traversal_plot")
    window = dcfg["segmentation"]["window"]
    min_length = dcfg["window"] if dcfg["kind"] == "fixed_vae" else window
    episodes, phases, low, high = load_demos(cfg.demos, min_length=min_length)
    check_action_bounds(episodes, low, high, str(cfg.demos))
    logger = CSVLogger(exp_name=cfg.exp_name, log_dir=cfg.log_dir)

    def log_fn(row: dict[str, float]) -> None:
        for k, v in row.items():
            if k != "epoch":
                logger.log_scalar(k, v, step=int(row["epoch"]))

    kind = dcfg.pop("kind")
    decoder, report = build_decoder_from_demos(
        episodes,
        kind,
        **dcfg,
        action_low=low,
        action_high=high,
        true_phases=phases,
        progress=cfg.progress,
        log_fn=log_fn,
    )
    meta = {
        "config": OmegaConf.to_container(cfg, resolve=True),
        "demos": str(cfg.demos),
        "final": report.get("final"),
        "val": report.get("val"),
        "capacity": report.get("capacity"),
        "train_seconds": report.get("train_seconds"),
    }
    if report.get("cut_points") is not None:  # what a skill prior is fitted on
        meta["cut_points"] = report["cut_points"]
    save_decoder(decoder, out, meta=meta)
    with open(out.with_suffix(".json"), "w") as fh:
        json.dump({k: v for k, v in report.items() if k != "history"}, fh, indent=1)
    if plot is not None:
        from easrl.plots import plot_traversal, plot_traversal_grid

        units = getattr(decoder, "units", [decoder.latent_dim])
        ladder = cfg.traversal_ladder % len(units)
        plot_traversal(decoder, ladder=ladder, unit=cfg.traversal_unit, path=str(plot))
        grid = os.path.splitext(str(plot))[0] + "_grid.png"
        plot_traversal_grid(decoder, path=grid)
    if not cfg.progress:
        print(report["dataset"])
    summary = {
        k: report.get(k) for k in ("segmentation", "final", "val", "capacity", "train_seconds")
    }
    summary["segmentation"] = {
        k: v
        for k, v in (summary["segmentation"] or {}).items()
        if k in ("mean_cuts", "scores", "train_seconds")
    }
    print(json.dumps(summary, indent=1))
    print(
        f"saved {kind} decoder (latent_dim {decoder.latent_dim}, "
        f"L_max {decoder.max_length}) to {out}"
    )


if __name__ == "__main__":
    run_script(main, "scripts/fit_decoder.py")
