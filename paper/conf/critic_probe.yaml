# python paper/scripts/critic_probe.py RUN [key=value ...]
defaults:
  - script
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
run: null          # a SAC run folder or its checkpoint.pt (algo.critic_input=macro)
states: 256        # latest replayed states to average over
lengths: [1, 2, 4, 8, 15, 25]  # executed macro lengths k to score
json: false        # print JSON instead of a table
out: null          # a macro_length_probes.json to add the result to
hydra:
  help:
    app_name: paper/scripts/critic_probe.py
    template: |
      == ${hydra.help.app_name} ==
      How a trained EASRL-SAC macro critic scores macro length: the critics' min Q for a
      macro action of each length with zero summed actions, averaged over the run's latest
      replayed states. A profile that falls with length, or sits above the task's return
      bound (0 for sparse Fetch), drives the policy to short macros. Needs a run with
      algo.critic_input=macro (the Fetch preset's critic).

      python paper/scripts/critic_probe.py runs/FetchPickAndPlace/sac-latent/<date>
      python paper/scripts/critic_probe.py RUN states=1024 'lengths=[1,5,25]' json=true
      python paper/scripts/critic_probe.py RUN out=paper/results/paper_fetch/macro_length_probes.json

      A bare word is the `run`.

      == Options (key=value) ==
      $CONFIG
