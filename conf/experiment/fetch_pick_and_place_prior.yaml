# @package _global_
# The Fetch preset of EASRL-SAC: fetch_pick_and_place plus a learned skill prior, demo
# replay and Q-filtered behaviour cloning, with 1 gradient update per decision (per macro
# action, as SPiRL counts them; the latent action space's default is 2). What each setting
# does is in its comment; what each one measured, and how runs from before a setting
# reproduce: docs/prior.md ("The Fetch preset, setting by setting").
#   python scripts/train.py experiment=fetch_pick_and_place_prior       # one run (learned prior)
#   python scripts/train.py -m experiment=fetch_pick_and_place_prior    # none, standard, learned x 3 seeds
# Its SAC+HER baseline (primitive actions: 1 update per env step; no prior, no alpha cap):
#   python scripts/train.py experiment=fetch_pick_and_place_her
defaults:
  - fetch_pick_and_place
  - _self_

algo:
  prior:
    kind: learned       # KL to the learned skill prior p(z|s) in place of SAC's entropy
    target_kl: 10.0     # alpha is tuned toward this many nats (reachable for 24 latents)
    kl_space: pre_tanh  # the closed-form KL of the policy's pre-tanh Gaussian
    obs_clip: 5.0       # the prior reads the observation clipped to 5 demo stds
    max_alpha: 1.0      # alpha capped at 1, a guard
  critic:
    kl_in_target: false # the TD target bootstraps min Q' alone: the KL regularises the policy only
  schedule:
    utd_ratio: 1        # 1 update per decision: the same final success as 2 at half the updates
                        # (docs/prior.md; runs recorded with 2 carry algo.schedule.utd_ratio=2)
  demos:
    fraction: 0.5       # half of every SAC batch: windows cut from the base task's demos
    bc_weight: 1.0      # Q-filtered behaviour cloning on those demo rows, this weight
    bc_target: steps    # cloned toward the demo's own actions over the steps the macro runs

action_space:
  min_macro_length: 3   # every decision executes at least 3 decoded steps

hydra:
  sweep:
    dir: multirun/fetch_pick_and_place_prior/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      algo.prior.kind: none,standard,learned
      seed: 894492,101745,828267
