# @package _global_
# Latent SAC with a skill prior on FetchPickAndPlace (docs/prior.md): the preset's decoder
# (ladders [12, 8, 4], 1000 epochs, fitted on the pick-and-place demos), 200k env steps.
#   python scripts/train.py -m experiment=fetch_pick_and_place                 # latent arms
#   python scripts/train.py -m experiment=fetch_pick_and_place action_space=primitive \
#       algo.prior.kind=none                                                   # SAC+HER
#   python scripts/train.py -m experiment=fetch_pick_and_place env=FetchPush   # transfer
defaults:
  - override /env: FetchPickAndPlace
  - override /algo: sac
  - override /logger: csv
  - _self_

decoder:
  model:
    units: [12, 8, 4]
    epochs: 1000

algo:
  prior:
    target_kl: 5.0

total_env_steps: 200000
eval_every: 5000
eval_episodes: 20
checkpoint_every: 10000
progress: false

hydra:
  sweep:
    dir: multirun/fetch_pick_and_place/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      algo.prior.kind: none,standard,learned
      seed: 894492,101745,828267
