# CSV only (torchrl.record.loggers.CSVLogger), under <run_dir>/logs.
defaults:
  - /schema_logger@_here_
  - _self_
wandb: false
tensorboard: false
