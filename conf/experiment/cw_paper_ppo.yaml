# @package _global_
# The paper's setting on ContinuousWorld: PPO (lr 1e-4) in the FAVAE latent space, ladders [4, 2, 1].
# python scripts/train.py experiment=cw_paper_ppo env=ContinuousWorld-DownOnly [seed=894492]
defaults:
  - override /env: ContinuousWorld-DownOnly
  - override /algo: ppo
  - override /action_space: latent
env:
  num_envs: 16
algo:
  lr: 1.0e-4
  frames_per_batch: 1024
decoder:
  model:
    units: [4, 2, 1]
total_env_steps: 500000
eval_every: 50000
checkpoint_every: 50000
