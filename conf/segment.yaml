# python scripts/segment.py demos=PATH  (a collect_demos folder, or a .npz / .pt of (T, A) episodes)
# Segmentation settings and L_max come from the decoder group: decoder.segmentation.*, decoder.max_length
# Smooth (proportional-control) demos, e.g. RobotHand (docs/segmentation.md):
#   decoder.segmentation.window=2 'decoder.segmentation.extra_windows=[1]'
#   decoder.segmentation.peak_rule=onset decoder.segmentation.min_peak_height=0.05
defaults:
  - decoder: favae
  - _self_
demos: ???
out_dir: artifacts/segmentation
n_plots: 3             # segmentation plots of the first n episodes
tolerance: 3           # a cut matches an expert phase switch within this many steps
progress: true
hydra:
  run:
    dir: artifacts/hydra/segment/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  help:
    app_name: easrl segment
    template: |
      == ${hydra.help.app_name} ==
      Segment demonstrations into macro actions (the paper's Algorithm 1): cut points, the
      macro-action dataset and plots under `out_dir`. Segmentation settings come from the
      decoder group (decoder.segmentation.*, decoder.max_length).

      == Config groups (pick one with group=option) ==
      decoder: ${easrl_options:decoder}

      == Options (override any key with key=value; demos is required) ==
      $CONFIG
      Examples:
        python scripts/segment.py demos=artifacts/demos/FetchPickAndPlace
        python scripts/segment.py demos=my_demos.npz decoder.segmentation.window=6
