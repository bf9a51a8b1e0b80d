# python scripts/collect_demos.py                      (100 FetchPickAndPlace demos)
# python scripts/collect_demos.py env=ContinuousWorld-DownOnly n_episodes=100
# python scripts/collect_demos.py env=PointMaze-Medium n_episodes=100
# python scripts/collect_demos.py noise=0.1 out=artifacts/demos/pnp_noisy overwrite=true
defaults:
  - env: FetchPickAndPlace
  - _self_
n_episodes: 100
seed: 190312           # the paper's segmentation seed; seeds the env and the expert's noise
noise: 0.0             # std of Gaussian noise on the expert's actions (Fetch: its motion channels only)
num_envs: null         # worlds run at once; null: all episodes at once for ContinuousWorld, 1 for Fetch and PointMaze
out: artifacts/demos/${env.name}   # folder written by DemoDataset.save (relative to the launch dir)
overwrite: false       # replace an existing dataset at `out` (atomically)
progress: true
hydra:
  run:
    dir: artifacts/hydra/collect_demos/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  help:
    app_name: easrl collect_demos
    template: |
      == ${hydra.help.app_name} ==
      Record scripted-expert demonstrations of the base task (stage 0 of the pipeline) into
      a dataset folder at `out`.

      == Config groups (pick one with group=option) ==
      env: ${easrl_options:env}

      == Options (override any key with key=value) ==
      $CONFIG
      Examples:
        python scripts/collect_demos.py                                # 100 FetchPickAndPlace demos
        python scripts/collect_demos.py env=ContinuousWorld-DownOnly   # 100 DownOnly demos, batched
        python scripts/collect_demos.py n_episodes=20 noise=0.1 out=artifacts/demos/pnp_noisy
