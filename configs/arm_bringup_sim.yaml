# Bring-up of an arm: each joint swings back and forth in turn; joints.csv and joints.png show
# what was asked and what the arm did. This is the simulated arm; configs/arm_bringup.yaml is the
# same pipeline with the robot component swapped for a real one (serial_arm).
#   build/bin/mimic run configs/arm_bringup_sim.yaml
name: arm_bringup_sim
seed: 1
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params:
      urdf: urdf/mimic_arm.urdf
      initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]
stages:
  - stage: exercise
    params: {robot: arm, amplitude: 0.15, seconds_per_joint: 2.0}
