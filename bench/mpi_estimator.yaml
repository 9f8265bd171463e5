# The estimator under mpirun (bench/mpi_scaling.sh, issue 22): the paper's CNN at its default
# sizes (64x64 input, channels 16-32-64, 128 hidden: 2.1 M weights) on 64x64 pattern_camera frames
# (as fast to make as any frames, the network's cost is the same), batch 32.
name: mpi_estimator
seed: 11
components:
  cam:
    interface: camera
    plugin: pattern_camera
    params: {width: 64, height: 64, motion: random, radius: 0.1, noise: 3}
  cnn:
    interface: estimator
    plugin: imitation_cnn
    params: {grid: 5}
stages:
  - stage: collect
    params: {hand_camera: cam, robot_frames: 0, hand_frames: 2500, grid: 5}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 3, batch: 32, patience: 1000, onnx: false}
