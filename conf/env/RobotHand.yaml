# RobotHand: batched kinematic hand (x_vel, y_vel, rotation, grasp) that carries a rod to a
# basket; reward -(remaining path) per step, +200 on success. Its expert's demos ramp smoothly
# (proportional velocity control), the hard case for segmentation.
name: RobotHand
max_episode_steps: 500
sparse: false
goal_conditioned: false
demo_env: RobotHand
