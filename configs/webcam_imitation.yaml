# The paper's real-world workflow: a camera -> record -> label -> train the estimator -> turn a
# demonstration into Map_hand. Here the "webcam" is a video file (make both with
# `build/bin/mimic run configs/make_demo_videos.yaml`); for a real webcam set `source: "0"` and
# `frames:` on the record stage. docs/webcam-guide.md walks through it, including labelling by
# hand with `mimic label`.
#   build/bin/mimic run configs/webcam_imitation.yaml
name: webcam_imitation
seed: 1
components:
  webcam:
    interface: camera
    plugin: opencv_camera
    params: {source: ../runs/demo_videos/hands.mp4, output_width: 160, output_height: 120}
  demo_video:
    interface: camera
    plugin: opencv_camera
    params: {source: ../runs/demo_videos/demonstration.mp4, output_width: 160, output_height: 120}
  marker:
    interface: estimator
    plugin: color_marker
    params: {hue_min: 50, hue_max: 80, sat_min: 100, val_min: 80}
  cnn:
    interface: estimator
    plugin: imitation_cnn
    params: {grid: 5}
stages:
  - stage: record
    params: {camera: webcam}
  - stage: label
    params: {estimator: marker, kind: hand, min_confidence: 0.5}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 20}
  - stage: preview
    name: demo_view
    params: {camera: demo_video, estimator: cnn, frames: 200}
  - stage: demonstrate
    params: {camera: demo_video, estimator: cnn}
