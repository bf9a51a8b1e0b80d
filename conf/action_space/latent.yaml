# EASRL: the policy outputs a latent z; the FAVAE decoder (decoder group) turns it into a macro action.
defaults:
  - base_action_space
  - _self_
name: latent
kind: latent
latent_low: -3.0
latent_high: 3.0
reward_mode: discounted    # sum_j gamma**j r_j inside a macro action (semi-MDP)
smdp: true                 # bootstrap with gamma**k; false: constant gamma per policy step
