# @package _global_
# Experiment 4 (docs/results.md): executed macro-action length over training, with and
# without a per-step penalty, EASRL-PPO on ContinuousWorld-DownAndUp.
# "With penalty" is env.sparse=false: every primitive step costs -|p - g| (the paper's
# RobotHand per-step term -|b - g|); "without" is env.sparse=true (only +200 at the goal).
# A third arm is a *constant* time penalty: env.sparse=true env.time_penalty=1 (every
# primitive step costs -1; the paper gives no value).
# The measure is the training log's train/macro_length (mean executed chunk length per
# collector batch), first vs last quarter of training.
#
# Full run (the paper's 10 seeds, 20 runs, then 10 for the constant-penalty arm):
#   python scripts/train.py -m experiment=paper_time_penalty
#   python scripts/train.py -m experiment=paper_time_penalty env.sparse=true env.time_penalty=1
# Reduced run (3 seeds):
#   python scripts/train.py -m experiment=paper_time_penalty seed=894492,101745,828267 \
#     total_env_steps=300000
# Then: python paper/scripts/report.py collect paper_time_penalty multirun/paper_time_penalty/<date>
defaults:
  - override /env: ContinuousWorld-DownAndUp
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
    dir: multirun/paper_time_penalty/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      env.sparse: false,true
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
