# @package _global_
# Experiment 2 (docs/results.md): transfer. A FAVAE decoder fitted on each of the four demo
# datasets (env.demo_env: Down&Up, DownOnly, PushedDown&Up, PushedDownOnly) is used by
# EASRL-PPO on a task that needs upward moves (DownAndUp: half the episodes start at a
# bottom corner) and one that does not (DownOnly). The Pushed* tasks are the same tasks as
# their plain twins (same starts, goals and dynamics; "Pushed" names the demonstrator's
# action pattern), so only the demo sets differ in four ways.
# The paper's finding: a decoder carries only the action patterns its demos hold.
#
# Full run (the paper's 10 seeds, 4 decoders x 2 tasks = 80 runs):
#   python scripts/train.py -m experiment=paper_transfer
# Reduced run (3 seeds):
#   python scripts/train.py -m experiment=paper_transfer seed=894492,101745,828267 \
#     total_env_steps=200000
# Then: python paper/scripts/report.py collect paper_transfer multirun/paper_transfer/<date>
#   (--where "env.name=ContinuousWorld-DownAndUp|ContinuousWorld-DownOnly" drops the
#   duplicate Pushed* task runs of sweeps made with an older, four-task version of this file)
defaults:
  - override /env: ContinuousWorld-DownAndUp
  - override /algo: ppo
  - override /action_space: latent
  - override /logger: csv
  - _self_

env:
  num_envs: 8
total_env_steps: 500000
eval_every: 25000
eval_episodes: 20
checkpoint_every: 100000
progress: false

hydra:
  sweep:
    dir: multirun/paper_transfer/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      # the task (env group) first, then the demo set (a value of that group's config)
      env: ContinuousWorld-DownAndUp,ContinuousWorld-DownOnly
      env.demo_env: ContinuousWorld-DownAndUp,ContinuousWorld-DownOnly,ContinuousWorld-PushedDownAndUp,ContinuousWorld-PushedDownOnly
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
