# @package _global_
# Baseline: the learned 'fixed_vae' decoder (conf/decoder/fixed_vae.yaml) instead of FAVAE.
defaults:
  - override /decoder: fixed_vae
  - _self_
action_space:
  name: fixed_vae
  kind: fixed_vae
  latent_low: -3.0
  latent_high: 3.0
  reward_mode: discounted
