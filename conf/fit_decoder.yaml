# python scripts/fit_decoder.py demos=PATH [decoder=favae|vae|fixed_vae|segment_library] [decoder.model.epochs=...]
defaults:
  - decoder: favae
  - _self_
demos: ???
out: artifacts/decoders/${decoder.kind}.pt
log_dir: artifacts/logs
exp_name: fit_${decoder.kind}_${now:%Y%m%d-%H%M%S}
traversal_plot: artifacts/decoders/${decoder.kind}_traversal.png
traversal_ladder: -1   # which ladder to sweep (-1: the top one)
traversal_unit: 0
progress: true
hydra:
  run:
    dir: artifacts/hydra/fit_decoder/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
