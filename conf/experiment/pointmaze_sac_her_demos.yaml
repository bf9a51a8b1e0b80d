# @package _global_
# PointMaze arm 3: SAC+HER given the same information as pointmaze_easrl_sac: the same 100
# expert demos replayed as half of every batch (one-step transitions with hindsight goals)
# and Q-filtered behaviour cloning toward the demos' actions (Nair et al. 2018), on
# primitive actions, 1 update per env step.
#   python scripts/train.py experiment=pointmaze_sac_her_demos                   # one run
#   python scripts/train.py -m experiment=pointmaze_sac_her_demos                # 5 seeds
defaults:
  - pointmaze_sac_her
  - _self_

algo:
  demos:
    fraction: 0.5     # half of every SAC batch: one-step transitions of the demos
    bc_weight: 1.0    # Q-filtered behaviour cloning toward the demo's action on those rows

hydra:
  sweep:
    dir: multirun/pointmaze_sac_her_demos/${now:%Y-%m-%d_%H-%M-%S}
