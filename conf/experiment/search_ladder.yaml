# @package _global_
# The search ladder (docs/search_ladder.md): sparse-reward ContinuousWorld levels from one a
# random primitive policy solves (level 0) to one it never does (level 4), PPO with every
# action space at the same env-step budget.
#
#   python scripts/train.py -m experiment=search_ladder
#   python paper/scripts/report.py collect search_ladder multirun/search_ladder/<date>
defaults:
  - override /env: ContinuousWorld-Ladder0
  - override /algo: ppo
  - override /action_space: latent
  - override /logger: csv
  - _self_

algo:
  reward_scale: 0.01     # the +200 goal in units of 100 for the critic (docs/wallgap.md)

env:
  num_envs: 16
total_env_steps: 200000
eval_every: 20000
eval_episodes: 20
checkpoint_every: 100000
progress: false

hydra:
  sweep:
    dir: multirun/search_ladder/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}-level${env.level}-${action_space.name}-seed${seed}
  sweeper:
    params:
      env: ContinuousWorld-Ladder0,ContinuousWorld-Ladder1,ContinuousWorld-Ladder2,ContinuousWorld-Ladder3,ContinuousWorld-Ladder4
      action_space: latent,primitive,action_repeat,raw_chunk,segment_library,vae,fixed_vae
      seed: 894492,101745,828267,782861,412907
