#include "workflow/episode_recorder.h"

#include <mimic/files.h>
#include <mimic/robot.h>
#include <mimic/camera.h>
#include <nlohmann/json.hpp>

#include "host/json_text.h"

namespace mimic {

namespace {
std::string Number(double v) {
  JsonText j;
  j.Num(v);
  return j.str();
}
}  // namespace

EpisodeRecorder::EpisodeRecorder(const std::filesystem::path& dir, ComponentSet& components,
                                 const LoopComponents& names, const TaskLayout& layout, const std::string& task_text)
    : dir_(dir) {
  std::filesystem::remove_all(dir);  // an evaluate stage run again starts its episodes afresh
  std::filesystem::create_directories(dir);
  const RobotInfo info = components.Get<Robot>(names.robot).Info();
  fps_ = info.control_period_s > 0 ? 1.0 / info.control_period_s : 30.0;
  nlohmann::json joints = nlohmann::json::array();
  for (const JointInfo& j : info.joints) joints.push_back(j.name);
  nlohmann::json meta = {{"format", "mimic-episodes"},
                         {"version", 1},
                         {"fps", fps_},
                         {"task", task_text.empty() ? "mimic task " + components.PluginOf(names.task) : task_text},
                         {"robot", components.PluginOf(names.robot)},
                         {"camera", names.camera},
                         {"joints", joints},
                         {"reward_terms", layout.reward_terms}};
  WriteFileAtomic(dir / "episodes.json", meta.dump(2));
  if (!names.camera.empty()) frames_ = std::make_unique<DatasetWriter>(dir / "frames", 5, "evaluate");
  steps_.open(dir / "steps.csv");
  if (!steps_) throw Error((dir / "steps.csv").string() + ": cannot write");
  steps_ << "episode_index,frame_index,timestamp,file";
  for (const JointInfo& j : info.joints) steps_ << ",state." << j.name;
  for (const JointInfo& j : info.joints) steps_ << ",action." << j.name;
  steps_ << ",reward,done,success\n";
}

void EpisodeRecorder::Step(int64_t episode, const StepView& v) {
  if (episode != episode_) {
    episode_ = episode;
    frame_index_ = 0;
  }
  const double timestamp = double(frame_index_) / fps_;
  std::string file;
  if (frames_ && v.frame_before != nullptr) {
    file = "frames/" + frames_->AddFrame(v.frame_before->image, v.frame_before->labels,
                                         "episode " + std::to_string(episode), frame_index_, timestamp);
  }
  steps_ << episode << ',' << frame_index_ << ',' << Number(timestamp) << ',' << file;
  if (v.joints_before) for (double q : v.joints_before->position) steps_ << ',' << Number(q);
  if (v.action) for (double a : *v.action) steps_ << ',' << Number(a);
  steps_ << ',' << Number(v.reward) << ',' << int(v.done) << ',' << int(v.success) << '\n' << std::flush;
  ++frame_index_;
}

}  // namespace mimic
