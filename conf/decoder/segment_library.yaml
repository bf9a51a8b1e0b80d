# Memorised demo segments (no interpolation): z = one score per stored segment, argmax picks it.
defaults:
  - favae
  - _self_
kind: segment_library
max_segments: 64       # farthest-point subset of the segments (null: keep all)
