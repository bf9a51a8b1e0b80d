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
# paper/scripts/decoder_ceiling.py (docs/results.md, experiment 6): with the latent that best
# reproduces each of the scripted expert's macro actions, FetchPickAndPlace is solved in
# 1.00 of 20 episodes with [12, 8, 4] x 1000, 0.60-0.75 with [4, 2, 1] x 1000 and
# 0.10-0.15 with [4, 2, 1] x 150 (no latent in the box commands more than about +-0.25 on
# the x channel). Earlier runs used [4, 2, 1] x 150; the report keeps each decoder apart.
decoder:
  model:
    units: [12, 8, 4]
    epochs: 1000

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
