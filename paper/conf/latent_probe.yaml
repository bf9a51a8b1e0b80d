# python paper/scripts/latent_probe.py RUN [key=value ...]
defaults:
  - script
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
run: null          # a SAC run folder (on a learned decoder) or its checkpoint.pt
states: 1024       # latest replayed states to run the policy on
units: 6           # length units to list, the one that moves the length most first
samples: 1000      # prior draws per unit value
values: null       # unit values to score, e.g. [-3,0,3] (default: the box's low end, 0, high end)
json: false        # print JSON instead of a table
out: null          # a macro_length_probes.json to add the result to
hydra:
  help:
    app_name: paper/scripts/latent_probe.py
    template: |
      == ${hydra.help.app_name} ==
      Which latent units set the macro length, and where a trained policy puts them: for
      the units that move the decoded length most, the mean length with the unit at the
      box's low end, 0 and high end (the others from the prior N(0, 1)), the deterministic
      policy's mean value of the unit in the run's latest replayed states and how often it
      sits near the box's edge; then the decoded length of the policy's latents against the
      prior's. Needs a SAC run on a learned decoder (action_space=latent, vae or fixed_vae).

      python paper/scripts/latent_probe.py runs/FetchPickAndPlace/sac-latent/<date>
      python paper/scripts/latent_probe.py RUN units=2 samples=200 json=true
      python paper/scripts/latent_probe.py RUN out=paper/results/paper_fetch/macro_length_probes.json

      A bare word is the `run`.

      == Options (key=value) ==
      $CONFIG
