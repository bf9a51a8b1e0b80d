# @package _global_
# Experiment 6 (docs/results.md): Fetch. A FAVAE decoder fitted on scripted pick-and-place
# demos (env.demo_env=FetchPickAndPlace, every Fetch env's default) drives EASRL-SAC (with
# macro-level HER) on FetchReach, FetchPush and FetchPickAndPlace (sparse -1/0 reward),
# against primitive SAC + HER. Measure: env steps to 0.8 eval success within 200k env steps.
#
# Full run (the paper's 10 seeds, 3 tasks x 2 = 60 runs; slow on CPU: MuJoCo + SAC updates):
#   python scripts/train.py -m experiment=paper_fetch
# 5-seed run (where CPU time forces it):
#   python scripts/train.py -m experiment=paper_fetch seed=894492,101745,828267,782861,412907
# Then: python paper/scripts/report.py collect paper_fetch multirun/paper_fetch/<date>
defaults:
  - override /env: FetchReach
  - override /algo: sac
  - override /logger: csv
  - _self_

# The FAVAE: the paper's RobotHand size, ladders [12, 8, 4], fitted for conf/decoder/favae.yaml's
# 1000 epochs (config.yaml's quick-run default is [4, 2, 1] x 150; the paper trained 10000).
# Why this size: the decoder-ceiling table of docs/results.md, experiment 6.
decoder:
  model:
    units: [12, 8, 4]
    epochs: 1000

# the update schedule its results were measured with: 1 per env step for both arms
algo:
  schedule:
    utd_basis: env_steps
    utd_ratio: 1

total_env_steps: 200000
eval_every: 5000
eval_episodes: 20
checkpoint_every: 50000
progress: false

hydra:
  sweep:
    dir: multirun/paper_fetch/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      env: FetchReach,FetchPush,FetchPickAndPlace
      action_space: latent,primitive
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
