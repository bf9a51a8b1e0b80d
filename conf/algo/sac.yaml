# SAC (torchrl.objectives.SACLoss, TD(0) with gamma**k SMDP targets).
# frames_per_batch / init_random_frames / batch sizes count policy steps.
defaults:
  - /schema_sac@_here_
  - _self_
name: sac
lr: 1.0e-3
gamma: 0.95
tau: 0.05
batch_size: 256
buffer_size: 100000
memmap_buffer: false
init_random_frames: 50     # policy steps of uniform random actions first
frames_per_batch: 8
# gradient updates per unit of utd_basis: env_steps | decisions (policy steps) | transitions
# (written to the buffer). The action space picks them (conf/action_space/*.yaml): 1 per env
# step for primitive actions, 2 per decision for latent macro actions (docs/throughput.md).
utd_ratio: ${action_space.utd_ratio}
utd_basis: ${action_space.utd_basis}
actor_every: 1          # actor and alpha step on every n-th update only (TD3's policy delay; 1: SAC)
optimizer: default      # Adam implementation: default | foreach | fused
alpha_init: 0.1
hidden: [256, 256]
clip_targets: false           # clip TD targets to the return range (Fetch)
q_init: null                  # critics' initial output; -1/(1-gamma) = -20: no length bias at init (sparse)
# what the critics see of a latent action: latent | latent+macro | macro | auto
# (auto: macro on position-controlled tasks, env.position_control, i.e. Fetch; else latent)
critic_input: auto
sub_macro_samples: 8          # with critic_input macro: pieces of each executed macro added as critic data
prior: none          # skill prior: none | standard (N(0, I)) | learned (p(z|s) fitted on the demos)
target_kl: 5.0       # with a prior: alpha is tuned so that KL(pi || prior) stays near this (nats)
prior_init_steps: 0  # with a prior: fit the policy to it for this many steps before the first update (SPiRL's start)
kl_in_target: true   # the TD target carries -alpha * KL (SAC, SPiRL); false: min Q' only, the KL regularises the policy alone
demo_fraction: 0.0   # share of every gradient batch drawn from the base-task demos (easrl.agents.demo_replay; 0: off)
demo_windows: 2      # with demo_fraction: demo windows per demo step (lengths from the decoder's segments)
bc_weight: 0.0      # with demo_fraction: behaviour cloning on the demo rows in the actor's loss (easrl.agents.demo_bc; 0: off)
bc_q_filter: true   # with bc_weight: clone only where the critics score the demo's action above the policy's
bc_target: window   # with bc_weight, latent actions: window (the demo window's macro features) | steps (the demo's actions over the steps the macro runs)
demo_env: null       # the task whose demos demo replay and the learned prior use (null: env.demo_env, the decoder's)
