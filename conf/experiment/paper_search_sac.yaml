# @package _global_
# Experiment 1's SAC arms on ContinuousWorld-WallGap (docs/results.md): EASRL-SAC against SAC
# on primitive actions, every action space on one update schedule. The PPO arms, the paper's
# algorithm: experiment=paper_search.
#
#   python scripts/train.py -m experiment=paper_search_sac
defaults:
  - override /env: ContinuousWorld-WallGap
  - override /algo: sac
  - override /logger: csv
  - _self_

algo:
  gamma: 0.999           # the task's horizon, as in experiment=paper_search (docs/wallgap.md)

# SAC's arms all on one update schedule (1 per env step), whatever their action space
action_space:
  utd_basis: env_steps
  utd_ratio: 1

env:
  num_envs: 32
total_env_steps: 1000000
eval_every: 25000
eval_episodes: 20
checkpoint_every: 100000
progress: false

hydra:
  sweep:
    dir: multirun/paper_search_sac/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      action_space: latent,primitive
      seed: 894492,101745,828267
