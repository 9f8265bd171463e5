# Trains the imitation CNN on simulated frames: the robot's gripper (sim_camera, the arm moving
# at random) and the synthetic human's hand (human_demo in random mode), then looks at a
# scripted demonstration with it. The frames are rendered at 128x128 with anti-aliasing (msaa: 4)
# and reduced to the CNN's 64x64 input by area averaging, as a real camera's pixels integrate the
# light that falls on them: edges then carry the sub-pixel position the cell borders need. The
# hand's box reaches down to the button, where the demonstration ends; human_demo shows a new
# person (hand size, skin tone) every 30 frames, and collect moves the button behind the hands
# every 30. The gripper, the harder of the two, gets twice the frames. The CNN learns a 20x20 heat
# map summed into the 5x5 cells (subcells: 4), whose expected point is also trained directly
# (point_loss: 4), and keeps a moving average of its weights. Two such networks from different
# seeds (their names) are trained, each on its own split of the frames; then both are
# fine-tuned twice, each time on new frames (collect_more, collect_more_2: 32,000 + 8,000 more
# each, from their own seeds) at a quarter, then an eighth of the first learning rate; an
# ensemble averages the two, and looks at the demonstration.
#   build/bin/mimic run configs/estimator_large.yaml     (48,000 + 2 x 40,000 frames; about 3 h here)
# cnn_b trains on one thread: docs/RESULTS.md's figures come from the two networks trained at
# once, one per core; with every core it would train faster, but not to the same bits.
name: estimator_large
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
    params: {scene: arm, noise: 3.0, msaa: 4, width: 128, height: 128}
  hands:
    interface: camera
    plugin: human_demo
    params: {scene: arm, mode: random, noise: 3.0, msaa: 4, width: 128, height: 128, random_box: [0.05, -0.3, 0.0, 0.45, 0.3, 0.4]}
  demo:
    interface: camera
    plugin: human_demo
    params: {scene: arm, mode: scripted, noise: 3.0, msaa: 4, width: 128, height: 128}
  cnn:
    interface: estimator
    plugin: imitation_cnn
    params: {grid: 5, subcells: 4, label_sigma: 1.0, point_loss: 4, average: 0.998}
  cnn_b:
    interface: estimator
    plugin: imitation_cnn
    params: {grid: 5, subcells: 4, label_sigma: 1.0, point_loss: 4, average: 0.998, threads: 1}
  both:
    interface: estimator
    plugin: ensemble
    params: {members: [cnn, cnn_b]}
stages:
  - stage: collect
    params: {robot: arm, robot_camera: camera, hand_camera: hands, robot_frames: 32000, hand_frames: 16000}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 30, patience: 8}
  - stage: train_estimator
    name: train_b
    params: {estimator: cnn_b, epochs: 30, patience: 8}
  - stage: collect
    name: collect_more
    params: {robot: arm, robot_camera: camera, hand_camera: hands, robot_frames: 32000, hand_frames: 8000}
  - stage: train_estimator
    name: tune
    params: {estimator: cnn, epochs: 12, patience: 5, learning_rate: 0.00025}
  - stage: train_estimator
    name: tune_b
    params: {estimator: cnn_b, epochs: 12, patience: 5, learning_rate: 0.00025}
  - stage: collect
    name: collect_more_2
    params: {robot: arm, robot_camera: camera, hand_camera: hands, robot_frames: 32000, hand_frames: 8000}
  - stage: train_estimator
    name: tune_2
    params: {estimator: cnn, epochs: 10, patience: 4, learning_rate: 0.000125}
  - stage: train_estimator
    name: tune_2_b
    params: {estimator: cnn_b, epochs: 10, patience: 4, learning_rate: 0.000125}
  - stage: preview
    name: demo_view
    params: {camera: demo, estimator: both, frames: 181}
