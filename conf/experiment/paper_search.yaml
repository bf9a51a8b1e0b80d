# @package _global_
# Experiment 1 (docs/results.md): the search-heavy ContinuousWorld-WallGap task, with PPO (the
# paper's algorithm). EASRL (FAVAE decoder fitted on the matching Down&Up demos, env.demo_env)
# against primitive actions, action repetition (FiGAR-like), fixed-length raw chunks, the
# memorised-segment library, the plain VAE and the fixed-length VAE. Success rate and return
# against primitive env steps. The SAC arms: experiment=paper_search_sac.
#
# Full run (the paper's 10 seeds, 7 action spaces = 70 runs):
#   python scripts/train.py -m experiment=paper_search
# Then: python paper/scripts/report.py collect paper_search multirun/paper_search/<date>
#       python paper/scripts/report.py render
defaults:
  - override /env: ContinuousWorld-WallGap
  - override /algo: ppo
  - override /logger: csv
  - _self_

algo:
  # the task's horizon: the wall beside the goal pays -0.85 a step forever, which at 0.99 is
  # worth more than any goal path slower than the scripted expert's (docs/wallgap.md)
  gamma: 0.999
  reward_scale: 0.01     # values of hundreds at 0.999: the critic learns them in units of 100
  prior:
    coef: 0.001          # with algo.prior.kind=learned: the Down&Up prior heads for the wall, so
                         # a light KL (docs/wallgap.md)

env:
  num_envs: 32           # worlds batched per collector (ContinuousWorld runs them natively;
                         # the per-step framework cost, not physics, bounds primitive runs)
total_env_steps: 1000000
eval_every: 25000
eval_episodes: 20
checkpoint_every: 100000
progress: false

hydra:
  sweep:
    dir: multirun/paper_search/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      action_space: latent,primitive,action_repeat,raw_chunk,segment_library,vae,fixed_vae
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
