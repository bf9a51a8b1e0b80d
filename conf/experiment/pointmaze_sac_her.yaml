# @package _global_
# PointMaze arm 2: SAC+HER on primitive actions (1 update per env step), the same env,
# budget, evaluation, gamma and seeds as pointmaze_easrl_sac; plain SAC's entropy bonus
# (no prior, no alpha cap, the entropy in the TD target), no demos.
#   python scripts/train.py experiment=pointmaze_sac_her                         # one run
#   python scripts/train.py -m experiment=pointmaze_sac_her                      # 5 seeds
defaults:
  - pointmaze_easrl_sac
  - override /action_space: primitive
  - _self_

algo:
  prior:
    kind: none
    max_alpha: null
  critic:
    input: auto       # primitive actions: latent (the action itself)
    kl_in_target: true
  demos:
    fraction: 0.0
    bc_weight: 0.0
    bc_target: window

action_space:
  min_macro_length: 1

hydra:
  sweep:
    dir: multirun/pointmaze_sac_her/${now:%Y-%m-%d_%H-%M-%S}
