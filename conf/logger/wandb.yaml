# CSV (always) + wandb, offline by default (logger.mode=online to sync; disabled to skip).
defaults:
  - base_logger
  - _self_
wandb: true
mode: offline
project: easrl
tensorboard: false
