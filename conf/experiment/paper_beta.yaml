# @package _global_
# Experiment 3 (docs/results.md): the FAVAE beta sweep, beta in {0, 0.01, 0.1, 1, 10, 50},
# EASRL-PPO on ContinuousWorld-WallGap (decoder from the Down&Up demos). Capacities C per
# ladder by the supplement's procedure (decoder.model.capacity=auto: a probe fit with
# beta = 0.1 and C = 0, its final KL per ladder becomes C, then the fit with the target beta).
# The paper found beta = 0.1 best (on RobotHand).
#
# Full run (the paper's 10 seeds, 60 runs, 6 decoder fits):
#   python scripts/train.py -m experiment=paper_beta
# Reduced run (3 seeds):
#   python scripts/train.py -m experiment=paper_beta seed=894492,101745,828267 \
#     total_env_steps=300000
# The same on an easier task (same decoders, cached), where the policy does learn:
#   python scripts/train.py -m experiment=paper_beta env=ContinuousWorld-DownAndUp \
#     seed=894492,101745,828267 total_env_steps=300000
# Then: python paper/scripts/report.py collect paper_beta multirun/paper_beta/<date> [<date2> ...]
defaults:
  - override /env: ContinuousWorld-WallGap
  - override /algo: ppo
  - override /action_space: latent
  - override /logger: csv
  - _self_

decoder:
  model:
    capacity: auto
    probe_beta: 0.1
env:
  num_envs: 8
total_env_steps: 1000000
eval_every: 25000
eval_episodes: 20
checkpoint_every: 100000
progress: false

hydra:
  sweep:
    dir: multirun/paper_beta/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      decoder.model.beta: 0,0.01,0.1,1,10,50
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
