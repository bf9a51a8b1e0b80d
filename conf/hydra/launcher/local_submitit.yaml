# submitit's local executor (same code path as SLURM, on this machine): tests the SLURM setup.
defaults:
  - submitit_local
timeout_min: 60
cpus_per_task: 1
