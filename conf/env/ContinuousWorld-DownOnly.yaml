# ContinuousWorld DownOnly: batched torch point mass; reward -|p - g| per step, +200 at the goal.
name: ContinuousWorld-DownOnly
max_episode_steps: 400
sparse: false
goal_conditioned: false
demo_env: ContinuousWorld-DownOnly
