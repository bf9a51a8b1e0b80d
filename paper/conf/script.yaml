# Shared by the paper scripts' configs: Hydra writes nothing (no output folder, no log files)
# and leaves the working directory alone. Each script's config includes it in its defaults.
hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
