# @package _global_
# fetch_pick_and_place with the KL-to-prior settings that kept latent SAC stable there
# (docs/prior.md, "The KL blow-up on FetchPickAndPlace"): the closed-form pre-tanh KL, the
# learned prior's observation clipped to 5 demo stds, a 10-nat target (reachable for 24
# latents, so alpha settles) and alpha capped at 1 as a guard.
#   python scripts/train.py -m experiment=fetch_pick_and_place_prior    # standard, learned x 3 seeds
defaults:
  - fetch_pick_and_place
  - _self_

algo:
  target_kl: 10.0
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
