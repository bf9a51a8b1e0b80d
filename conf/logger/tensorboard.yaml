# CSV + TensorBoard (needs `pip install -e ".[tensorboard]"`), under <run_dir>/tensorboard.
defaults:
  - /schema_logger@_here_
  - _self_
wandb: false
tensorboard: true
