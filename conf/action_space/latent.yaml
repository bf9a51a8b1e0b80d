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
# SAC's update schedule for this action space: utd_ratio gradient updates per utd_basis unit,
# here 2 per decision (per macro action) rather than 1 per env step (why: docs/throughput.md)
utd_basis: decisions
utd_ratio: 2
