"""Fit a macro-action decoder on demonstrations and save it as one checkpoint.

    python scripts/fit_decoder.py demos=artifacts/demos/FetchPickAndPlace
    python scripts/fit_decoder.py demos=demos.npz decoder=vae decoder.model.epochs=100 out=vae.pt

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

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers.csv import CSVLogger

from easrl.decoders.base import save_decoder
from easrl.decoders.build import build_decoder_from_demos
from easrl.demos.segmentation import load_demos


@hydra.main(config_path="../conf", config_name="fit_decoder", version_base="1.3")
def main(cfg: DictConfig) -> None:
    torch.set_num_threads(1)
    dcfg = OmegaConf.to_container(cfg.decoder, resolve=True)
    window = dcfg["segmentation"]["window"]
    min_length = dcfg["window"] if dcfg["kind"] == "fixed_vae" else window
    episodes, phases, low, high = load_demos(cfg.demos, min_length=min_length)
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
    save_decoder(decoder, cfg.out, meta=meta)
    with open(os.path.splitext(cfg.out)[0] + ".json", "w") as fh:
        json.dump({k: v for k, v in report.items() if k != "history"}, fh, indent=1)
    if cfg.traversal_plot and kind != "segment_library":
        from easrl.plots import plot_traversal, plot_traversal_grid

        units = getattr(decoder, "units", [decoder.latent_dim])
        ladder = cfg.traversal_ladder % len(units)
        plot_traversal(decoder, ladder=ladder, unit=cfg.traversal_unit, path=cfg.traversal_plot)
        grid = os.path.splitext(cfg.traversal_plot)[0] + "_grid.png"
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
        f"L_max {decoder.max_length}) to {cfg.out}"
    )


if __name__ == "__main__":
    main()
