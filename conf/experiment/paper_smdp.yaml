# @package _global_
# Experiment 5 (docs/results.md): the semi-MDP discount on vs off for EASRL-PPO on
# ContinuousWorld-WallGap. action_space.smdp=true bootstraps with gamma**k (k = executed
# chunk length); false uses a constant gamma per policy step. The reward inside a chunk is
# sum_j gamma**j r_j in both arms (action_space.reward_mode=discounted, the latent default).
#
# Full run (the paper's 10 seeds, 20 runs):
#   python scripts/train.py -m experiment=paper_smdp
# Reduced run used for docs/results.md:
#   python scripts/train.py -m experiment=paper_smdp seed=894492,101745,828267 \
#     total_env_steps=300000
# The fully non-SMDP arm (constant gamma and plainly summed rewards inside a chunk):
#   python scripts/train.py -m experiment=paper_smdp action_space.smdp=false \
#     action_space.reward_mode=sum seed=894492,101745,828267 total_env_steps=300000
# Then: python paper/scripts/report.py collect paper_smdp multirun/paper_smdp/<date> [<date2>]
defaults:
  - override /env: ContinuousWorld-WallGap
  - override /algo: ppo
  - override /action_space: latent
  - override /logger: csv
  - _self_

env:
  num_envs: 8
total_env_steps: 1000000
eval_every: 25000
eval_episodes: 20
checkpoint_every: 100000
progress: false

hydra:
  sweep:
    dir: multirun/paper_smdp/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      action_space.smdp: true,false
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
