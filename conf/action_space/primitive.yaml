# Baseline: plain RL on primitive actions (no transform).
defaults:
  - /schema_action_space@_here_
  - _self_
name: primitive
kind: primitive
