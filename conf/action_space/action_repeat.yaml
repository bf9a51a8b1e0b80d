# Baseline (FiGAR-like): z = (action, repeat score); one action repeated 1..max_repeat times.
defaults:
  - /schema_action_space@_here_
  - _self_
name: action_repeat
kind: action_repeat
max_repeat: 8
latent_low: -3.0
latent_high: 3.0
reward_mode: discounted
