# @package _global_
# The SAC+HER baseline of the Fetch preset (fetch_pick_and_place_prior): the same env, budget,
# evaluation and SAC settings on primitive actions, with plain SAC's entropy bonus (no prior,
# no alpha cap, the entropy in the TD target), 1 update per env step, no macro floor, no
# demo replay and no behaviour cloning (add algo.demos.fraction=0.5 for the control given the
# same demos).
#   python scripts/train.py experiment=fetch_pick_and_place_her                  # one run
#   python scripts/train.py -m experiment=fetch_pick_and_place_her               # 3 seeds
#   python scripts/train.py experiment=fetch_pick_and_place_her env=FetchPush    # transfer task
defaults:
  - fetch_pick_and_place_prior
  - override /action_space: primitive
  - _self_

algo:
  prior:
    kind: none
    max_alpha: null
  critic:
    kl_in_target: true
  demos:
    fraction: 0.0
    bc_weight: 0.0
    bc_target: window

action_space:
  min_macro_length: 1

hydra:
  sweep:
    dir: multirun/fetch_pick_and_place_her/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      algo.prior.kind: none   # replaces the latent preset's sweep over priors
      seed: 894492,101745,828267
