# @package _global_
# SAC+HER with the pick-and-place demos (fetch_pick_and_place_demos) on FetchPush: the
# primitive demos arm of the transfer setting. The 100 FetchPickAndPlace demos fill half of
# every batch, their rewards recomputed with FetchPush's reward (and hindsight goals), and
# Q-filtered BC clones their actions; RL on FetchPush.
# The same config as `experiment=fetch_pick_and_place_demos env=FetchPush`.
#   python scripts/train.py experiment=fetch_push_demos                 # one run
#   python scripts/train.py -m experiment=fetch_push_demos              # 3 seeds
defaults:
  - fetch_pick_and_place_demos
  - override /env: FetchPush
  - _self_

hydra:
  sweep:
    dir: multirun/fetch_push_demos/${now:%Y-%m-%d_%H-%M-%S}
