# python paper/scripts/decoder_ceiling.py DECODER.pt [key=value ...]
defaults:
  - script
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
decoder: null      # a decoder checkpoint with an encoder (FAVAE, VAE)
env: [FetchReach, FetchPush, FetchPickAndPlace]
chunks: [phase, 10, 5]            # where plans end: phase (the expert's phase change) or a length
through: [raw, encoded, fitted]   # how plans are executed
episodes: 20       # episodes per row
seed: 1000         # episode i resets with seed + i (the demos come from one stream seeded 0)
latent_bound: 3.0  # latents are clamped to [-B, B] (action_space.latent_high)
out: null          # a decoder_ceiling.json to add this decoder's rows to
progress: true
hydra:
  help:
    app_name: paper/scripts/decoder_ceiling.py
    template: |
      == ${hydra.help.app_name} ==
      Decoder ceiling: the scripted Fetch expert acting through a decoder's macro actions.
      At each decision point the expert plans its next macro action in a copy of the
      simulator; the plan is executed as is (raw), through its encoded latent (encoded), or
      through the latent that best reproduces it (fitted: the decoder's expressive ceiling
      for any latent policy). Prints a Markdown table and the decoder's commandable action
      range; out=PATH adds them to a record that paper/scripts/report.py render shows.

      python paper/scripts/decoder_ceiling.py artifacts/decoders/favae-FetchPickAndPlace-<key>.pt
      python paper/scripts/decoder_ceiling.py DECODER.pt env=[FetchPickAndPlace] \
          'chunks=[phase,5]' through=[fitted] episodes=20 progress=false \
          out=paper/results/paper_fetch/decoder_ceiling.json

      A bare word is the `decoder`.

      == Options (key=value) ==
      $CONFIG
