# Makes the two videos configs/webcam_imitation.yaml reads in place of a webcam: the synthetic
# human, wearing a green thimble on the index fingertip (a glove marker color_marker can find),
#  - hands.mp4: the hand at random places in view, what a person records to teach the estimator;
#  - demonstration.mp4: the scripted demonstration (down, right, onto the button).
#   build/bin/mimic run configs/make_demo_videos.yaml
# Both land in runs/demo_videos/ (paths here are relative to this file's folder).
name: make_demo_videos
seed: 7
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params:
      urdf: urdf/mimic_arm.urdf
      initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]
  hands:
    interface: camera
    plugin: human_demo
    params: {scene: arm, mode: random, width: 320, height: 240, msaa: 4, noise: 2.0, marker: [0.1, 0.85, 0.2]}
  demo:
    interface: camera
    plugin: human_demo
    params: {scene: arm, mode: scripted, width: 320, height: 240, msaa: 4, noise: 2.0, marker: [0.1, 0.85, 0.2]}
stages:
  - stage: record
    name: hands
    params: {camera: hands, frames: 1200, video: ../runs/demo_videos/hands.mp4}
  - stage: record
    name: demonstration
    params: {camera: demo, video: ../runs/demo_videos/demonstration.mp4}
