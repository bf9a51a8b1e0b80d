# @package _global_
# PointMaze arm 5: PPO on primitive actions, the same env, budget, evaluation and seeds as
# pointmaze_easrl_ppo, with PPO's own entropy bonus (no prior: primitive actions have no
# latent to put one on).
#   python scripts/train.py experiment=pointmaze_ppo                             # one run
#   python scripts/train.py -m experiment=pointmaze_ppo                          # 5 seeds
defaults:
  - pointmaze_easrl_ppo
  - override /action_space: primitive
  - _self_

algo:
  prior:
    kind: none

action_space:
  min_macro_length: 1

hydra:
  sweep:
    dir: multirun/pointmaze_ppo/${now:%Y-%m-%d_%H-%M-%S}
