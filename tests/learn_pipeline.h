// The small training pipeline several tests run: pattern_camera frames -> collect ->
// train_estimator (a tiny imitation_cnn on a 2x2 grid) -> preview. Quick, and it learns.
#pragma once

#include <string>

namespace mimic::test {

inline std::string LearnPipeline(int epochs, int hand_frames = 300) {
  return R"(name: learn
seed: 4
components:
  cam:
    interface: camera
    plugin: pattern_camera
    params: {width: 32, height: 32, motion: random, radius: 0.12, noise: 2}
  cnn:
    interface: estimator
    plugin: imitation_cnn
    params: {grid: 2, input: 16, channels: [4, 8, 8], hidden: 16}
stages:
  - stage: collect
    params: {hand_camera: cam, robot_frames: 0, hand_frames: )" +
         std::to_string(hand_frames) + R"(, grid: 2}
  - stage: train_estimator
    params: {estimator: cnn, epochs: )" +
         std::to_string(epochs) + R"(, patience: 1000, learning_rate: 0.003}
  - stage: preview
    params: {camera: cam, estimator: cnn, frames: 50, save_frames: false}
)";
}

}  // namespace mimic::test
