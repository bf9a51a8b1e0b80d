# SAC (torchrl.objectives.SACLoss, TD(0) with gamma**k SMDP targets); schema easrl.config.SACConfig.
# frames_per_batch / batch sizes count policy steps. The research switches live in four groups
# with their defaults in the schema (set them in a preset or on the command line):
#   algo.schedule.*  warm-up, updates per env step / decision, actor delay, Adam implementation
#   algo.critic.*    what the critics see (input: auto | latent | latent+macro | macro), target clip
#   algo.prior.*     skill prior (kind: none | standard | learned), target KL, KL space
#   algo.demos.*     demo replay share, Q-filtered behaviour cloning
defaults:
  - /schema_sac@_here_
  - _self_
name: sac
lr: 1.0e-3
gamma: 0.95
tau: 0.05
batch_size: 256
buffer_size: 100000
frames_per_batch: 8
alpha_init: 0.1
hidden: [256, 256]
schedule:
  # the action space picks the update ratio (conf/action_space/*.yaml): 1 per env step for
  # primitive actions, 2 per decision for latent macro actions
  utd_ratio: ${action_space.utd_ratio}
  utd_basis: ${action_space.utd_basis}
critic:
  # the critics decode a latent only as deep as its macro runs (the same features and
  # gradients, fewer steps computed; null: always L_max steps; docs/throughput.md)
  decode_horizon: 16
demos:
  # behaviour cloning (when algo.demos.bc_weight > 0) reuses the actor loss's policy pass and
  # decode instead of its own (the same loss, fewer calls; false: its own pass)
  bc_fused: true
