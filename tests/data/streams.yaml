# The pipeline of tests/streams_test.sh: a short imitation loop (demonstrate -> train_policy ->
# evaluate) on 32x32 frames, quick enough to run three times.
name: streams
seed: 5
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params: {urdf: ../../configs/urdf/mimic_arm.urdf, initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]}
  camera: {interface: camera, plugin: sim_camera, params: {scene: arm, width: 32, height: 32}}
  demo: {interface: camera, plugin: human_demo, params: {scene: arm, width: 32, height: 32, duration: 2.0, fps: 15}}
  imitate: {interface: task, plugin: imitate}
  cnn: {interface: estimator, plugin: imitation_cnn, params: {input: 16, channels: [4, 4, 4], hidden: 8}}
  ddpg: {interface: policy, plugin: ddpg, params: {actor_hidden: [16], critic_hidden: [16], batch: 8, warmup: 10}}
  heuristic: {interface: explorer, plugin: heuristic}
stages:
  - stage: demonstrate
    params: {camera: demo, estimator: cnn}
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, explorer: heuristic, episodes: 8, eval_every: 2, eval_episodes: 2}
  - stage: evaluate
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, episodes: 3, view_size: 64}
