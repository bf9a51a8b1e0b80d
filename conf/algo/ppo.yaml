# PPO (torchrl.objectives.ClipPPOLoss + GAE with gamma**k SMDP discounting), the paper's choice;
# schema easrl.config.PPOConfig. A skill prior: algo.prior.kind=none|standard|learned,
# algo.prior.coef (the KL weight that replaces entropy_coef).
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
