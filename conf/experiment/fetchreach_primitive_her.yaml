# @package _global_
# The primitive-action baseline: SAC + HER on FetchReach (python scripts/train.py experiment=fetchreach_primitive_her)
defaults:
  - override /env: FetchReach
  - override /algo: sac
  - override /action_space: primitive
total_env_steps: 4000
eval_every: 500
