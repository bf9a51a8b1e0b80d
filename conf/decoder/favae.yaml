# FAVAE decoder (EASRL): segmentation (Algorithm 1) -> macro actions -> ladder VAE.
# Keys are the keyword arguments of easrl.decoders.baselines.build_decoder_from_demos.
defaults:
  - /schema_segmentation@segmentation  # typed; the cut heuristics' defaults live there
  - _self_
kind: favae
# Algorithm 1: the autoencoder over action windows and its cut rule. The paper's values, but
# window 2 + 1, the onset rule, a median of jittery channels, the command-change filter and a
# plateau-stopped training (docs/segmentation.md; the paper's rule: window=4 extra_windows=[]
# peak_rule=height min_peak_height=0.1 settle_radius=0 smooth_width=1 command_span=0 lr=1e-3
# batch_size=32 plateau_tol=0). The cut heuristics (peak_height, min_peak_height,
# refine_radius, onset_*, merge_distance, settle_*, smooth_*, command_span, plateau_updates,
# plateau_patience) keep easrl.demos.segmentation.SegmentationConfig's defaults unless set
# here or in a preset.
segmentation:
  window: 2
  extra_windows: [1]   # more window lengths (one autoencoder each), cuts merged: multi-scale
  peak_rule: onset     # height (a distance threshold) | onset (cut where the distance rose abruptly)
  min_distance: null   # min steps between two cuts; null: window + 1
  n_features: 4
  hidden: 32
  lr: 3.0e-3           # paper: 1e-3
  epochs: 500          # at most (paper: 500 epochs)
  batch_size: 256      # paper: 32
  max_updates: 4000    # cap on AE steps (plateau_tol 0: the batch grows so 500 epochs fit instead)
  plateau_tol: 0.01    # stop when 100-step rounds improve the loss by < 1% twice in a row (0: off)
  seed: 190312
model:                 # easrl.decoders.favae.FAVAEConfig
  units: null          # null: [4, 2, 1] for 2-D actions (ContinuousWorld), [12, 8, 4] otherwise (Fetch)
  channels: 32
  kernel_size: 5
  hidden: 128
  lr: 1.0e-3
  batch_size: 128
  epochs: 1000         # passes over the segments (paper: 10000; CPU cost: docs/pipeline.md)
  lr_schedule: cosine  # cosine decay to 0 (or constant, as the paper)
  grad_clip: 10.0
  beta: 0.1
  capacity: auto       # C per ladder: a list (e.g. DownOnly [12.0, 5.5, 3.1]), null (C = 0) or auto
  probe_beta: 0.1      # auto: probe run with this beta and C = 0; its final KLs become C
  probe_epochs: 300    # KLs settle early; null: same as epochs
  seed: 0
  log_every: 10
max_length: null       # L_max: null = the longest segment (longer ones are split)
window: 10             # fixed_vae only
stride: null
max_segments: 64       # segment_library only
val_fraction: 0.1      # share of demos held out for the reported scores
