# push_button with all six joints of the arm driven by the policy (configs/push_button.yaml
# drives two and holds four). One camera sees two coordinates; six joints leave four
# directions it cannot see (the depth along the line of sight among them), so two things
# say where along the line of sight the arm goes (docs/RESULTS.md, issue 17):
# - the heuristic H_t moves the shoulder first (motion_weights: the weighted pseudo-inverse of
#   its Broyden image Jacobian) and pulls the elbow and the wrist back toward the posture the
#   episode started in, in the Jacobian's null space (posture_gain, posture_weights): motion the
#   camera does not see;
# - the task prices that posture (posture_weight): keep the elbow and the wrist where they
#   started, follow the hand with the shoulder, and the hand's path onto the button presses it.
# - the actor itself moves the elbow and the wrist at most 5% of their speed (ddpg's
#   action_scale): what it learns there are small corrections around the start posture, so
#   the six-joint arm inherits the two-joint task's reliability while all six joints stay
#   driven by the policy; it also sees the joints' velocities and the button's travel
#   (observe).
#   build/bin/mimic run configs/push_button_6dof.yaml      (what scripts/demo runs)
# Everything up to the demonstration is the same as configs/push_button.yaml's (the same CNN
# and the same Map_hand for a seed).
name: push_button_6dof
seed: 1
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params:
      urdf: urdf/mimic_arm.urdf
      tool_offset: [0.0, 0.0, 0.01]          # the palm face, in the gripper's frame (m)
      initial: [-0.78, -0.43, 1.87, 0.0, 0.70, 0.0]   # the tool where the hand's path starts
      init_noise: 0.05
  arm_anywhere:                   # the CNN's gripper frames: as configs/push_button.yaml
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
  ddpg:                           # the actor moves the elbow and the wrist at most 5% of their speed
    interface: policy
    plugin: ddpg
    params: {actor_hidden: [128, 128], critic_hidden: [128, 128], batch: 128, warmup: 500, actor_lr: 0.0003,
             action_scale: [1, 1, 0.05, 0.05, 0.05, 0.05]}
  heuristic:                      # H_t: the shoulder first; the elbow and wrist back to the start
    interface: explorer
    plugin: heuristic
    params: {posture_gain: 2.0, posture_weights: [0, 0, 1, 1, 1, 1], motion_weights: [1, 1, 0.1, 0.1, 0.1, 0.1]}
  imitate:                        # follow Map_hand[t], keep the elbow and the wrist; the button's bonus
    interface: task
    plugin: imitate
    params:
      posture_weight: 5.0
      posture_weights: [0, 0, 1, 1, 1, 1]
      event_from: 0.5               # a press counts (bonus, success) from the path's last half on, not on the way
      observe: [joint_positions, joint_velocities, robot_point, demo_target, demo_delta, phase, robot_values]
stages:
  - stage: collect
    params: {robot: arm_anywhere, robot_camera: camera_anywhere, hand_camera: hands, robot_frames: 1500, hand_frames: 1500}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 20}
  - stage: demonstrate
    params: {camera: demo, estimator: cnn}
  # evaluate gets the policy of the noise-free evaluation with the highest mean return (keep_best_by's
  # default, return): the tracking weighs as the task's reward weighs it, beside the press's bonus
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, explorer: heuristic, episodes: 120}
  - stage: evaluate
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, video_camera: video, episodes: 10}
