# @package _global_
# Baseline: the learned 'vae' decoder (conf/decoder/vae.yaml) instead of FAVAE.
defaults:
  - override /decoder: vae
  - _self_
action_space:
  name: vae
  kind: vae
  latent_low: -3.0
  latent_high: 3.0
  reward_mode: discounted
