# @package _global_
# The semi-MDP discount at a matched horizon (docs/search_ladder.md). EASRL-PPO bootstraps a
# macro action of k env steps with gamma**k (action_space.smdp=true, gamma per env step) or
# with a constant gamma per decision (smdp=false). At gamma 0.99 the two differ in horizon,
# not only in form: gamma**k with k ~ 10 is 0.90 per decision. gamma 0.999 per env step is
# 0.99 per 10-step decision, the horizon of the constant arm at 0.99. Both gammas, both forms.
#
#   python scripts/train.py -m experiment=smdp_horizon
#   python paper/scripts/report.py collect smdp_horizon multirun/smdp_horizon/<date>
defaults:
  - override /env: ContinuousWorld-WallGap
  - override /algo: ppo
  - override /action_space: latent
  - override /logger: csv
  - _self_

env:
  num_envs: 16
total_env_steps: 300000
eval_every: 25000
eval_episodes: 20
checkpoint_every: 100000
progress: false

hydra:
  sweep:
    dir: multirun/smdp_horizon/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}-${env.name}-level${env.level}-smdp${action_space.smdp}-gamma${algo.gamma}-seed${seed}
  sweeper:
    params:
      env: ContinuousWorld-WallGap,ContinuousWorld-Ladder3
      action_space.smdp: true,false
      algo.gamma: 0.99,0.999
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
