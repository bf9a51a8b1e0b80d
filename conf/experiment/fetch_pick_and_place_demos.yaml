# @package _global_
# SAC+HER given the same information as the Fetch preset (fetch_pick_and_place_prior): the
# same 100 pick-and-place demos replayed as half of every batch, and Q-filtered behaviour
# cloning toward the demos' actions (the recipe of Nair et al. 2018, "Overcoming Exploration
# in Reinforcement Learning with Demonstrations"), on primitive actions, 1 update per env step.
#   python scripts/train.py experiment=fetch_pick_and_place_demos                # one run
#   python scripts/train.py -m experiment=fetch_pick_and_place_demos             # 3 seeds
#   python scripts/train.py experiment=fetch_pick_and_place_demos env=FetchPush  # transfer task
defaults:
  - fetch_pick_and_place_her
  - _self_

algo:
  demos:
    fraction: 0.5     # half of every SAC batch: one-step transitions of the demos
    bc_weight: 1.0    # Q-filtered behaviour cloning toward the demo's action on those rows

hydra:
  sweep:
    dir: multirun/fetch_pick_and_place_demos/${now:%Y-%m-%d_%H-%M-%S}
