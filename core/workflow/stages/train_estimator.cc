// The `train_estimator` stage: fits a trainable estimator (the imitation CNN) on a dataset.
// Seeded train/validation split, augmentation (augment.h), epochs with progress, validation
// after each (accuracy overall and per kind, within one cell, soft-argmax error), the best
// weights kept, early stop, a checkpoint after every epoch (Ctrl-C and --resume safe), and into
// the stage's folder: metrics.csv, curves.png and confusion.png.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>

#include <mimic/csv.h>
#include <mimic/dataset.h>
#include <mimic/files.h>
#include <mimic/image_io.h>
#include <mimic/position_estimator.h>
#include <mimic/progress.h>
#include <mimic/stop.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "workflow/augment.h"
#include "workflow/plot.h"
#include "workflow/progress_record.h"
#include "builtin_stages.h"

namespace mimic {

namespace fs = std::filesystem;

namespace {

struct Evaluation {
  double accuracy = 0, within_one = 0, error_cells = 0, loss = 0;
  double accuracy_hand = NAN, accuracy_robot = NAN;
  std::vector<std::vector<double>> confusion;
};

// Under mpirun each rank locates its share of the frames (every size()-th) and the sums are
// added up over the ranks: every rank ends with the same Evaluation.
Evaluation Evaluate(PositionEstimator& estimator, const std::string& name, ComponentSet& components,
                    const Dataset& data, const std::vector<cv::Mat>& images,
                    const std::vector<size_t>& indices, const Collective& job) {
  const int grid = data.grid();
  Evaluation e;
  e.confusion.assign(grid * grid, std::vector<double>(grid * grid, 0.0));
  double correct[2] = {0, 0}, count[2] = {0, 0};
  double near = 0;
  Frame frame;
  Estimate estimate;
  for (size_t j = size_t(job.rank()); j < indices.size(); j += size_t(job.size())) {
    const size_t i = indices[j];
    const DatasetItem& item = data.items()[i];
    frame.image = images[i];
    components.Check(name, estimator.Locate(frame, estimate));
    const int k = item.kind == LabelKind::kRobot ? 1 : 0;
    ++count[k];
    const int predicted = estimate.found() ? estimate.cell : 0;
    correct[k] += predicted == item.cell;
    near += std::max(std::abs(predicted % grid - item.cell % grid), std::abs(predicted / grid - item.cell / grid)) <= 1;
    e.confusion[item.cell][predicted] += 1;
    e.error_cells += std::hypot(estimate.point.u - item.point.u, estimate.point.v - item.point.v) * grid;
    e.loss -= std::log(std::max(1e-12, double(estimate.probs.empty() ? 0.0f : estimate.probs[item.cell])));
  }
  if (job.size() > 1) {
    std::vector<double> sums = {correct[0], correct[1], count[0], count[1], near, e.error_cells, e.loss};
    for (const auto& row : e.confusion) sums.insert(sums.end(), row.begin(), row.end());
    job.AllreduceSum(sums.data(), sums.size());
    correct[0] = sums[0], correct[1] = sums[1], count[0] = sums[2], count[1] = sums[3], near = sums[4];
    e.error_cells = sums[5], e.loss = sums[6];
    size_t at = 7;
    for (auto& row : e.confusion) {
      for (double& v : row) v = sums[at++];
    }
  }
  const double n = std::max<size_t>(1, indices.size());
  e.accuracy = (correct[0] + correct[1]) / n;
  e.within_one = near / n;
  e.error_cells /= n;
  e.loss /= n;
  if (count[0] > 0) e.accuracy_hand = correct[0] / count[0];
  if (count[1] > 0) e.accuracy_robot = correct[1] / count[1];
  return e;
}

// metrics.csv's columns.
constexpr const char* kMetricsHeader =
    "epoch,train_loss,val_loss,val_accuracy,val_accuracy_hand,val_accuracy_robot,val_within_one,val_error_cells,learning_rate,seconds";

class TrainEstimatorStage : public Stage {
 public:
  void Run(StageContext& ctx) override {
    const Params& p = ctx.params;
    // Under mpirun: every rank trains on its shard of each batch (the estimator sums the
    // gradients over the ranks); only rank 0 writes into the stage's folder.
    const Collective& job = ctx.collective;
    const bool writer = job.rank() == 0;
    const std::string name = p.GetString("estimator");
    PositionEstimator& estimator = ctx.components.Get<PositionEstimator>(name);
    auto* trainable = dynamic_cast<TrainableEstimator*>(&estimator);
    if (trainable == nullptr) {
      throw Error("estimator '" + name + "' (" + ctx.components.PluginOf(name) + ") does not learn; train_estimator needs one that does (e.g. imitation_cnn)");
    }
    fs::path dir = p.GetPath("dataset");
    if (dir.empty()) {
      auto it = ctx.artifacts.find("dataset");
      if (it == ctx.artifacts.end()) throw Error("parameter 'dataset' is empty and no earlier stage (collect) made one");
      dir = it->second;
    }
    const Dataset data = Dataset::Load(dir);
    if (data.size() < 10) throw Error(dir.string() + ": " + std::to_string(data.size()) + " frames are too few to train on");
    if (data.grid() != estimator.grid()) {
      throw Error(dir.string() + " is labelled on a " + std::to_string(data.grid()) + "x" + std::to_string(data.grid()) +
                  " grid, the estimator predicts " + std::to_string(estimator.grid()) + "x" + std::to_string(estimator.grid()));
    }
    std::vector<cv::Mat> images(data.size());
    for (size_t i = 0; i < data.size(); ++i) images[i] = data.Image(i);

    // Seeded split.
    std::vector<size_t> order(data.size());
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 split_rng(ctx.seed);
    std::shuffle(order.begin(), order.end(), split_rng);
    const size_t n_val = std::max<size_t>(1, size_t(p.GetDouble("validation_fraction") * data.size()));
    const std::vector<size_t> val(order.begin(), order.begin() + n_val);
    std::vector<size_t> train(order.begin() + n_val, order.end());

    const int64_t epochs = p.GetInt("epochs"), batch = p.GetInt("batch"), patience = p.GetInt("patience");
    if (batch < job.size()) {
      throw Error("parameter 'batch' is " + std::to_string(batch) + ", fewer frames than the job's " + std::to_string(job.size()) +
                  " ranks: each rank trains on its share of a batch (make 'batch' at least the number of ranks)");
    }
    double lr = p.GetDouble("learning_rate");
    AugmentOptions aug;
    aug.probability = p.GetDouble("augment");
    aug.brightness = p.GetDouble("brightness");
    aug.contrast_min = p.GetDouble("contrast_min");
    aug.salt_pepper = p.GetDouble("salt_pepper");

    // The checkpoint (network and optimiser, and where training is) is one folder, committed as a
    // whole after every epoch: a SIGKILL at any moment leaves the last one intact.
    FolderCommit checkpoint_dir(ctx.out_dir / "checkpoint");
    const fs::path checkpoint = checkpoint_dir.dir() / "checkpoint.bin", state_file = checkpoint_dir.dir() / "progress.json";
    const fs::path weights = ctx.out_dir / "weights.bin", metrics_path = ctx.out_dir / "metrics.csv";
    int64_t epoch = 0, best_epoch = -1, since_best = 0;
    double best = -1.0;
    trainable->BeginTraining(ctx.seed, lr);
    // Rank 0 puts the checkpoint folder right (an interrupted commit); then every rank reads it.
    char have_checkpoint = writer && ctx.resuming && checkpoint_dir.Recover() && fs::exists(checkpoint) && fs::exists(state_file);
    job.Broadcast(&have_checkpoint, 1);
    if (have_checkpoint) {
      trainable->LoadCheckpoint(checkpoint);
      // The checkpoint's own record of where training is: checked, since a hand-edited or damaged
      // file would otherwise be believed (epoch 999 of 20).
      const ProgressRecord st(state_file, "the stage's checkpoint/ folder");
      const double lr0 = lr;
      epoch = st.Int("epoch", 1, epochs, "from 1 to the stage's " + std::to_string(epochs) + " epochs");
      best_epoch = st.Int("best_epoch", 1, epoch, "from 1 to 'epoch' (" + std::to_string(epoch) + ")");
      since_best = st.Int("since_best", 0, epoch - best_epoch, "from 0 to " + std::to_string(epoch - best_epoch) + " ('epoch' - 'best_epoch')");
      best = st.Number("best", 0, 1, "an accuracy from 0 to 1");
      // The rate only ever halves from the stage's learning_rate.
      lr = st.Number("learning_rate", std::numeric_limits<double>::min(), lr0,
                     "a positive number no larger than the stage's learning_rate (" + nlohmann::json(lr0).dump() + ")");
      trainable->SetLearningRate(lr);
      if (writer) ResumeCsvRows(metrics_path, kMetricsHeader, epoch);  // epochs after the checkpoint are done again
      spdlog::info("train_estimator: resuming after epoch {} (best validation accuracy {:.4f})", epoch, best);
    } else if (writer) {
      if (ctx.resuming && fs::exists(checkpoint_dir.dir())) {
        spdlog::warn("{}: holds no whole checkpoint (checkpoint.bin and progress.json): the stage trains from its first epoch",
                     checkpoint_dir.dir().string());
      }
      std::ofstream(metrics_path) << kMetricsHeader << "\n";
    }
    std::ofstream metrics;
    if (writer) metrics.open(metrics_path, std::ios::app);
    spdlog::info("train_estimator: {} training and {} validation frames, batch {}, up to {} epochs", train.size(), val.size(), batch, epochs);
    if (job.size() > 1) spdlog::info("train_estimator: {} ranks, about {} frames of each batch on each", job.size(), batch / job.size());

    Progress progress("train_estimator", epochs);
    progress.Update(epoch);
    std::vector<cv::Mat> batch_images;
    std::vector<int> batch_cells;
    std::vector<ImagePoint> batch_points;
    bool stopped = false;
    // Under mpirun the ranks stop together at a batch they agreed on (below): a stop request
    // that reaches one rank after the epoch's last agreement waits for the next epoch's first, so
    // that every rank makes the same collective calls (the evaluation, the checkpoint's gather).
    bool agreed_stop = false;
    while (epoch < epochs && since_best < patience) {
      const auto start = std::chrono::steady_clock::now();
      std::mt19937_64 rng(ctx.seed ^ (0x9e3779b97f4a7c15ull * uint64_t(epoch + 1)));
      std::vector<size_t> shuffled = train;
      std::shuffle(shuffled.begin(), shuffled.end(), rng);
      double loss_sum = 0;
      int64_t batches = 0;
      for (size_t b = 0; b < shuffled.size(); b += size_t(batch)) {
        // Every rank must take every step (the gradients are summed over the ranks): a stop
        // request ends the epoch on all of them at the same batch.
        double stop = StopRequested() ? 1.0 : 0.0;
        if (job.size() > 1) {
          const PatientWaits patient;  // a rank the stop reached first waits for the others' batch
          job.AllreduceMax(&stop, 1);
        }
        if (stop > 0) {
          RequestStop();
          agreed_stop = true;
          break;
        }
        batch_images.clear();
        batch_cells.clear();
        batch_points.clear();
        // This rank's shard of the batch; each frame's augmentation drawn from its own seed (the
        // epoch and its place in the epoch), so that any number of ranks trains on the same frames.
        const size_t end = std::min(shuffled.size(), b + size_t(batch)), m = end - b;
        const size_t lo = b + m * size_t(job.rank()) / size_t(job.size()), hi = b + m * size_t(job.rank() + 1) / size_t(job.size());
        for (size_t i = lo; i < hi; ++i) {
          std::mt19937_64 frame_rng(ctx.seed ^ (0x9e3779b97f4a7c15ull * uint64_t(epoch + 1)) ^ (0xbf58476d1ce4e5b9ull * uint64_t(i + 1)));
          batch_images.push_back(Augment(images[shuffled[i]], aug, frame_rng));
          batch_cells.push_back(data.items()[shuffled[i]].cell);
          batch_points.push_back(data.items()[shuffled[i]].point);
        }
        loss_sum += trainable->TrainBatch(batch_images, batch_points, batch_cells);
        ++batches;
      }
      if (job.size() > 1 ? agreed_stop : StopRequested()) {  // the unfinished epoch is dropped; the checkpoint is the last whole one
        stopped = true;
        break;
      }
      ++epoch;
      const Evaluation e = Evaluate(estimator, name, ctx.components, data, images, val, job);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (writer) metrics << epoch << ',' << loss_sum / std::max<int64_t>(1, batches) << ',' << e.loss << ',' << e.accuracy << ','
              << e.accuracy_hand << ',' << e.accuracy_robot << ',' << e.within_one << ',' << e.error_cells << ','
              << lr << ',' << seconds << '\n' << std::flush;
      if (e.accuracy > best) {
        best = e.accuracy;
        best_epoch = epoch;
        since_best = 0;
        if (writer) trainable->SaveWeights(weights);
      } else {
        ++since_best;
        if (since_best % 3 == 0) {  // a plateau: halve the learning rate
          lr *= 0.5;
          trainable->SetLearningRate(lr);
        }
      }
      {
        // Every rank: the optimiser's shards to rank 0. Every rank comes (the epoch's end), one
        // the stop reached first too, however long rank 0 takes to save the best weights.
        const PatientWaits patient;
        trainable->PrepareCheckpoint();
      }
      if (writer) {
        const fs::path next = checkpoint_dir.Begin();
        trainable->SaveCheckpoint(next / "checkpoint.bin");
        WriteFileAtomic(next / "progress.json", nlohmann::json({{"epoch", epoch}, {"best", best}, {"best_epoch", best_epoch},
                                                                {"since_best", since_best}, {"learning_rate", lr}}).dump(2));
        checkpoint_dir.Commit();
      }
      char note[160];
      std::snprintf(note, sizeof note, "loss %.4f  val acc %.4f (%s)  best %.4f @%lld",
                    loss_sum / std::max<int64_t>(1, batches), e.accuracy, PerKind(e).c_str(), best,
                    static_cast<long long>(best_epoch));
      progress.Update(epoch, note);
    }
    if (!stopped) {
      {
        const PatientWaits patient;
        job.Barrier();  // rank 0 has written the best weights
      }
      // The best weights, for the final evaluation and the later stages. A stop request cuts the
      // 8 MB read short (mimic/files.h).
      bool loaded = false;
      try {
        if (fs::exists(weights)) trainable->LoadWeights(weights);
        loaded = true;
      } catch (const std::exception&) {
        if (!StopRequested()) throw;
      }
      // A stop after the last agreement (the last epoch's evaluation, its checkpoint, that read):
      // every rank stops here, before the final evaluation's sums.
      double stop = StopRequested() || !loaded ? 1.0 : 0.0;
      if (job.size() > 1) {
        const PatientWaits patient;
        job.AllreduceMax(&stop, 1);
      }
      if (stop > 0) {
        RequestStop();
        stopped = true;
      }
    }
    progress.Finish();
    metrics.close();
    ctx.result.stopped = stopped;
    if (stopped) {
      // Ctrl-C: the checkpoint and the best weights so far are on disk; no final evaluation (it
      // reads 8 MB of weights and every validation frame, which a stop request cuts short).
      if (writer) Plots(metrics_path, ctx.out_dir / "curves.png");
      ctx.result.outputs = {"metrics.csv", "curves.png", "checkpoint/"};
      return;
    }
    if (since_best >= patience && epoch < epochs) spdlog::info("train_estimator: no better for {} epochs; stopped early at epoch {}", patience, epoch);

    const Evaluation e = Evaluate(estimator, name, ctx.components, data, images, val, job);
    if (!writer) return;
    WritePng(ctx.out_dir / "confusion.png",
             HeatMap(e.confusion, "validation confusion, " + std::to_string(val.size()) + " frames", "true cell", "predicted cell"));
    Plots(metrics_path, ctx.out_dir / "curves.png");
    ctx.result.outputs = {"metrics.csv", "curves.png", "confusion.png", "weights.bin", "checkpoint/"};
    if (job.size() > 1) ctx.result.metrics["ranks"] = double(job.size());
    if (const auto* exportable = dynamic_cast<const ExportableEstimator*>(&estimator); exportable && p.GetBool("onnx")) {
      const std::string params = exportable->ExportOnnx(ctx.out_dir / "model.onnx");
      WriteFileAtomic(ctx.out_dir / "model.onnx.yaml",
                      "# onnx_estimator parameters that run model.onnx as '" + name + "' runs it:\n"
                      "plugin: onnx_estimator\nparams: " + params.substr(0, params.size() - 1) + ", model: model.onnx}\n");
      ctx.result.outputs.push_back("model.onnx");
      ctx.result.outputs.push_back("model.onnx.yaml");
      spdlog::info("train_estimator: model.onnx written; onnx_estimator runs it with params {}", params);
    }
    ctx.result.metrics.insert({{"epochs", double(epoch)},          {"best_epoch", double(best_epoch)},
                          {"val_accuracy", e.accuracy},       {"val_within_one", e.within_one},
                          {"val_error_cells", e.error_cells}, {"val_frames", double(val.size())},
                          {"train_frames", double(train.size())}});
    if (!std::isnan(e.accuracy_hand)) ctx.result.metrics["val_accuracy_hand"] = e.accuracy_hand;
    if (!std::isnan(e.accuracy_robot)) ctx.result.metrics["val_accuracy_robot"] = e.accuracy_robot;
    if (fs::exists(weights)) ctx.result.artifacts["weights"] = fs::absolute(weights).string();
    spdlog::info("train_estimator: validation accuracy {:.4f} ({}), within one cell {:.4f}, "
                 "soft-argmax error {:.3f} cells", e.accuracy, PerKind(e), e.within_one, e.error_cells);
  }

  // "hand 0.991 robot 0.975", leaving out a kind the validation frames do not have.
  static std::string PerKind(const Evaluation& e) {
    std::string s;
    char buf[32];
    if (!std::isnan(e.accuracy_hand)) s += (std::snprintf(buf, sizeof buf, "hand %.3f", e.accuracy_hand), buf);
    if (!std::isnan(e.accuracy_robot)) {
      s += (s.empty() ? "" : " ") + (std::snprintf(buf, sizeof buf, "robot %.3f", e.accuracy_robot), std::string(buf));
    }
    return s;
  }

  static void Plots(const fs::path& metrics_path, const fs::path& out) {
    Series loss{"train loss", {}, {}, PlotColour(0), {}}, val_loss{"validation loss", {}, {}, PlotColour(1), {}};
    Series acc{"validation accuracy", {}, {}, PlotColour(2), {}}, near{"within one cell", {}, {}, PlotColour(3), {}};
    for (const auto& row : ReadCsvRows(metrics_path)) {
      std::vector<double> f;
      for (const std::string& cell : row) f.push_back(cell.empty() ? NAN : std::atof(cell.c_str()));
      if (f.size() < 7) continue;
      for (Series* s : {&loss, &val_loss, &acc, &near}) s->x.push_back(f[0]);
      loss.y.push_back(f[1]);
      val_loss.y.push_back(f[2]);
      acc.y.push_back(f[3]);
      near.y.push_back(f[6]);
    }
    cv::Mat top = LinePlot({loss, val_loss}, "loss (cross-entropy)", "epoch", "loss");
    cv::Mat bottom = LinePlot({acc, near}, "validation accuracy", "epoch", "fraction");
    cv::Mat both;
    cv::vconcat(top, bottom, both);
    WritePng(out, both);
  }
};

}  // namespace

StageInfo TrainEstimatorStageInfo() {
  StageInfo info;
  info.name = "train_estimator";
  info.summary = "fit a trainable estimator (imitation_cnn) on a dataset; curves, confusion, best weights";
  ParamSchema& s = info.schema;
  s.Component("estimator", Interface::kEstimator, "the estimator to train (imitation_cnn)");
  s.Path("dataset", "the dataset folder; empty: the one the last collect stage made").Optional();
  s.Int("epochs", 30, "passes over the training frames, at most").Range(1, 100000);
  s.Int("batch", 32, "frames per optimisation step").Range(1, 4096);
  s.Double("learning_rate", 1e-3, "Adam's step size (halved after 3 epochs without progress)").Range(1e-7, 1);
  s.Int("patience", 8, "stop after this many epochs without a better validation accuracy").Range(1, 100000);
  s.Double("validation_fraction", 0.2, "share of the frames held out, chosen with the seed").Range(0.01, 0.9);
  s.Double("augment", 0.5, "probability of each augmentation").Range(0, 1);
  s.Double("brightness", 0.25, "brightness increase, up to this fraction of full scale").Range(0, 1);
  s.Double("contrast_min", 0.6, "contrast scaled by a factor in [contrast_min, 1]").Range(0.05, 1);
  s.Double("salt_pepper", 0.02, "up to this fraction of pixels set to black or white").Range(0, 0.5);
  s.Bool("onnx", true, "also write the best model as model.onnx (and model.onnx.yaml: the onnx_estimator parameters that run it), if the estimator can export itself");
  info.factory = [] { return std::make_unique<TrainEstimatorStage>(); };
  // `mimic check`: a dataset folder named but not there (found before the stages before it run).
  info.check = [](const Params& p, const ComponentKindOf&) {
    std::vector<ParamProblem> problems;
    const fs::path dir = p.GetPath("dataset");
    std::error_code ec;
    if (dir.empty()) return problems;
    if (!fs::exists(dir, ec)) {
      problems.push_back({"dataset", dir.string() + ": does not exist (a dataset is a folder; `mimic record` or a collect stage makes one)"});
    } else if (!fs::is_directory(dir, ec)) {
      problems.push_back({"dataset", dir.string() + ": is not a folder (a dataset is a folder of images/, labels.csv and manifest.json)"});
    }
    return problems;
  };
  info.collective = true;  // under mpirun: data-parallel over the ranks
  // On --resume after it finished: the estimator gets its best weights back (the stage's last act).
  info.restore = [](const Params& p, ComponentSet& components, const std::map<std::string, std::string>& artifacts) {
    const auto it = artifacts.find("weights");
    if (it == artifacts.end()) return;
    const std::string name = p.GetString("estimator");
    auto* trainable = dynamic_cast<TrainableEstimator*>(&components.Get<PositionEstimator>(name));
    if (trainable == nullptr) return;
    trainable->LoadWeights(it->second);
    spdlog::info("train_estimator: estimator '{}' has its trained weights again ({})", name, it->second);
  };
  return info;
}

}  // namespace mimic
