# Six components of all five interfaces, from three plugin libraries (mimic_camera, mimic_vision
# and the tests' mimic_test_good): what bench_host_start loads, validates and builds.
name: host_start
components:
  cam: {interface: camera, plugin: pattern_camera}
  marker: {interface: estimator, plugin: color_marker}
  bright: {interface: estimator, plugin: brightest_cell}
  arm: {interface: robot, plugin: test_robot, params: {joints: 6, camera: cam}}
  policy: {interface: policy, plugin: zero_policy}
  explorer: {interface: explorer, plugin: constant_explorer}
stages:
  - stage: preview
    params: {camera: cam, estimator: marker, frames: 1}
