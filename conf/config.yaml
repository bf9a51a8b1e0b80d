# python scripts/train.py [env=FetchReach] [algo=sac|ppo] [action_space=latent|primitive|...]
# Schema: easrl.config.TrainConfig (typos and wrong types fail at start).
defaults:
  - base_config
  - env: FetchReach
  - algo: sac
  - decoder: favae
  - action_space: latent
  - logger: wandb
  - _self_
  - optional experiment: null

seed: 0
total_env_steps: 4000      # primitive env steps (the last collector batch is cut where it is reached)
eval_every: 1000           # primitive env steps between evaluations (0: only at the end)
eval_episodes: 20
checkpoint_every: 1000     # primitive env steps between checkpoints (0: only at the end)
resume: null               # PATH (run folder or checkpoint.pt); null resumes the run folder; false never
her: null                  # hindsight relabelling: null = on for goal-conditioned envs (Fetch)
her_k: 4
artifacts_dir: ${oc.env:EASRL_ARTIFACTS,artifacts}
device: cpu
progress: true   # tqdm bars; false (the sweep presets): one status line per evaluation instead
threads: 1
plot: true

demos:
  n_episodes: 100
  seed: 0

# the quick first-run decoder: 150 FAVAE epochs (conf/decoder/favae.yaml's own default is 1000,
# the paper's 10000) and ladders [4, 2, 1] = 7 latent units (the paper's ContinuousWorld size);
# docs/fetch.md compares it with the RobotHand size [12, 8, 4].
decoder:
  model:
    epochs: 150
    units: [4, 2, 1]

hydra:
  job:
    chdir: false
  run:
    dir: runs/${env.name}/${algo.name}-${action_space.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}-${env.name}-${algo.name}-${action_space.name}-seed${seed}
  help:
    app_name: easrl train
    header: |
      == ${hydra.help.app_name} ==
      Train a policy in the latent space of learned macro actions (EASRL), or a baseline.
      On first use it builds the decoder it needs (demos -> segmentation -> FAVAE) and
      caches it under artifacts/ (keyed by its config).
    footer: |
      Examples:
        python scripts/train.py env=FetchReach                       # latent SAC + HER
        python scripts/train.py env=FetchReach action_space=primitive # SAC + HER baseline
        python scripts/train.py env=ContinuousWorld-DownOnly algo=ppo total_env_steps=200000
        python scripts/train.py -m env=ContinuousWorld-DownOnly algo=ppo,sac seed=0,1,2
        python scripts/train.py -m hydra/launcher=local_parallel seed=0,1
        python scripts/train.py -m hydra/launcher=slurm hydra.launcher.partition=gpu seed=0,1,2
        python scripts/train.py resume=runs/FetchReach/sac-latent/<date>  # continue a run
        python scripts/train.py logger=wandb logger.mode=online        # sync to wandb
      Main options: seed, total_env_steps, eval_every, eval_episodes, checkpoint_every,
      resume, her, her_k, algo.lr, algo.gamma, algo.critic.input (auto|latent|latent+macro|
      macro), algo.prior.kind (none|standard|learned), algo.demos.fraction, action_space.smdp, decoder.model.epochs,
      demos.n_episodes. Every key is typed; see easrl/config.py.
      Use --cfg job to print the composed config.
    template: |
      ${hydra.help.header}
      == Config groups (pick one with group=option) ==
      $APP_CONFIG_GROUPS
      hydra/launcher (with -m): ${easrl_options:hydra/launcher}

      == Composed config (override any key with key=value) ==
      $CONFIG
      ${hydra.help.footer}
