# python paper/scripts/failure_probe.py RUN [key=value ...]
defaults:
  - script
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
run: null          # a FetchPush / FetchPickAndPlace run folder or its checkpoint.pt
episodes: 100      # evaluation episodes to sort
policy: actor      # actor (the trained policy's mode) | prior_mean (the skill prior's mean)
seed: 12345        # their seed (scripts/evaluate.py's default, so the success rates agree)
progress: true     # a progress bar over the episodes
json: false        # print JSON instead of a table
out: null          # a macro_length_probes.json to add the result to
hydra:
  help:
    app_name: paper/scripts/failure_probe.py
    template: |
      == ${hydra.help.app_name} ==
      How a trained Fetch object-task policy fails: runs deterministic evaluation
      episodes from the run's checkpoint and sorts each, first match wins, into success
      (object within 5 cm of the goal at the end), left the goal (within 5 cm at some
      step, outside at the end), untouched (the object never moved 1 cm), lifted elsewhere
      (lifted 2 cm or more, never near the goal) and pushed not lifted; with the success
      rate for goals in the air and on the table and each outcome's macro length. Any
      algorithm or action space; FetchPush and FetchPickAndPlace only (their achieved
      goal is the object). policy=prior_mean plays the run's skill prior's mean through
      its decoder instead: what the demos' skills do without the goal.

      python paper/scripts/failure_probe.py multirun/fetch_pick_and_place/demo_replay/<run>
      python paper/scripts/failure_probe.py RUN episodes=200 json=true
      python paper/scripts/failure_probe.py RUN out=paper/results/fetch_pick_and_place/macro_length_probes.json

      A bare word is the `run`.

      == Options (key=value) ==
      $CONFIG
