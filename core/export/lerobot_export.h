// `mimic export lerobot`: episodes into a LeRobotDataset v3.0 folder (huggingface/lerobot's
// format: ACT, Diffusion Policy, SmolVLA train on it):
//   meta/info.json, meta/stats.json, meta/tasks.parquet, meta/episodes/chunk-000/file-000.parquet,
//   data/chunk-000/file-000.parquet, videos/observation.images.<camera>/chunk-000/file-000.mp4
// The source: a run folder whose evaluate stage kept its episodes (save_episodes: true), such an
// episodes folder itself (workflow/episode_recorder.h), or a recording of frames (a mimic
// dataset, `mimic record`: one episode, the video and its time line only, no joints or
// actions). One chunk, one file of each: mimic's datasets are far below LeRobot's 100 MB per
// data file.
#pragma once

#include <filesystem>
#include <string>

namespace mimic {

struct LeRobotExportResult {
  std::filesystem::path episodes_dir;  // what was read
  int64_t episodes = 0, frames = 0;
  bool video = false;
};

// Throws mimic::Error naming the file, field and value of any problem. `out` is a new or empty
// folder, or an earlier export (marked by meta/mimic_export.json, which lists the files it
// wrote): those files are replaced, anything else in the folder is kept. Any other non-empty
// folder is refused, untouched.
LeRobotExportResult ExportLeRobot(const std::filesystem::path& source, const std::filesystem::path& out);

}  // namespace mimic
