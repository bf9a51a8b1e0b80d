# CSV (always) + wandb, offline by default (logger.mode=online to sync; disabled to skip).
defaults:
  - /schema_logger@_here_
  - _self_
wandb: true
mode: offline
project: easrl
tensorboard: false
