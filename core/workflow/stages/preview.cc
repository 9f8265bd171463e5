// The `preview` stage: grab frames from a camera, run an estimator on them, and write what it
// saw: annotated frames, a contact sheet and a CSV (with the error against ground truth where the
// camera knows it).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>

#include <mimic/camera.h>
#include <mimic/position_estimator.h>
#include <mimic/progress.h>
#include <mimic/stop.h>
#include <spdlog/spdlog.h>

#include "workflow/overlay.h"
#include "builtin_stages.h"

namespace mimic {
namespace {
// Labels at least this far (in cells) from every cell border count towards cell_accuracy_off_borders.
constexpr double kBorderMargin = 0.05;

class PreviewStage : public Stage {
 public:
  void Run(StageContext& ctx) override {
    const Params& p = ctx.params;
    const std::string camera_name = p.GetString("camera");
    const std::string estimator_name = p.GetString("estimator");
    Camera& camera = ctx.components.Get<Camera>(camera_name);
    PositionEstimator* estimator =
        estimator_name.empty() ? nullptr : &ctx.components.Get<PositionEstimator>(estimator_name);
    const int64_t frames = p.GetInt("frames");
    const bool save_frames = p.GetBool("save_frames");
    const int view_size = static_cast<int>(p.GetInt("view_size"));

    // A simulated camera draws its scene's robot as it stands: as built, whatever collect did to it.
    ctx.components.ResetRobotsNamedBy(camera_name);
    camera.Reset(ctx.seed);
    const std::filesystem::path frames_dir = ctx.out_dir / "frames";
    if (save_frames) std::filesystem::create_directories(frames_dir);
    std::ofstream csv(ctx.out_dir / "estimates.csv");
    csv << "frame,stamp_s,cell,u,v,confidence,truth_kind,truth_u,truth_v,truth_cell,"
           "cell_correct,error_cells\n";

    std::vector<cv::Mat> sheet;
    Frame frame;
    Estimate estimate;
    int64_t grabbed = 0, labelled = 0, correct = 0;
    int64_t kind_count[2] = {0, 0}, kind_correct[2] = {0, 0}, off_border = 0, off_border_correct = 0;
    double error_sum = 0.0, locate_ms = 0.0;
    Progress progress("preview", frames);
    for (int64_t i = 0; i < frames && !StopRequested(); ++i) {
      const Status grab = camera.Grab(frame);
      if (grab.code() == Status::Code::kEndOfStream) break;
      ctx.components.Check(camera_name, grab);
      if (frame.image.empty() || frame.image.type() != CV_8UC3) {
        throw Error("camera '" + camera_name + "' returned an image that is not 8-bit BGR");
      }
      ++grabbed;
      estimate = Estimate();
      if (estimator) {
        const auto t0 = std::chrono::steady_clock::now();
        const Status s = estimator->Locate(frame, estimate);
        locate_ms +=
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        ctx.components.Check(estimator_name, s);
      }
      const Label* truth = frame.labels.empty() ? nullptr : &frame.labels.front();
      csv << frame.index << ',' << frame.stamp_s << ',';
      if (estimate.found()) {
        csv << estimate.cell << ',' << estimate.point.u << ',' << estimate.point.v << ','
            << estimate.confidence << ',';
      } else {
        csv << "-1,,,0,";
      }
      if (truth) {
        const int grid = estimator ? estimator->grid() : 5;
        const int truth_cell = CellOf(truth->point.u, truth->point.v, grid);
        csv << ToString(truth->kind) << ',' << truth->point.u << ',' << truth->point.v << ','
            << truth_cell << ',';
        if (estimator) {
          ++labelled;
          const bool hit = estimate.cell == truth_cell;
          correct += hit;
          const int k = truth->kind == LabelKind::kHand ? 0 : 1;
          ++kind_count[k];
          kind_correct[k] += hit;
          // Distance to the nearest cell border, in cells: a miss within a few hundredths of a
          // cell of a border is a sub-pixel disagreement, not a wrong place.
          const double fu = truth->point.u * grid - std::floor(truth->point.u * grid);
          const double fv = truth->point.v * grid - std::floor(truth->point.v * grid);
          if (std::min({fu, 1.0 - fu, fv, 1.0 - fv}) >= kBorderMargin) {
            ++off_border;
            off_border_correct += hit;
          }
          const double err = estimate.found()
                                 ? std::hypot(estimate.point.u - truth->point.u,
                                              estimate.point.v - truth->point.v) * grid
                                 : std::sqrt(2.0) * grid;
          error_sum += err;
          csv << (hit ? 1 : 0) << ',' << err;
        } else {
          csv << ',';
        }
      } else {
        csv << ",,,,,";
      }
      csv << '\n';

      cv::Mat view = Enlarge(frame.image, view_size);
      DrawGrid(view, estimator ? estimator->grid() : 5);
      if (estimator) DrawEstimate(view, estimate);
      for (const Label& l : frame.labels) DrawLabel(view, l);
      DrawCaption(view, "#" + std::to_string(frame.index));
      if (save_frames) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04lld.png", static_cast<long long>(frame.index));
        WritePng((frames_dir / name).string(), view);
      }
      if (i % std::max<int64_t>(1, frames / 24) == 0 && sheet.size() < 24) sheet.push_back(view);
      progress.Update(i + 1);
    }
    progress.Finish();
    csv.close();
    ctx.result.stopped = StopRequested();
    ctx.result.outputs.push_back("estimates.csv");
    if (save_frames) ctx.result.outputs.push_back("frames/");
    if (!sheet.empty()) {
      WritePng((ctx.out_dir / "contact_sheet.png").string(), ContactSheet(sheet, 6));
      ctx.result.outputs.push_back("contact_sheet.png");
    }
    ctx.result.metrics["frames"] = static_cast<double>(grabbed);
    if (estimator && grabbed > 0) ctx.result.metrics["locate_ms_mean"] = locate_ms / grabbed;
    if (labelled > 0) {
      ctx.result.metrics["cell_accuracy"] = double(correct) / labelled;
      ctx.result.metrics["error_cells_mean"] = error_sum / labelled;
      if (kind_count[0] > 0) ctx.result.metrics["cell_accuracy_hand"] = double(kind_correct[0]) / kind_count[0];
      if (kind_count[1] > 0) ctx.result.metrics["cell_accuracy_robot"] = double(kind_correct[1]) / kind_count[1];
      if (off_border > 0) {
        ctx.result.metrics["cell_accuracy_off_borders"] = double(off_border_correct) / off_border;
        ctx.result.metrics["frames_off_borders"] = double(off_border);
      }
      spdlog::info("preview: {} frames, cell accuracy {:.3f}, mean error {:.3f} cells", grabbed,
                   double(correct) / labelled, error_sum / labelled);
    } else {
      spdlog::info("preview: {} frames", grabbed);
    }
  }
};

}  // namespace

StageInfo PreviewStageInfo() {
  StageInfo info;
  info.name = "preview";
  info.summary = "grab frames, run an estimator, write annotated frames, a contact sheet and a CSV";
  info.schema.Component("camera", Interface::kCamera, "the camera to read");
  info.schema.Component("estimator", Interface::kEstimator, "the estimator to run (optional)")
      .Optional();
  info.schema.Int("frames", 30, "how many frames to grab (fewer if the stream ends)")
      .Range(1, 1000000);
  info.schema.Bool("save_frames", true, "write every annotated frame as a PNG");
  info.schema.Int("view_size", 256, "annotated frames are enlarged to at least this side")
      .Range(16, 4096)
      .Unit("px");
  info.factory = [] { return std::make_unique<PreviewStage>(); };
  return info;
}

}  // namespace mimic
