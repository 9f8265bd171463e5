# The simulated world seen by its two cameras: the arm (sim_camera) and the synthetic human
# demonstrating (human_demo). Nothing moves the arm here; see push_button.yaml for that.
#   build/bin/mimic run configs/sim_preview.yaml
name: sim_preview
seed: 1
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params:
      urdf: urdf/mimic_arm.urdf
      initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]
  camera:
    interface: camera
    plugin: sim_camera
    params: {scene: arm, width: 320, height: 240}
  human:
    interface: camera
    plugin: human_demo
    params: {scene: arm, width: 320, height: 240}
stages:
  - stage: preview
    name: robot_view
    params: {camera: camera, frames: 3}
  - stage: preview
    name: human_view
    params: {camera: human, frames: 180}
