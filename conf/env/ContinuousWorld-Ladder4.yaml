# ContinuousWorld search ladder, level 4 of 0-4 (docs/search_ladder.md): DownAndUp with a
# sparse reward (only the +200 goal bonus), the goal at the opposite corner
# (physics.goal_fraction=1.0) and 80 steps per episode. The decoder is fitted on the full
# DownAndUp demos.
name: ContinuousWorld-DownAndUp
max_episode_steps: 80
sparse: true
goal_conditioned: false
demo_env: ContinuousWorld-DownAndUp
physics:
  goal_fraction: 1.0
level: 4
