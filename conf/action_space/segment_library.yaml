# @package _global_
# Baseline: the learned 'segment_library' decoder (conf/decoder/segment_library.yaml) instead of FAVAE.
defaults:
  - override /decoder: segment_library
  - _self_
action_space:
  name: segment_library
  kind: segment_library
  latent_low: -3.0
  latent_high: 3.0
  reward_mode: discounted
