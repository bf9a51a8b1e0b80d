# python scripts/segment.py demos=PATH  (a collect_demos folder, or a .npz / .pt of (T, A) episodes)
# Segmentation settings and L_max come from the decoder group: decoder.segmentation.*, decoder.max_length
defaults:
  - decoder: favae
  - _self_
demos: ???
out_dir: artifacts/segmentation
n_plots: 3             # segmentation plots of the first n episodes
progress: true
hydra:
  run:
    dir: artifacts/hydra/segment/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
