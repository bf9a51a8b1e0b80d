# PPO (torchrl.objectives.ClipPPOLoss + GAE with gamma**k SMDP discounting), the paper's choice.
defaults:
  - /schema_ppo@_here_
  - _self_
name: ppo
lr: 3.0e-4
gamma: 0.99
lmbda: 0.95
clip_epsilon: 0.2
entropy_coef: 1.0e-3
frames_per_batch: 512
epochs: 4
minibatch_size: 128
hidden: [64, 64]
prior: none            # skill prior: none | standard (N(0, I)) | learned (p(z|s) fitted on the demos)
prior_coef: 0.01       # with a prior: weight of the KL(pi || prior) penalty (replaces entropy_coef)
