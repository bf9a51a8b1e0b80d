# python paper/scripts/report.py render | collect EXPERIMENT RUN_FOLDER... [key=value ...]
#                                | migrate EXPERIMENT
defaults:
  - script
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
action: null       # collect (run folders -> results/<experiment>/), render (results/ -> docs/)
                   # or migrate (results/<experiment>/runs.csv -> today's columns, arm backfilled)
experiment: null   # collect, migrate: the experiment (paper_search, paper_transfer, paper_beta, ...)
runs: []           # collect: sweep folders (or single run folders) holding the runs
command: null      # collect: the commands that made the runs (default: each sweep's multirun.yaml)
note: ""           # collect: shown with the experiment's table (budget caveats, ...)
hardware: null     # collect: default this machine
where: null        # collect: keep runs whose config values match, {dotted.key: value|other}
append: false      # collect: add the runs to those collected (their folders may be gone)
results: paper/results  # the result files: collect writes them, render reads them
docs: docs         # render: where results.md, its PNGs and the README section go
hydra:
  help:
    app_name: paper/scripts/report.py
    template: |
      == ${hydra.help.app_name} ==
      Collect finished training runs into the small result files of an experiment, and
      render docs/results.md (mean ± 95% t CI over seeds, the paper's finding next to ours,
      curves) and docs/results_readme_section.md from them.

      python paper/scripts/report.py render
      python paper/scripts/report.py collect paper_smdp multirun/paper_smdp/<date>
      python paper/scripts/report.py collect paper_fetch multirun/paper_fetch/<date> append=true
      python paper/scripts/report.py migrate fetch_pick_and_place
      python paper/scripts/report.py action=collect experiment=paper_search \
          'runs=[multirun/paper_smdp/<date>,multirun/paper_search/<date>]' \
          'where={action_space.smdp: True}' "note='reduced budget, 2 shared cores'"

      The first bare word is `action`; after `collect`, the next is `experiment` and the
      rest are `runs`. A value with commas, brackets or ';' is quoted inside the argument:
      "note='a, b'".

      == Options (key=value) ==
      $CONFIG
