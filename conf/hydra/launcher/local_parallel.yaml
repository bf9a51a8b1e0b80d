# Local parallel runs through joblib (one process per job): -m hydra/launcher=local_parallel
defaults:
  - joblib
n_jobs: 2
