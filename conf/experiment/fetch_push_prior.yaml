# @package _global_
# EASRL-SAC of the Fetch preset (fetch_pick_and_place_prior) on FetchPush: the transfer arm of
# experiment 9. Decoder, learned prior and replayed demos all come from FetchPickAndPlace
# (env.demo_env; the cached pick-and-place decoder and prior are reused); RL on FetchPush.
# The same config as `experiment=fetch_pick_and_place_prior env=FetchPush`.
#   python scripts/train.py experiment=fetch_push_prior                 # one run (learned prior)
#   python scripts/train.py -m experiment=fetch_push_prior              # none, standard, learned x 3 seeds
defaults:
  - fetch_pick_and_place_prior
  - override /env: FetchPush
  - _self_

hydra:
  sweep:
    dir: multirun/fetch_push_prior/${now:%Y-%m-%d_%H-%M-%S}
