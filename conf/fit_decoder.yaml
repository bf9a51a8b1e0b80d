# python scripts/fit_decoder.py demos=PATH [decoder=favae|vae|fixed_vae|segment_library] [decoder.model.epochs=...]
defaults:
  - decoder: favae
  - _self_
demos: ???
out: null              # the decoder file; null: <out_dir>/<kind>-<demos name>-<hash of demos + settings>.pt
out_dir: artifacts/decoders
overwrite: false       # replace an existing `out` (atomically); otherwise the script refuses
log_dir: artifacts/logs
exp_name: fit_${decoder.kind}_${now:%Y%m%d-%H%M%S}
traversal_plot: auto   # latent traversal plot; auto: beside `out` (<out>_traversal.png); null: none
traversal_ladder: -1   # which ladder to sweep (-1: the top one)
traversal_unit: 0
progress: true
hydra:
  run:
    dir: artifacts/hydra/fit_decoder/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  help:
    app_name: easrl fit_decoder
    template: |
      == ${hydra.help.app_name} ==
      Fit a macro-action decoder on demonstrations (segmentation -> macro-action dataset ->
      training) and save it as one checkpoint.
      Default: the paper's [12, 8, 4] x 1000 epochs for 4-D actions (Fetch: a decoder to keep);
      train.py's quick one is decoder.model.units=[4,2,1] decoder.model.epochs=150 (which to
      use for what: docs/pipeline.md, "Which decoder to fit").

      == Config groups (pick one with group=option) ==
      decoder: ${easrl_options:decoder}

      == Options (override any key with key=value; demos is required) ==
      $CONFIG
      Examples:
        python scripts/fit_decoder.py demos=artifacts/demos/FetchPickAndPlace
        python scripts/fit_decoder.py demos=demos.npz decoder=vae decoder.model.epochs=100 out=vae.pt
