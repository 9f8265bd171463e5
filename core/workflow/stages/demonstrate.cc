// The `demonstrate` stage: the human's demonstration through the estimator, Map_hand[t]: a CSV
// and a picture of the trajectory drawn on the first frame (with the true one in simulation).
#include <algorithm>
#include <cmath>

#include <mimic/camera.h>
#include <mimic/image_io.h>
#include <mimic/position_estimator.h>
#include <mimic/progress.h>
#include <mimic/stop.h>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <mimic/demonstration.h>
#include "workflow/overlay.h"
#include "builtin_stages.h"

namespace mimic {

namespace {

class DemonstrateStage : public Stage {
 public:
  void Run(StageContext& ctx) override {
    const Params& p = ctx.params;
    const std::string camera_name = p.GetString("camera"), estimator_name = p.GetString("estimator");
    Camera& camera = ctx.components.Get<Camera>(camera_name);
    PositionEstimator& estimator = ctx.components.Get<PositionEstimator>(estimator_name);
    const int64_t max_frames = p.GetInt("frames");
    const int smooth = static_cast<int>(p.GetInt("smooth"));
    // A simulated camera draws its scene's robot as it stands: as built, whatever collect did to it.
    ctx.components.ResetRobotsNamedBy(camera_name);
    camera.Reset(ctx.seed);
    Demonstration demo;
    demo.grid = estimator.grid();
    Frame frame;
    Estimate e;
    cv::Mat first;
    bool truth = true;
    const bool save_frames = p.GetBool("save_frames");
    const std::filesystem::path frames_dir = ctx.out_dir / "frames";
    if (save_frames) std::filesystem::create_directories(frames_dir);
    Progress progress("demonstrate", 0);  // the stream's length is not known ahead; `frames` is only a cap
    for (int64_t i = 0; i < max_frames && !StopRequested(); ++i) {
      const Status s = camera.Grab(frame);
      if (s.code() == Status::Code::kEndOfStream) break;
      ctx.components.Check(camera_name, s);
      ctx.components.Check(estimator_name, estimator.Locate(frame, e));
      if (first.empty()) first = frame.image.clone();
      if (save_frames) {
        char name[32];
        std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(i));
        WritePng(frames_dir / name, frame.image);
      }
      demo.stamp_s.push_back(frame.stamp_s);
      demo.estimate.push_back(e.found() ? e.point : (demo.estimate.empty() ? ImagePoint() : demo.estimate.back()));
      demo.confidence.push_back(e.confidence);
      const Label* label = frame.Find(LabelKind::kHand);
      if (label) demo.truth.push_back(label->point);
      truth = truth && label != nullptr;
      progress.Update(i + 1);
    }
    progress.Finish();
    if (demo.size() < 2) throw Error("camera '" + camera_name + "' gave fewer than two frames");
    demo.has_truth = truth;
    if (!truth) demo.truth.clear();
    if (smooth > 1) {  // centred moving average: the CNN's answer jitters between cells
      std::vector<ImagePoint> raw = demo.estimate;
      for (size_t t = 0; t < raw.size(); ++t) {
        double u = 0, v = 0;
        int n = 0;
        for (int k = -smooth / 2; k <= smooth / 2; ++k) {
          const long j = long(t) + k;
          if (j < 0 || j >= long(raw.size())) continue;
          u += raw[j].u;
          v += raw[j].v;
          ++n;
        }
        demo.estimate[t] = {u / n, v / n};
      }
    }
    const auto csv = ctx.out_dir / "demonstration.csv";
    demo.Save(csv);

    cv::Mat view = Enlarge(first, p.GetInt("view_size"));
    DrawGrid(view, demo.grid);
    auto polyline = [&](const std::vector<ImagePoint>& pts, cv::Scalar colour) {
      for (size_t t = 1; t < pts.size(); ++t) {
        cv::line(view, {int(pts[t - 1].u * view.cols), int(pts[t - 1].v * view.rows)},
                 {int(pts[t].u * view.cols), int(pts[t].v * view.rows)}, colour, 2, cv::LINE_AA);
      }
    };
    if (demo.has_truth) polyline(demo.truth, cv::Scalar(0, 200, 0));
    polyline(demo.estimate, cv::Scalar(255, 80, 0));
    DrawCaption(view, demo.has_truth ? "Map_hand: estimate (blue), truth (green)" : "Map_hand (blue)");
    WritePng(ctx.out_dir / "trajectory.png", view);

    ctx.result.outputs = {"demonstration.csv", "trajectory.png"};
    ctx.result.artifacts["demonstration"] = std::filesystem::absolute(csv).string();
    if (save_frames) ctx.result.artifacts["demonstration_frames"] = std::filesystem::absolute(frames_dir).string();
    ctx.result.metrics["steps"] = double(demo.size());
    if (demo.has_truth) {
      double err = 0;
      int hits = 0;
      for (size_t t = 0; t < demo.size(); ++t) {
        err += std::hypot(demo.estimate[t].u - demo.truth[t].u, demo.estimate[t].v - demo.truth[t].v) * demo.grid;
        hits += CellOf(demo.estimate[t].u, demo.estimate[t].v, demo.grid) == CellOf(demo.truth[t].u, demo.truth[t].v, demo.grid);
      }
      ctx.result.metrics["error_cells_mean"] = err / demo.size();
      ctx.result.metrics["cell_accuracy"] = double(hits) / demo.size();
      spdlog::info("demonstrate: {} steps, Map_hand off the truth by {:.3f} cells on average", demo.size(), err / demo.size());
    }
    ctx.result.stopped = StopRequested();
  }
};

}  // namespace

StageInfo DemonstrateStageInfo() {
  StageInfo info;
  info.name = "demonstrate";
  info.summary = "the human demonstration through the estimator: Map_hand[t] (CSV and a picture)";
  ParamSchema& s = info.schema;
  s.Component("camera", Interface::kCamera, "the demonstration (human_demo, mode: scripted; or a video)");
  s.Component("estimator", Interface::kEstimator, "the estimator that finds the hand");
  s.Int("frames", 100000, "at most this many frames (the stream's end stops sooner)").Range(2, 100000000);
  s.Int("smooth", 5, "centred moving average over this many steps; 1 = none").Range(1, 101);
  s.Bool("save_frames", true, "keep the demonstration's frames (evaluate shows them beside the robot)");
  s.Int("view_size", 384, "the picture is enlarged to at least this side").Range(16, 4096).Unit("px");
  info.factory = [] { return std::make_unique<DemonstrateStage>(); };
  return info;
}

}  // namespace mimic
