# Trains the imitation CNN on simulated frames: the robot's gripper (sim_camera, the arm moving
# at random) and the synthetic human's hand (human_demo in random mode), then looks at a
# scripted demonstration with it. The frames are anti-aliased (msaa: 4), as a real camera's pixels
# integrate the light that falls on them: edges then carry the sub-pixel position the cell borders
# need. The hand's box reaches down to the button, where the demonstration ends; human_demo shows
# a new person (hand size, skin tone) every 30 frames (person_frames).
#   build/bin/mimic run configs/estimator.yaml
name: estimator
seed: 1
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params:
      urdf: urdf/mimic_arm.urdf
      initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]
      init_noise: 0.6
      button_jitter: [0.04, 0.08]
  camera:
    interface: camera
    plugin: sim_camera
    params: {scene: arm, noise: 3.0, msaa: 4}
  hands:
    interface: camera
    plugin: human_demo
    params: {scene: arm, mode: random, noise: 3.0, msaa: 4, random_box: [0.05, -0.3, 0.0, 0.45, 0.3, 0.4]}
  demo:
    interface: camera
    plugin: human_demo
    params: {scene: arm, mode: scripted, noise: 3.0, msaa: 4}
  cnn:
    interface: estimator
    plugin: imitation_cnn
    params: {grid: 5}
stages:
  - stage: collect
    params: {robot: arm, robot_camera: camera, hand_camera: hands, robot_frames: 1500, hand_frames: 1500}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 30}
  - stage: preview
    name: demo_view
    params: {camera: demo, estimator: cnn, frames: 181}
