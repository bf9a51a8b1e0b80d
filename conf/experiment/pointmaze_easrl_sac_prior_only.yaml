# @package _global_
# PointMaze, an optional sixth arm: EASRL-SAC with the learned skill prior and HER but no
# demo replay and no behaviour cloning (the demos only train the decoder and the prior), so
# the latent critic (critic.input: auto -> latent on forces). It separates what search in the
# latent space does from what cloning the demos does: in the short runs (docs/pointmaze.md)
# pointmaze_easrl_sac and pointmaze_sac_her_demos already reached 0.76 / 0.52 success (50
# episodes) after 5,000 env steps, this arm and pointmaze_sac_her 0.00.
#   python scripts/train.py experiment=pointmaze_easrl_sac_prior_only           # one run
#   python scripts/train.py -m experiment=pointmaze_easrl_sac_prior_only        # 5 seeds
defaults:
  - pointmaze_easrl_sac
  - _self_

algo:
  critic:
    input: auto         # -> latent (forces; no demo windows to score by their macro)
  demos:
    fraction: 0.0
    bc_weight: 0.0
    bc_target: window

hydra:
  sweep:
    dir: multirun/pointmaze_easrl_sac_prior_only/${now:%Y-%m-%d_%H-%M-%S}
