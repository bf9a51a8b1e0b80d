# SAC (torchrl.objectives.SACLoss, TD(0) with gamma**k SMDP targets). Lengths in policy steps.
defaults:
  - base_sac
  - _self_
name: sac
lr: 1.0e-3
gamma: 0.95
tau: 0.05
batch_size: 256
buffer_size: 100000
memmap_buffer: false
init_random_frames: 100
frames_per_batch: 8
utd_ratio: 1.0
hidden: [256, 256]
