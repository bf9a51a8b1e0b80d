# python scripts/evaluate.py run=runs/FetchReach/sac-latent/<date> [episodes=50] [seed=12345]
# Evaluates a trained run from its checkpoint; writes nothing, prints the result as JSON.
defaults:
  - override hydra/job_logging: none
  - _self_
run: ???          # a run folder or its checkpoint.pt (relative to where you launch)
episodes: 50      # deterministic episodes (the policy's mode); at least 1
seed: 12345       # seeds the evaluation env (the run's own evaluations use seed + 10000)
threads: 1        # torch CPU threads
progress: true    # an episode progress bar on stderr
hydra:
  job:
    chdir: false
  run:
    dir: .
  output_subdir: null
  help:
    app_name: easrl evaluate
    header: |
      == ${hydra.help.app_name} ==
      Evaluate a trained run: rebuild it from its checkpoint (config, decoder, weights) and
      run deterministic, seeded episodes of its policy. Prints success rate, return and
      macro-action length as JSON (stdout); writes no file.
    footer: |
      run        a run folder (as scripts/train.py writes it) or its checkpoint.pt
      episodes   how many episodes (at least 1); the policy acts by its mode (no sampling)
      seed       seeds the evaluation env (the run's own evaluations used its seed + 10000)
      threads    torch CPU threads; progress: an episode progress bar on stderr
      Examples:
        python scripts/evaluate.py run=runs/FetchReach/sac-latent/<date>
        python scripts/evaluate.py run=runs/FetchReach/sac-latent/<date> episodes=100 seed=1
        python scripts/evaluate.py run=runs/FetchReach/sac-latent/<date>/checkpoint.pt
    template: |
      ${hydra.help.header}
      == Options (key=value) ==
      $CONFIG
      ${hydra.help.footer}
