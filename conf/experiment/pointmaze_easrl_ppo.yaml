# @package _global_
# PointMaze arm 4: EASRL-PPO, the paper's on-policy learner in the same latent space as
# pointmaze_easrl_sac (the same decoder block: one cached decoder), its entropy bonus
# replaced by a KL penalty to the learned skill prior (algo.prior.coef). PPO has no replay:
# no HER, no demo replay, no behaviour cloning.
#   python scripts/train.py experiment=pointmaze_easrl_ppo                       # one run
#   python scripts/train.py -m experiment=pointmaze_easrl_ppo                    # 5 seeds
defaults:
  - override /env: PointMaze-Medium
  - override /algo: ppo
  - override /action_space: latent
  - override /logger: csv
  - _self_

decoder:                # keep equal to pointmaze_easrl_sac's
  model:
    units: [8, 4, 2]
    epochs: 500

env:
  num_envs: 8           # 8 mazes stepped one after another (a SerialEnv)

algo:
  gamma: 0.99
  frames_per_batch: 1024 # policy steps (decisions) per PPO batch, all envs together
  prior:
    kind: learned       # KL(pi || p(z|s)) penalty in place of the entropy bonus
    coef: 0.01

action_space:
  min_macro_length: 3   # as pointmaze_easrl_sac

total_env_steps: 300000 # Medium; Large: up to 1000000 with eval_every=25000
eval_every: 10000
eval_episodes: 20
checkpoint_every: 10000
progress: false

hydra:
  sweep:
    dir: multirun/pointmaze_easrl_ppo/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      seed: 894492,101745,828267,510316,277089
