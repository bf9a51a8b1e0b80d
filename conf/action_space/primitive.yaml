# Baseline: plain RL on primitive actions (no transform).
defaults:
  - base_action_space
  - _self_
name: primitive
kind: primitive
