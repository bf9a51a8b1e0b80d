# @package _global_
# A one-minute end-to-end check: tiny demos, decoder and budget (python scripts/train.py experiment=smoke)
demos:
  n_episodes: 10
decoder:
  model:
    epochs: 10
total_env_steps: 400
eval_every: 0
eval_episodes: 5
checkpoint_every: 200
