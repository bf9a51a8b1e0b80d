# gymnasium-robotics PointMaze_Large-v3 (MuJoCo, D4RL's maze2d-large), goal-conditioned:
# sparse reward 1 within 0.45 m of the goal, else 0; the episode ends at the goal
# (continuing_task=false), otherwise it is truncated at 800 steps. Random start/goal cells.
name: PointMaze-Large
max_episode_steps: 800
sparse: true
goal_conditioned: true
# its own scripted expert (grid planner + PD control) demonstrates the task
demo_env: PointMaze-Large
# actions are forces on the ball, not displacements
position_control: false
