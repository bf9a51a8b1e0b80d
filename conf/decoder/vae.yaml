# Plain VAE baseline over the same macro actions: one ladder of sum(units) latents, beta 1, C 0.
defaults:
  - favae
  - _self_
kind: vae
model:
  capacity: null
