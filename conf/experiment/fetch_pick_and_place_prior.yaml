# @package _global_
# The Fetch preset of EASRL-SAC: fetch_pick_and_place with the best measured settings
# (docs/prior.md, docs/throughput.md): the learned skill prior p(z|s) in place of SAC's
# entropy, the closed-form pre-tanh KL, the prior's observation clipped to 5 demo stds, a
# 10-nat target (reachable for 24 latents, so alpha settles), alpha capped at 1 as a guard,
# and (the latent action space's default) 2 gradient updates per decision, per macro action
# as SPiRL counts them. The TD target bootstraps min Q' without the -alpha * KL term (the KL
# regularises the policy alone) and every decision executes at least 3 decoded steps: on 4
# seeds at 200k, final eval 0.50 against 0.47 with the KL in the target and no floor (200
# episodes: 0.50 against 0.46), mean eval over the run 0.42 against 0.20, worst seed 0.34
# against 0.08, at 2.5x the updates. Half of every SAC batch is windows cut from the base
# task's demos (demo replay): on the same 3 seeds at 200k, final eval 0.72 against 0.53 (200
# episodes: 0.73 against 0.56), mean eval over the run 0.61 against 0.43 (docs/prior.md;
# experiment 9 of docs/results.md). The actor also clones the demo's own actions over the
# steps its macro runs where the critic rates them above its own (Q-filtered BC on the
# demo's steps, weight 1): on the same 3 seeds at 200k, final eval 0.83 against 0.72
# (200 episodes: 0.75 against 0.73), mean eval over the run 0.67 against 0.61. Runs of
# the preset from before demo replay resume, and reproduce, with algo.demo_fraction=0
# algo.bc_weight=0 added; runs from before BC, with algo.bc_weight=0 algo.bc_target=window.
# With all that in, the learned prior still pays: on the same 3 seeds, final eval 0.83 against
# 0.55 with the standard N(0, I) prior and 0.45 without a prior (200 episodes: 0.75 against
# 0.57 and 0.55), mean eval over the run 0.67 against 0.41 and 0.33.
#   python scripts/train.py experiment=fetch_pick_and_place_prior       # one run (learned prior)
#   python scripts/train.py -m experiment=fetch_pick_and_place_prior    # none, standard, learned x 3 seeds
# Its SAC+HER baseline (primitive actions: 1 update per env step; no prior, no alpha cap):
#   python scripts/train.py experiment=fetch_pick_and_place_her
defaults:
  - fetch_pick_and_place
  - _self_

algo:
  prior: learned
  target_kl: 10.0
  kl_space: pre_tanh
  prior_obs_clip: 5.0
  max_alpha: 1.0
  kl_in_target: false
  demo_fraction: 0.5
  bc_weight: 1.0
  bc_target: steps

action_space:
  min_macro_length: 3

hydra:
  sweep:
    dir: multirun/fetch_pick_and_place_prior/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      algo.prior: none,standard,learned
      seed: 894492,101745,828267
