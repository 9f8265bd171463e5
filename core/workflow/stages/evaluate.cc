// The `evaluate` stage: noise-free episodes of the learning loop without learning, for any task.
// The return (mean and standard deviation), the success rate and the task's own metrics
// (imitate: the tracking error against the truth in simulation and against the estimator, its
// goal event), per episode in evaluation.csv. With a camera, pictures too: the trajectories drawn on
// the robot's view, and an overlay video of the human demonstration beside the robot with both
// trajectories drawn (MP4 through ffmpeg when it is installed; a contact sheet always).
#include <cmath>
#include <cstdio>
#include <fstream>

#include <mimic/image_io.h>
#include <mimic/progress.h>
#include <mimic/stop.h>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "builtin_stages.h"
#include "workflow/loop_stage.h"
#include "workflow/episode_recorder.h"
#include "workflow/overlay.h"

namespace mimic {

namespace fs = std::filesystem;

namespace {

cv::Point At(const ImagePoint& p, const cv::Mat& img) { return {int(p.u * img.cols), int(p.v * img.rows)}; }

void Path(cv::Mat& img, const std::vector<ImagePoint>& pts, size_t upto, cv::Scalar colour, int width = 2) {
  for (size_t t = 1; t < std::min(upto, pts.size()); ++t) cv::line(img, At(pts[t - 1], img), At(pts[t], img), colour, width, cv::LINE_AA);
}

class EvaluateStage : public Stage {
 public:
  void Run(StageContext& ctx) override {
    const Params& p = ctx.params;
    const LoopComponents names = ReadLoopComponents(p);
    const std::optional<Demonstration> demo = LoadLoopDemonstration(ctx, names);
    LoopOptions options = ReadLoopOptions(p);
    options.learn = false;
    EpisodeLoop loop(ctx.components, names, demo ? &*demo : nullptr, options);
    const TaskLayout& layout = loop.layout();
    spdlog::info("evaluate: {}", loop.Describe());
    Policy& policy = ctx.components.Get<Policy>(names.policy);
    const int actions = int(ctx.components.Get<Robot>(names.robot).Info().joints.size());
    policy.Configure({layout.ObservationSize(), actions, ctx.seed});
    if (auto it = ctx.artifacts.find("policy"); it != ctx.artifacts.end()) {
      policy.Load(it->second);
    } else {
      spdlog::warn("evaluate: no trained policy from an earlier train_policy stage; evaluating an untrained one");
    }

    Camera* video_camera = p.GetString("video_camera").empty() ? nullptr : &ctx.components.Get<Camera>(p.GetString("video_camera"));
    fs::path demo_frames;
    if (auto it = ctx.artifacts.find("demonstration_frames"); it != ctx.artifacts.end()) demo_frames = it->second;
    const int view = int(p.GetInt("view_size"));
    const bool pictures = !names.camera.empty();

    const int64_t episodes = p.GetInt("episodes");
    std::ofstream table(ctx.out_dir / "evaluation.csv");
    table << "episode,return,success,success_step,terminated";
    for (const std::string& t : layout.reward_terms) table << ",reward_" << t;
    for (const std::string& m : layout.metrics) table << ',' << m;
    table << '\n';
    std::vector<EpisodeResult> results;
    Progress progress("evaluate", episodes);
    std::vector<cv::Mat> sheet;
    std::vector<ImagePoint> demo_path;
    if (demo) demo_path = demo->has_truth ? demo->truth : demo->estimate;
    const int64_t steps = layout.episode_steps;
    // save_episodes: every step as a dataset row, for `mimic export lerobot` (episode_recorder.h:
    // a mimic dataset of the frames before each action, steps.csv, episodes.json).
    std::unique_ptr<EpisodeRecorder> recorder;
    if (p.GetBool("save_episodes")) {
      recorder = std::make_unique<EpisodeRecorder>(ctx.out_dir / "episodes", ctx.components, names, layout,
                                                   p.GetString("episode_task"));
    }
    for (int64_t e = 0; e < episodes && !StopRequested(); ++e) {
      const bool record = e == 0 && pictures;  // the first episode is filmed
      std::unique_ptr<VideoPipe> video;
      std::vector<ImagePoint> robot_path;
      Frame hi;
      auto on_step = [&](const StepView& v) {
        if (recorder) recorder->Step(e, v);
        if (!record) return;
        const Label* truth = v.frame ? v.frame->Find(LabelKind::kRobot) : nullptr;
        if (truth) {
          robot_path.push_back(truth->point);
        } else if (v.estimate && v.estimate->found()) {
          robot_path.push_back(v.estimate->point);
        }
        cv::Mat robot_frame;
        if (video_camera) {
          ctx.components.Check(p.GetString("video_camera"), video_camera->Grab(hi));
          robot_frame = hi.image;
        } else {
          robot_frame = v.frame->image;
        }
        cv::Mat right = Enlarge(robot_frame, view);
        cv::resize(right, right, cv::Size(view * right.cols / right.rows, view));
        Path(right, demo_path, demo_path.size(), cv::Scalar(0, 200, 0), 2);
        Path(right, robot_path, robot_path.size(), cv::Scalar(0, 140, 255), 2);
        if (!robot_path.empty()) cv::circle(right, At(robot_path.back(), right), 5, cv::Scalar(0, 140, 255), 2);
        DrawCaption(right, "robot t=" + std::to_string(v.t));
        cv::Mat left;
        char name[32];
        std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(v.t));
        if (!demo_frames.empty() && fs::exists(demo_frames / name)) {
          left = Enlarge(ReadPng(demo_frames / name), view);
          cv::resize(left, left, cv::Size(view * left.cols / left.rows, view));
          std::vector<ImagePoint> hand(demo_path.begin(), demo_path.begin() + std::min(demo_path.size(), size_t(v.t) + 1));
          Path(left, hand, hand.size(), cv::Scalar(0, 200, 0), 2);
          DrawCaption(left, "human");
        } else {
          left = cv::Mat(right.rows, right.rows, CV_8UC3, cv::Scalar(40, 40, 40));
        }
        cv::Mat both;
        cv::hconcat(left, right, both);
        if (!video) video = std::make_unique<VideoPipe>(ctx.out_dir / "overlay.mp4", both.cols, both.rows, 30.0);
        video->Write(both);
        if ((v.t - 1) % std::max<int64_t>(1, steps / 12) == 0 && sheet.size() < 12) sheet.push_back(both.clone());
        if (v.t == steps) WritePng(ctx.out_dir / "trajectory.png", right);
      };
      int64_t counter = 0;
      EpisodeResult r = loop.Run(ctx.seed + uint64_t(e) * 104729, counter, 0, on_step);
      if (video) {
        if (video->Close()) {
          ctx.result.outputs.push_back("overlay.mp4");
        } else {  // a video without its index does not play: none is left (as mimic record)
          std::error_code ec;
          fs::remove(ctx.out_dir / "overlay.mp4", ec);
          spdlog::warn("evaluate: no overlay video, {}: {} (the episode's pictures are written all the same)",
                       (ctx.out_dir / "overlay.mp4").string(), video->error());
        }
      }
      table << e + 1 << ',' << CsvNumber(r.ret) << ',' << int(r.success) << ',' << (r.success ? std::to_string(r.success_step) : "")
            << ',' << int(r.terminated);
      for (double t : r.terms) table << ',' << CsvNumber(t);
      for (double m : r.metrics) table << ',' << CsvNumber(m);
      table << '\n';
      if (!StopRequested()) results.push_back(std::move(r));
      progress.Update(e + 1);
    }
    progress.Finish();
    if (!sheet.empty()) {
      WritePng(ctx.out_dir / "overlay_sheet.png", ContactSheet(sheet, 3));
      ctx.result.outputs.push_back("overlay_sheet.png");
    }
    if (fs::exists(ctx.out_dir / "trajectory.png")) ctx.result.outputs.push_back("trajectory.png");
    if (recorder) {
      recorder.reset();
      ctx.result.outputs.push_back("episodes/");
      ctx.result.artifacts["episodes"] = fs::absolute(ctx.out_dir / "episodes").string();
    }
    ctx.result.outputs.push_back("evaluation.csv");
    const EpisodeSummary s = Summarise(results, layout.metrics.size());
    ctx.result.metrics = {{"episodes", double(s.episodes)},
                          {"mean_return", s.mean_return},
                          {"std_return", s.std_return},
                          {"success_rate", s.success_rate}};
    std::string figures;
    for (size_t m = 0; m < layout.metrics.size(); ++m) {
      ctx.result.metrics[layout.metrics[m]] = s.metrics[m];
      // A metric measured against ground truth is named true_*: without it, it is not known.
      const bool truth = layout.metrics[m].rfind("true_", 0) == 0;
      figures += ", " + layout.metrics[m] + " " +
                 (std::isfinite(s.metrics[m]) ? CsvNumber(s.metrics[m]) : truth ? "not known (no ground truth)" : "not known");
    }
    ctx.result.stopped = StopRequested();
    spdlog::info("evaluate: mean return {:.2f} +- {:.2f} over {} episodes, success in {} of them{}", s.mean_return,
                 s.std_return, s.episodes, int64_t(std::lround(s.success_rate * double(s.episodes))), figures);
  }
};

}  // namespace

StageInfo EvaluateStageInfo() {
  StageInfo info;
  info.name = "evaluate";
  info.summary = "noise-free episodes of any task: mean and std of the return, success, the task's metrics; "
                 "with a camera, the trajectory picture and an overlay video";
  ParamSchema& s = info.schema;
  AddLoopParams(s);
  s.Int("episodes", 3, "evaluation episodes (seeded; the first is filmed)").Range(1, 100000);
  s.Component("explorer", Interface::kExplorer, "normally empty (noise-free); the heuristic to evaluate it alone").Optional();
  s.Component("video_camera", Interface::kCamera, "a camera for the video (e.g. a 320x240 sim_camera); empty: the loop's").Optional();
  s.Int("view_size", 240, "height of each half of the video").Range(32, 2160).Unit("px");
  s.Bool("save_episodes", false, "keep every step (the frame, joints, action, reward) in episodes/, "
                                 "for `mimic export lerobot`");
  s.String("episode_task", "", "the task's description in the saved episodes (LeRobot's task); empty: the "
                               "task component's kind");
  info.check = CheckLoopStage;
  info.ready = LoopStageReady;
  info.factory = [] { return std::make_unique<EvaluateStage>(); };
  return info;
}

}  // namespace mimic
