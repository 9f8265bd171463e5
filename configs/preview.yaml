# Preview: a synthetic camera and the colour-marker estimator, no training and no simulator.
# The quickest way to see a pipeline run:  build/bin/mimic run configs/preview.yaml
name: preview
seed: 7

components:
  cam:
    interface: camera
    plugin: pattern_camera
    params:
      width: 64
      height: 64
      motion: sweep      # the paper's demonstration: up to down, left to right
      period: 4.0        # s for one pass
      noise: 6.0
  marker:
    interface: estimator
    plugin: color_marker
    params:
      grid: 5

stages:
  - stage: preview
    params:
      camera: cam
      estimator: marker
      frames: 120        # one pass at 30 fps
