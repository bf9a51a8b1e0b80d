# @package _global_
# Plain SAC+HER (fetch_pick_and_place_her) on FetchPush: the transfer setting's baseline, no
# demos, no decoder. The same config as `experiment=fetch_pick_and_place_her env=FetchPush`.
#   python scripts/train.py experiment=fetch_push_her                   # one run
#   python scripts/train.py -m experiment=fetch_push_her                # 3 seeds
defaults:
  - fetch_pick_and_place_her
  - override /env: FetchPush
  - _self_

hydra:
  sweep:
    dir: multirun/fetch_push_her/${now:%Y-%m-%d_%H-%M-%S}
