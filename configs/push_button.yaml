# The paper end to end, in simulation: the imitation CNN learns to find the hand and the gripper,
# the synthetic human demonstrates (down, left to right, onto the button and pressing it), and
# the arm learns with Heuristic DDPG (a_t = mu(s_t) + H_t) to move as the hand did.
#   build/bin/mimic run configs/push_button.yaml        (PIPELINE=configs/push_button.yaml scripts/demo)
#
# One camera sees two coordinates, so the arm is given two joints to imitate with: the base yaw
# and the shoulder pitch (the elbow and wrist are held). Every image point then names one arm
# pose, and the button lies on the surface the tool sweeps: following the hand's image path to
# its end presses the button. (With all six joints, configs/push_button_6dof.yaml, the depth
# along the line of sight is free and the arm can hover over the button.) The tool point is the
# gripper's palm face (tool_offset), where it touches the button; the arm starts where the
# hand's path starts.
name: push_button
seed: 1
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params:
      urdf: urdf/mimic_arm.urdf
      joints: [shoulder_yaw, shoulder_pitch]
      hold: [1.87, 0.0, 0.70, 0.0]          # elbow, wrist_roll, wrist_pitch, tool_roll (rad)
      tool_offset: [0.0, 0.0, 0.01]          # the palm face, in the gripper's frame (m)
      initial: [-0.78, -0.43]               # the tool where the hand's path starts
      init_noise: 0.05
  arm_anywhere:                   # the same arm, started anywhere: the CNN's gripper frames
    interface: robot
    plugin: bullet_arm
    params:
      urdf: urdf/mimic_arm.urdf
      joints: [shoulder_yaw, shoulder_pitch]
      hold: [1.87, 0.0, 0.70, 0.0]
      tool_offset: [0.0, 0.0, 0.01]
      initial: [0.0, 0.2]
      init_noise: 0.9
  camera:                         # what the policy sees: 64x64, as the CNN
    interface: camera
    plugin: sim_camera
    params: {scene: arm, noise: 3.0}
  camera_anywhere:
    interface: camera
    plugin: sim_camera
    params: {scene: arm_anywhere, noise: 3.0}
  video:                          # for the overlay video only
    interface: camera
    plugin: sim_camera
    params: {scene: arm, width: 320, height: 240, msaa: 4}
  hands:                          # the CNN's hand frames: a new person every 30 frames, anywhere
    interface: camera             # the demonstration goes, down to the button's cap (z = 0)
    plugin: human_demo
    params: {scene: arm, mode: random, noise: 3.0, random_box: [0.05, -0.3, 0.0, 0.45, 0.3, 0.4]}
  demo:                           # the demonstration: 6 s of motion, then 1.5 s pressing
    interface: camera
    plugin: human_demo
    params:
      scene: arm
      mode: scripted
      duration: 6.0
      hold: 1.5
      noise: 3.0
      waypoints: [0.16, -0.16, 0.28,     # upper left
                  0.20, -0.18, 0.12,     # down
                  0.20, 0.18, 0.12,      # to the right
                  0.25, 0.0, 0.005]      # onto the button, pushing its cap down
  cnn:
    interface: estimator
    plugin: imitation_cnn
    params: {grid: 5}
  ddpg:
    interface: policy
    plugin: ddpg
    params: {actor_hidden: [128, 128], critic_hidden: [128, 128], batch: 128, warmup: 500, actor_lr: 0.0003}
  heuristic:
    interface: explorer
    plugin: heuristic
  imitate:                        # the task: follow Map_hand[t]; the button pressed earns a bonus
    interface: task
    plugin: imitate
stages:
  - stage: collect
    params: {robot: arm_anywhere, robot_camera: camera_anywhere, hand_camera: hands, robot_frames: 1500, hand_frames: 1500}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 20}
  - stage: demonstrate
    params: {camera: demo, estimator: cnn}
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, explorer: heuristic, episodes: 120}
  - stage: evaluate
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, video_camera: video, episodes: 10}
