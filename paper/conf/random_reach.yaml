# python paper/scripts/random_reach.py [key=value ...]
defaults:
  - script
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
worlds: 1000                     # first episodes per level and action space
spaces: [primitive, latent]      # action spaces (conf/action_space) to draw random actions in
hydra:
  help:
    app_name: paper/scripts/random_reach.py
    template: |
      == ${hydra.help.app_name} ==
      How often an untrained policy reaches each search-ladder level's goal in its first
      episode: uniform random primitive actions, and latents drawn as the initial latent
      policy draws them (z = high * tanh(N(0, I))) through the level's decoder.

      python paper/scripts/random_reach.py
      python paper/scripts/random_reach.py worlds=200 spaces=[primitive,latent,raw_chunk]

      == Options (key=value) ==
      $CONFIG
