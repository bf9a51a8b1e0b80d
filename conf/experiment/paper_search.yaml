# @package _global_
# Experiment 1 (docs/results.md): the search-heavy ContinuousWorld-WallGap task.
# EASRL (FAVAE decoder fitted on the matching Down&Up demos, env.demo_env) with PPO (the
# paper's choice) and SAC, against primitive-action PPO/SAC, action repetition (FiGAR-like),
# fixed-length raw chunks, the memorised-segment library, the plain VAE and the fixed-length
# VAE. Success rate and return against primitive env steps.
#
# Full run (the paper's 10 seeds, 2 algos x 7 action spaces = 140 runs):
#   python scripts/train.py -m experiment=paper_search
# Reduced run used for docs/results.md (command-line values replace the sweep's):
#   python scripts/train.py -m experiment=paper_search algo=ppo \
#     action_space=latent,primitive,raw_chunk,action_repeat seed=894492,101745,828267 \
#     total_env_steps=300000
# Then: python paper/scripts/report.py collect paper_search multirun/paper_search/<date>
#       python paper/scripts/report.py render
defaults:
  - override /env: ContinuousWorld-WallGap
  - override /logger: csv
  - _self_

# SAC's arms all on one update schedule (1 per env step), whatever their action space
action_space:
  utd_basis: env_steps
  utd_ratio: 1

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
      algo: ppo,sac
      action_space: latent,primitive,action_repeat,raw_chunk,segment_library,vae,fixed_vae
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
