# EASRL: the policy outputs a latent z; the FAVAE decoder (decoder group) turns it into a macro action.
defaults:
  - /schema_action_space@_here_
  - _self_
name: latent
kind: latent
latent_low: -3.0
latent_high: 3.0
reward_mode: discounted    # sum_j gamma**j r_j inside a macro action (semi-MDP)
smdp: true                 # bootstrap with gamma**k; false: constant gamma per policy step
# SAC: 2 gradient updates per decision (per macro action), not 1 per env step: on FetchReach
# 3/3 seeds reach 0.95 within 4,000 env steps with 6% fewer updates; with the learned prior on
# FetchPickAndPlace 3-7x fewer updates per env step (docs/throughput.md)
utd_basis: decisions
utd_ratio: 2
