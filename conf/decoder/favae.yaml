# FAVAE decoder (EASRL): segmentation (Algorithm 1) -> macro actions -> ladder VAE.
# Keys are the keyword arguments of easrl.decoders.baselines.build_decoder_from_demos.
kind: favae
segmentation:          # easrl.demos.segmentation.SegmentationConfig (the paper's values, but
                       # window 2 + 1 and the onset rule: docs/segmentation.md; the paper's
                       # rule: window=4 extra_windows=[] peak_rule=height min_peak_height=0.1 settle_radius=0)
  window: 2
  n_features: 4
  hidden: 32
  lr: 1.0e-3
  epochs: 500
  batch_size: 32
  max_updates: 4000    # cap on AE steps: the batch grows so 500 epochs fit (null: exact paper schedule)
  seed: 190312
  peak_height: 0.1     # a cut's distance >= 0.1 x its episode's max distance ...
  min_peak_height: 0.05 # ... and >= 0.05 x the dataset's 95th-percentile episode max
  min_distance: null   # min steps between two cuts; null: window + 1
  refine_radius: 1     # move each cut to the sharpest raw change within ±1 step (0: off)
  peak_rule: onset     # height (the rule above) | onset (cut where the distance rose abruptly)
  onset_rise: 0.6      # onset: share of a peak gained within the last onset_window steps
  onset_window: null   # onset: steps looked back; null: 3 x window
  onset_since_peak: true  # onset: ... and never past the previous peak (docs/segmentation.md)
  extra_windows: [1]   # more window lengths (one autoencoder each), cuts merged: multi-scale
  merge_distance: 2    # multi-scale: a cut this close to one from a shorter window is dropped
  settle_radius: 5     # drop cuts where channels only settle this close to another cut (0: off)
  settle_tolerance: 0.5  # settle filter: a change / motion is > this many std of the channel
  settle_skip_binary: true  # settle filter: a binary channel (a held gripper) is never motion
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
