# Baseline: z is a fixed-length chunk of raw primitive actions (chunk_length x action_dim).
defaults:
  - /schema_action_space@_here_
  - _self_
name: raw_chunk
kind: raw_chunk
chunk_length: 4
latent_low: -1.0
latent_high: 1.0
reward_mode: discounted
