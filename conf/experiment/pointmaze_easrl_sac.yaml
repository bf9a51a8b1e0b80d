# @package _global_
# PointMaze arm 1 (issue 44; docs/pointmaze.md): EASRL-SAC, the Fetch preset's recipe
# (fetch_pick_and_place_prior) on PointMaze: SAC in the latent space of a FAVAE decoder
# fitted on the maze expert's 100 demos, KL to a learned skill prior, HER (copies end at
# their relabelled success), demo replay and Q-filtered behaviour cloning. The other arms:
# pointmaze_sac_her, pointmaze_sac_her_demos, pointmaze_easrl_ppo, pointmaze_ppo.
#   python scripts/train.py experiment=pointmaze_easrl_sac                       # one run
#   python scripts/train.py -m experiment=pointmaze_easrl_sac                    # 5 seeds
#   python scripts/train.py -m experiment=pointmaze_easrl_sac env=PointMaze-Large total_env_steps=1000000 eval_every=25000
defaults:
  - override /env: PointMaze-Medium
  - override /algo: sac
  - override /action_space: latent
  - override /logger: csv
  - _self_

# the decoder every latent PointMaze arm uses (the same block in pointmaze_easrl_ppo, so
# both read one cached decoder): ladders [8, 4, 2] = 14 latents x 500 epochs, ~0.2 s per
# epoch here (the paper's [12, 8, 4] x 1000: ~0.37 s; docs/pointmaze.md, "Decoder")
decoder:
  model:
    units: [8, 4, 2]
    epochs: 500

algo:
  gamma: 0.99           # expert paths take ~100 (Medium) / ~180 (Large) steps: 0.95**100 ~ 0.006
  prior:
    kind: learned       # KL to the learned skill prior p(z|s) in place of SAC's entropy
    target_kl: 6.0      # alpha is tuned toward this many nats (Fetch's 10 for 24 latents, scaled to 14)
    kl_space: pre_tanh  # the closed-form KL of the policy's pre-tanh Gaussian
    obs_clip: 5.0       # the prior reads the observation clipped to 5 demo stds
    max_alpha: 1.0      # alpha capped at 1, a guard
  critic:
    input: macro        # demo replay needs it (demo windows have no latent; auto would pick latent on forces)
    clip_targets: true  # TD targets clipped to [0, 1]: sparse 0/1, every episode (and HER copy) ends at success
    kl_in_target: false # the TD target bootstraps min Q' alone: the KL regularises the policy only
  demos:
    fraction: 0.5       # half of every SAC batch: windows cut from the maze expert's demos
    bc_weight: 1.0      # Q-filtered behaviour cloning on those demo rows, this weight
    bc_target: steps    # cloned toward the demo's own actions over the steps the macro runs

action_space:
  min_macro_length: 3   # every decision executes at least 3 decoded steps

total_env_steps: 300000 # Medium; Large: up to 1000000 with eval_every=25000 (docs/pointmaze.md, "Budget plan")
eval_every: 10000
eval_episodes: 20       # one eval env, episodes one after another (<= 600 steps each)
checkpoint_every: 10000
progress: false

hydra:
  sweep:
    dir: multirun/pointmaze_easrl_sac/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      seed: 894492,101745,828267,510316,277089
