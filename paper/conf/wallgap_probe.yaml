# python paper/scripts/wallgap_probe.py ACTION [RUN ...] [key=value ...]
defaults:
  - script
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
action: discount                 # discount | rounds | plot
runs: []                         # run folders (rounds, plot)
labels: []                       # plot: one legend label per run (default: the folder name)
out: docs/wallgap_training_success.png   # plot: the figure
gammas: [0.99, 0.995, 0.999]     # discount: the discounts to value each behaviour at
waits: [0, 50, 100, 150, 200]    # discount: steps the expert stands still before it starts
hydra:
  help:
    app_name: paper/scripts/wallgap_probe.py
    template: |
      == ${hydra.help.app_name} ==
      The WallGap collapse probes (docs/wallgap.md).
        discount  the discounted value of slow goal paths and of pressing against the wall
        rounds    per run: training-episode success in rounds of 32 episodes, where it first
                  reaches 0.9, its minimum after that, the last quarter, the final eval
        plot      those rounds against env steps, one line per run

      python paper/scripts/wallgap_probe.py discount
      python paper/scripts/wallgap_probe.py rounds runs/RUN_A runs/RUN_B
      python paper/scripts/wallgap_probe.py plot runs/RUN_A runs/RUN_B labels=[before,after]
