# CSV + TensorBoard (needs `pip install -e ".[tensorboard]"`), under <run_dir>/tensorboard.
defaults:
  - base_logger
  - _self_
wandb: false
tensorboard: true
