# python scripts/benchmark.py SUITE [quick=true] [SUITE.option=value ...]
# Each suite compares against a baseline in the same run and prints ratios; it writes no file
# unless an option asks for one (json=, figures=): no Hydra run folder, no log file.
defaults:
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_
suite: all          # env | transform | sac | segmentation | training | profile | all (the first three)
quick: false        # a short smoke run of the suite (seconds to a minute)
threads: 1          # torch threads

env:                # ContinuousWorld steps/s at several batch sizes, against FetchReach GymEnv
  variant: DownAndUp
  sizes: [1, 64, 1024]   # numbers of worlds N
  chunk: 20              # step_chunk length
  fetch: true            # also time FetchReach-v4 (GymEnv and raw gymnasium)
  experts: false         # also print the scripted experts' success rates
  episodes: 100          # episodes per expert
  seed: 0                # seed of the expert episodes
  json: null             # also write the rows to this JSON file

transform:          # LatentActionTransform against raw gymnasium, GymEnv and MultiAction
  chunk: 10              # chunk length
  fetch_steps: 3000      # primitive steps per timing (one env)
  parallel_steps: 1000   # primitive steps per timing (ParallelEnv of 2)
  cw_outer: 40           # macro steps per timing (ContinuousWorld)
  repeats: 3             # timings per entry (the best is kept)
  parallel: true         # time a ParallelEnv of 2 FetchReach workers
  cw: true               # time ContinuousWorld at N=64 and N=1024

sac:                # one SAC update per critic input, against the plain latent critic
  decoder: null          # a saved decoder (.pt); null: an untrained FAVAE of the default size
  batch: 256
  updates: 40

segmentation:       # Algorithm 1's cuts against the experts' phase switches: paper rule vs ours
  demos: null            # demos per set (null: 100, or 30 with quick=true)
  seed: 0
  sets: null             # demo sets (null: all), e.g. [RobotHand, FetchPickAndPlace]
  figures: null          # write segmentation_<set>.png into this folder
  json: null             # write the scores to this JSON file
  markdown: false        # print a Markdown table too

training:           # a whole run's cost: EASRL-SAC's Fetch preset vs SAC+HER with the same demos
  experiment: fetch_pick_and_place_prior            # the latent arm, as configured (prior, demo replay, BC)
  primitive_experiment: fetch_pick_and_place_demos  # the primitive arm: SAC+HER + the same demos + Q-filtered BC
  env: FetchPickAndPlace
  env_steps: 3000        # env steps timed per arm, after its random warm-up
  run_env_steps: 200000  # the whole run the window is scaled to
  # the latent policy's mean executed macro over a whole run: the preset's recorded 200k runs
  # executed 4.10, 3.86, 4.88 and 4.69 env steps per decision (paper/results/fetch_pick_and_place)
  run_macro_length: 4.38
  seed: 0
  eval_episodes: 1       # the final evaluation is not timed; keep it short
  overrides: []          # more training overrides for both arms, e.g. "['algo.lr=3e-4']" (quoted)
  latent_overrides: []   # overrides for the EASRL-SAC arm only, e.g. "['algo.schedule.utd_ratio=1']"
  primitive_overrides: []  # overrides for the SAC+HER arm only
  latent_variants: []    # more EASRL-SAC arms, one list of overrides each, e.g. "[['algo.critic.decode_horizon=null']]"

profile:            # one SAC update of the preset under torch.profiler, against batch sampling alone
  experiment: fetch_pick_and_place_prior  # prior + demo replay + Q-filtered BC, as configured
  primitive_experiment: fetch_pick_and_place_demos  # the baseline: SAC+HER with the same demos
  env: FetchPickAndPlace
  seed: 0
  replay: 2000           # transitions of random latents collected before timing
  updates: 20            # updates timed per round (and profiled)
  rounds: 5              # rounds of timing; the variants (whole decode, own-pass BC) alternate within each
  rows: 25               # operators shown, by self CPU time
  overrides: []          # more training overrides, e.g. "['action_space=primitive']" (quoted)

hydra:
  job:
    chdir: false
  run:
    dir: .
  output_subdir: null
  help:
    app_name: easrl benchmark
    template: |
      == ${hydra.help.app_name} ==
      Benchmarks that compare against a baseline in the same run and print ratios.

        python scripts/benchmark.py env [quick=true]        # ContinuousWorld N=1/64/1024 vs FetchReach
        python scripts/benchmark.py transform [quick=true]  # transform vs raw gym, GymEnv, MultiAction
        python scripts/benchmark.py sac                     # SAC update cost per critic input
        python scripts/benchmark.py segmentation            # Algorithm 1 vs the experts' switches
        python scripts/benchmark.py training                # EASRL-SAC vs SAC+HER env steps/s on Fetch
        python scripts/benchmark.py profile                 # where a preset's SAC update spends its time
        python scripts/benchmark.py all [quick=true]

      A bare first word is the suite (the same as suite=WORD).
      == Options (override any with key=value) ==
      $CONFIG
