# configs/arm_bringup_sim.yaml on a real arm: only the `arm` component differs. serial_arm
# (sdk/examples/serial_arm) speaks the MARM1 line protocol over a serial port or TCP; try it with
# the fake arm first:
#   build/bin/mimic_fake_arm --tcp 5555 &
#   build/bin/mimic run configs/arm_bringup.yaml
# For your arm: port: /dev/ttyUSB0 (or tcp://ADDRESS:PORT), its joint names, limits and speeds.
# docs/arm-driver-guide.md explains the protocol and how to write a driver of your own.
name: arm_bringup
seed: 1
components:
  arm:
    interface: robot
    plugin: serial_arm
    params:
      port: tcp://127.0.0.1:5555
      joints: [j0, j1, j2, j3, j4, j5]
      lower: [-2.6, -1.5, -2.5, -2.6, -1.7, -3.0]
      upper: [2.6, 1.5, 2.5, 2.6, 1.7, 3.0]
      max_velocity: [1.0, 1.0, 1.0, 1.5, 1.5, 2.0]
      control_period: 0.0333
      on_limit: refuse
stages:
  - stage: exercise
    params: {robot: arm, amplitude: 0.15, seconds_per_joint: 2.0}
