# Runs hello_estimator on the synthetic camera:
#   mimic --plugin-path build run hello.yaml
name: hello
seed: 1
components:
  cam:
    interface: camera
    plugin: pattern_camera
    params: {background: plain, color: [255, 255, 255], noise: 0}
  hello:
    interface: estimator
    plugin: hello_estimator
    params: {threshold: 200}
stages:
  - stage: preview
    params: {camera: cam, estimator: hello, frames: 60}
