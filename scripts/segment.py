"""Segment demonstrations into macro actions (the paper's Algorithm 1).

    python scripts/segment.py demos=artifacts/demos/FetchPickAndPlace
    python scripts/segment.py demos=my_demos.npz decoder.segmentation.window=6 out_dir=artifacts/seg
    python scripts/segment.py demos=artifacts/demos/RobotHand decoder.segmentation.window=2 \
        'decoder.segmentation.extra_windows=[1]' decoder.segmentation.peak_rule=onset \
        decoder.segmentation.min_peak_height=0.05           # smooth demos (docs/segmentation.md)

Writes ``cut_points.json`` (per-episode cut points, settings, timing, and precision/recall
against the expert's phase switches when the demos carry them), ``macro_actions.pt`` (the
padded macro-action dataset) and ``segmentation_<i>.png`` plots under ``out_dir``.
"""

from __future__ import annotations

import json
import os

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from easrl.checkpoint import check_writable_dir
from easrl.config import register_configs  # noqa: E402
from easrl.config_validation import validate_decoder_config
from easrl.demos.dataset import check_action_bounds
from easrl.demos.macro import build_macro_dataset
from easrl.demos.segmentation import (
    SegmentationConfig,
    cut_point_scores,
    load_demos,
    segment_episodes,
    switch_points,
)
from easrl.errors import one_line_errors, run_script
from easrl.plots import plot_segmentation

register_configs()  # the schemas the decoder group names (schema_segmentation)


@hydra.main(config_path="../conf", config_name="segment", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with one_line_errors(cfg):  # a bad input ends the script with one line
        segment(cfg)


def segment(cfg: DictConfig) -> None:
    torch.set_num_threads(1)
    validate_decoder_config(OmegaConf.to_container(cfg.decoder, resolve=True))
    seg_cfg = SegmentationConfig.from_dict(OmegaConf.to_container(cfg.decoder.segmentation))
    episodes, phases, low, high = load_demos(cfg.demos, min_length=seg_cfg.window)
    check_action_bounds(episodes, low, high, str(cfg.demos))
    check_writable_dir(cfg.out_dir, "out_dir")
    result = segment_episodes(episodes, seg_cfg, progress=cfg.progress)
    out = result.to_json()
    out["demos"] = str(cfg.demos)
    if phases is not None:
        truth = [switch_points(p) for p in phases]
        out["true_switch_points"] = truth
        out["tolerance"] = int(cfg.tolerance)
        out["scores"] = cut_point_scores(result.cut_points, truth, tolerance=int(cfg.tolerance))
    os.makedirs(cfg.out_dir, exist_ok=True)
    with open(os.path.join(cfg.out_dir, "cut_points.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    dataset = build_macro_dataset(
        episodes,
        result.cut_points,
        cfg.decoder.max_length,
        low,
        high,
        meta={"demos": str(cfg.demos)},
    )
    dataset.save(os.path.join(cfg.out_dir, "macro_actions.pt"))
    for i in range(min(cfg.n_plots, len(episodes))):
        fig = plot_segmentation(
            episodes[i],
            result.distances[i],
            result.cut_points[i],
            true_switches=None if phases is None else out["true_switch_points"][i],
            title=f"{os.path.basename(str(cfg.demos).rstrip('/'))}, episode {i}",
            path=os.path.join(cfg.out_dir, f"segmentation_{i}.png"),
        )
        fig.clf()
    print(dataset.summary())
    print(
        f"{len(episodes)} episodes, {sum(out['n_cuts']) / len(episodes):.2f} cuts per episode, "
        f"AE trained in {result.train_seconds:.1f} s (batch {result.batch_size})"
    )
    if "scores" in out:
        s = out["scores"]
        print(
            f"vs expert phase switches (±{out['tolerance']} steps): "
            f"precision {s['precision']:.3f}, recall {s['recall']:.3f}, F1 {s['f1']:.3f} "
            f"({s['mean_pred_per_episode']:.2f} found vs "
            f"{s['mean_true_per_episode']:.2f} true per episode)"
        )
    print(f"wrote {cfg.out_dir}/cut_points.json and {cfg.out_dir}/macro_actions.pt")


if __name__ == "__main__":
    run_script(main, "scripts/segment.py")
