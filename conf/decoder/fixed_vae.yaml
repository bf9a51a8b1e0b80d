# SPiRL-style fixed-length skill VAE: windows of `window` steps, no segmentation, always
# executes the full window. One ladder of sum(units) latents, beta 1.
defaults:
  - favae
  - _self_
kind: fixed_vae
window: 10
stride: null           # null: window // 2
model:
  capacity: null
