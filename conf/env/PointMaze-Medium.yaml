# gymnasium-robotics PointMaze_Medium-v3 (MuJoCo, D4RL's maze2d-medium), goal-conditioned:
# sparse reward 1 within 0.45 m of the goal, else 0; the episode ends at the goal
# (continuing_task=false), otherwise it is truncated at 600 steps. Random start/goal cells.
name: PointMaze-Medium
max_episode_steps: 600
sparse: true
goal_conditioned: true
# its own scripted expert (grid planner + PD control) demonstrates the task
demo_env: PointMaze-Medium
# actions are forces on the ball, not displacements
position_control: false
