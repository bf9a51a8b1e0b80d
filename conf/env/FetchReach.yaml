# gymnasium-robotics FetchReach-v4 (MuJoCo), sparse reward -1/0, goal-conditioned.
name: FetchReach
max_episode_steps: 50
sparse: true
goal_conditioned: true
# the base task whose demonstrations train the decoder (paper: one base task, many targets)
demo_env: FetchPickAndPlace
# actions command gripper displacements (mocap): a macro's summed actions say where it goes
position_control: true
