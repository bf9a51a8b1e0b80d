# @package _global_
# fetch_pick_and_place with the KL-to-prior settings that kept latent SAC stable there
# (docs/prior.md, "The KL blow-up on FetchPickAndPlace"): the closed-form pre-tanh KL, the
# learned prior's observation clipped to 5 demo stds, alpha capped at 1.
#   python scripts/train.py -m experiment=fetch_pick_and_place_prior algo.prior=standard,learned
defaults:
  - fetch_pick_and_place
  - _self_

algo:
  kl_space: pre_tanh
  prior_obs_clip: 5.0
  max_alpha: 1.0

hydra:
  sweep:
    dir: multirun/fetch_pick_and_place_prior/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      algo.prior: standard,learned
      seed: 894492,101745,828267
