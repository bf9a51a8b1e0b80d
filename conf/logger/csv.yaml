# CSV only (torchrl.record.loggers.CSVLogger), under <run_dir>/logs.
defaults:
  - base_logger
  - _self_
wandb: false
tensorboard: false
