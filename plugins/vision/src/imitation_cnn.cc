#include "imitation_cnn.h"

#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>

#include <mimic/files.h>

#include <cmath>
#include <thread>

#include <mimic/nn/blob_file.h>
#include <mimic/nn/kernels.h>
#include <mimic/nn/onnx.h>
#include <opencv2/imgproc.hpp>

namespace mimic::vision {

ParamSchema ImitationCnn::Schema() {
  ParamSchema s;
  s.Int("grid", 5, "cells per side of the output grid (25 outputs for 5)").Range(1, 16);
  s.Int("input", 64, "frames are resized to input x input; a multiple of 4").Range(16, 512).Unit("px");
  s.DoubleList("channels", {16, 32, 64}, "output channels of the three convolutions").Size(3).Range(1, 512);
  s.DoubleList("kernels", {5, 5, 3}, "kernel sizes of the three convolutions (odd)").Size(3).Range(1, 11);
  s.Int("hidden", 128, "units of the first fully connected layer").Range(1, 4096);
  s.Double("weight_decay", 0.0, "L2 penalty added to the gradients").Range(0, 1);
  s.Int("subcells", 1,
        "split each grid cell into subcells x subcells outputs: the network learns a finer heat map, whose "
        "probabilities are summed into the grid's cells; the point is the map's expected position. "
        "1: one output per cell (the paper)")
      .Range(1, 8);
  s.Double("label_sigma", 0.35, "train on soft targets: a Gaussian of this width (in output cells: grid cells "
                                "over subcells) around the labelled point over the output cells' centres; "
                                "0: the labelled cell only (the paper)")
      .Range(0, 5);
  s.Double("point_loss", 0.0,
           "add this weight times the mean absolute error of the map's expected point (u and v, in grid cells) "
           "to the loss: a first-order signal for the point's sub-cell position, which the cross-entropy "
           "alone gives only weakly (integral regression); 0: off")
      .Range(0, 100);
  s.Double("average", 0.0,
           "keep an exponential moving average of the weights with this decay per training step (e.g. 0.998: "
           "about the last 500 steps) and use it to locate, validate and save; 0: the trained weights themselves")
      .Range(0, 0.99999);
  s.Int("threads", 0, "threads a training batch is shared among (its convolutions); 0: one per core this process may "
                      "use (under mpirun: the cores it is bound to, or this machine's cores shared among its ranks)")
      .Range(0, 256);
  s.String("inference", "fp32",
           "arithmetic of Locate: fp32, or bf16 (AVX512_BF16 dot products with fp32 sums: ~2.6x faster, "
           "probabilities within ~1e-2)")
      .Choices({"fp32", "bf16"});
  s.String("training", "fp32",
           "arithmetic of the convolutions in training: fp32, or bf16 (operands rounded to bf16, sums and "
           "gradients in fp32: on AMX tiles 1.4-1.75x faster a step; needs AVX512_BF16 or AMX), or auto (bf16 where "
           "the kernels run on AMX tiles, fp32 elsewhere: without AMX bf16 is slower than fp32)")
      .Choices({"fp32", "bf16", "auto"});
  s.Path("weights", "weights to load at start (from train_estimator); empty: untrained").Optional();
  return s;
}

TrainingMemory ImitationCnn::EstimateTrainingMemory(const Params& p, int64_t batch, int threads) {
  TrainingMemory m;
  const auto& ch = p.GetDoubles("channels");
  const auto& k = p.GetDoubles("kernels");
  if (ch.size() != 3 || k.size() != 3) return m;
  const double input = double(p.GetInt("input")), hidden = double(p.GetInt("hidden"));
  const double outputs = double(p.GetInt("grid") * p.GetInt("subcells"));
  m.parameters = 3 * ch[0] * k[0] * k[0] + ch[0] + ch[0] * ch[1] * k[1] * k[1] + ch[1] + ch[1] * ch[2] * k[2] * k[2] +
                 ch[2] + ch[2] * (input / 4) * (input / 4) * hidden + hidden + hidden * outputs * outputs +
                 outputs * outputs;
  // Weights, gradients and Adam's two moments, again for the moving average's copy.
  m.weights = m.parameters * sizeof(float) * 4 * (p.GetDouble("average") > 0 ? 2 : 1);
  // One frame's activations: every layer's output (conv, ReLU, pool at each size; the pools'
  // arg-max as ints), each with its gradient in the backward pass, and the copies the
  // convolutions reorder their operands into (oneDNN's blocked layouts), forward and backward.
  const double s0 = input * input, s1 = s0 / 4, s2 = s0 / 16;
  const double outs = 3 * s0 + ch[0] * s0 * 2 + ch[0] * s1 * 2 + ch[1] * s1 * 2 + ch[1] * s2 * 2 + ch[2] * s2 * 3 +
                      2 * hidden + 2 * outputs * outputs;
  const double reorders = 3 * s0 + ch[0] * s0 + ch[0] * s1 + ch[1] * s1 + ch[1] * s2 + ch[2] * s2;
  m.per_frame = (2 * outs + 2 * reorders) * sizeof(float);
  // Per thread, each convolution's im2col block and its gradient: at least one output row of
  // (in channels x kernel x kernel) columns (layers.cc keeps blocks near 256 KB, never less than a row).
  const double in_c[3] = {3, ch[0], ch[1]}, width[3] = {input, input / 2, input / 4};
  double block = 0;
  for (int i = 0; i < 3; ++i) block = std::max(block, 2 * std::max(65536.0, width[i] * in_c[i] * k[i] * k[i]));
  m.workspace = block * sizeof(float) * std::max(1, threads);
  return m.For(batch);
}

TrainingMemory TrainingMemory::For(int64_t frames) const {
  TrainingMemory m = *this;
  m.batch = frames;
  m.total = weights + double(frames) * per_frame + workspace;
  return m;
}

namespace {
// The memory this process may use: the machine's, or less under `ulimit -v`.
double MachineMemory(bool* limited = nullptr) {
  double memory = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE));
  rlimit limit{};
  if (limited) *limited = false;
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY && double(limit.rlim_cur) < memory) {
    memory = double(limit.rlim_cur);  // ulimit -v: what this process may have
    if (limited) *limited = true;
  }
  return memory;
}
}  // namespace

std::string TrainingMemory::Describe(double memory, bool limited) const {
  char text[640];
  std::snprintf(text, sizeof text,
                "a network of these sizes has %.3g parameters and its training (for these 'input', 'channels', "
                "'kernels' and 'hidden') needs about %.1f GiB for a batch of %lld frame%s (%.1f GiB of weights, gradients and "
                "optimiser state, %.2f GiB of activations per frame, %.2f GiB of convolution workspace), more than "
                "%s %.1f GiB%s",
                parameters, total / double(1ull << 30), static_cast<long long>(batch), batch == 1 ? "" : "s",
                weights / double(1ull << 30), per_frame / double(1ull << 30), workspace / double(1ull << 30),
                limited ? "the" : "this machine's", memory / double(1ull << 30),
                limited ? " this process may use (ulimit -v)" : "");
  return text;
}

std::vector<ParamProblem> ImitationCnn::Preflight(const Params& p) {
  std::vector<ParamProblem> problems;
  // The least any training needs: one frame at a time, on one thread (train_estimator's `batch`
  // is checked against the same estimate when training starts).
  const TrainingMemory need = EstimateTrainingMemory(p, 1, 1);
  bool limited = false;
  const double memory = MachineMemory(&limited);
  if (memory > 0 && need.total > memory) {
    problems.push_back({"hidden", need.Describe(memory, limited) + "; make 'input', 'channels', 'kernels' or 'hidden' smaller"});
  }
  const std::filesystem::path weights = p.GetPath("weights");
  if (!weights.empty()) {
    if (const std::string why = WhyNotAFile(weights); !why.empty()) problems.push_back({"weights", weights.string() + " " + why});
  }
  return problems;
}

namespace {
// "One per core": the cores this process may run on (mpirun binds each rank to its own), or, when
// it may use them all, the machine's cores shared among the job's ranks on it.
int DefaultThreads(const Collective& job) {
  const int machine = int(std::max(1u, std::thread::hardware_concurrency()));
  cpu_set_t set;
  CPU_ZERO(&set);
  const int allowed = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : machine;
  if (allowed < machine) return std::max(1, allowed);
  return std::max(1, machine / std::max(1, job.local_size()));
}
}  // namespace

ImitationCnn::ImitationCnn(const ComponentContext& ctx) : job_(&ctx.collective()) {
  const Params& p = ctx.params();
  grid_ = static_cast<int>(p.GetInt("grid"));
  input_ = static_cast<int>(p.GetInt("input"));
  weight_decay_ = p.GetDouble("weight_decay");
  label_sigma_ = p.GetDouble("label_sigma");
  point_loss_ = p.GetDouble("point_loss");
  subcells_ = static_cast<int>(p.GetInt("subcells"));
  outputs_ = grid_ * subcells_;
  const std::string where = "component '" + ctx.name() + "' (imitation_cnn)";
  if (input_ % 4 != 0) throw Error(where + ": parameter 'input' must be a multiple of 4, got " + std::to_string(input_));
  const auto& ch = p.GetDoubles("channels");
  const auto& k = p.GetDoubles("kernels");
  for (double kk : k) {
    if (int(kk) % 2 == 0) throw Error(where + ": parameter 'kernels' must hold odd sizes, got " + std::to_string(int(kk)));
  }
  auto make = [&] {
    const int c1 = int(ch[0]), c2 = int(ch[1]), c3 = int(ch[2]);
    auto net = std::make_unique<nn::Network>();
    net->Add<nn::Conv2d>(3, c1, int(k[0]), 1, int(k[0]) / 2);
    net->Add<nn::ReLU>();
    net->Add<nn::MaxPool2d>(2);
    net->Add<nn::Conv2d>(c1, c2, int(k[1]), 1, int(k[1]) / 2);
    net->Add<nn::ReLU>();
    net->Add<nn::MaxPool2d>(2);
    net->Add<nn::Conv2d>(c2, c3, int(k[2]), 1, int(k[2]) / 2);
    net->Add<nn::ReLU>();
    net->Add<nn::Flatten>();
    net->Add<nn::Linear>(c3 * (input_ / 4) * (input_ / 4), int(p.GetInt("hidden")));
    net->Add<nn::ReLU>();
    net->Add<nn::Linear>(int(p.GetInt("hidden")), outputs_ * outputs_, nn::Init::kXavier);
    net->Build({3, input_, input_});
    return net;
  };
  net_ = make();
  net_->Initialize(ctx.seed());
  average_decay_ = p.GetDouble("average");
  if (average_decay_ > 0) {
    average_ = make();
    average_->CopyFrom(*net_);
  }
  const int threads = static_cast<int>(p.GetInt("threads"));
  net_->SetThreads(threads > 0 ? threads : DefaultThreads(*job_));
  if (average_) average_->SetThreads(net_->threads());
  memory_ = EstimateTrainingMemory(p, 1, net_->threads());
  const std::string training = p.GetString("training");
  if (training == "bf16" || (training == "auto" && nn::ActiveKernels() == nn::Kernels::kAmx)) {
    try {
      net_->SetPrecision(nn::Precision::kBf16);
    } catch (const Error& e) {
      throw Error(where + ": parameter 'training' is bf16: " + e.what());
    }
  }
  const std::filesystem::path weights = p.GetPath("weights");
  if (!weights.empty()) LoadWeights(weights);
  if (p.GetString("inference") == "bf16") {
    try {
      fast_ = std::make_unique<nn::Inference>(inference(), nn::Precision::kBf16);  // says what the CPU lacks
    } catch (const Error& e) {
      throw Error(where + ": parameter 'inference' is bf16: " + e.what());
    }
  } else {
    fast_ = std::make_unique<nn::Inference>(inference());
  }
}

void ImitationCnn::Preprocess(const cv::Mat& image, int index, nn::Tensor& batch) {
  if (image.cols == input_ && image.rows == input_) {
    resized_ = image;
  } else {
    cv::resize(image, resized_, cv::Size(input_, input_), 0, 0, cv::INTER_AREA);
  }
  resized_.convertTo(floats_, CV_32FC3, 1.0 / 255.0);
  cv::Scalar mean, stddev;
  cv::meanStdDev(floats_.reshape(1), mean, stddev);
  const float m = float(mean[0]);
  const float inv = 1.0f / std::max(float(stddev[0]), 1.0f / std::sqrt(float(floats_.total() * 3)));
  const int hw = input_ * input_;
  for (int y = 0; y < input_; ++y) {
    const cv::Vec3f* row = floats_.ptr<cv::Vec3f>(y);
    for (int x = 0; x < input_; ++x) {
      const Eigen::Index r = Eigen::Index(index) * hw + y * input_ + x;
      // BGR in OpenCV; channels 0, 1, 2 of the tensor are R, G, B.
      batch.m(r, 0) = (row[x][2] - m) * inv;
      batch.m(r, 1) = (row[x][1] - m) * inv;
      batch.m(r, 2) = (row[x][0] - m) * inv;
    }
  }
}

Status ImitationCnn::Locate(const Frame& frame, Estimate& out) {
  if (frame.image.empty() || frame.image.type() != CV_8UC3) {
    return Status::Failure("imitation_cnn needs an 8-bit BGR image");
  }
  one_.Resize(1, inference().input_shape());
  Preprocess(frame.image, 0, one_);
  if (stale_) {
    fast_->Refresh();
    stale_ = false;
  }
  const nn::Tensor& logits = fast_->Forward(one_);
  nn::Softmax(logits.m, probs_);
  if (!probs_.allFinite()) return Status::Failure("imitation_cnn: the network's output is not finite");
  out.grid = grid_;
  if (subcells_ == 1) {
    out.probs.resize(size_t(grid_) * grid_);
    for (int i = 0; i < grid_ * grid_; ++i) out.probs[i] = probs_(0, i);
    CompleteEstimate(out);
    return Status::Ok();
  }
  // A finer heat map: each grid cell sums its subcells; the point is the map's own expectation.
  EstimateFromMap(probs_.data(), outputs_, outputs_, grid_, out);
  return Status::Ok();
}

void ImitationCnn::BeginTraining(uint64_t seed, double learning_rate) {
  nn::AdamOptions options;
  options.learning_rate = learning_rate;
  options.weight_decay = weight_decay_;
  options.threads = net_->threads();  // the update's passes over 2 M weights, shared like the batch
  adam_ = std::make_unique<nn::Adam>(net_->Parameters(), options);
  sharded_ = std::make_unique<nn::ShardedAdam>(*job_, *adam_);
  // Under mpirun every rank starts from rank 0's weights (each rank's own seed drew others).
  nn::BroadcastParameters(*job_, net_->Parameters());
  if (average_ && job_->size() > 1) average_->CopyFrom(*net_);
  stale_ = true;
}

double ImitationCnn::TrainBatch(const std::vector<cv::Mat>& images, const std::vector<ImagePoint>& points,
                               const std::vector<int>& cells) {
  if (!adam_) throw Error("imitation_cnn: TrainBatch before BeginTraining");
  if (images.size() != cells.size() || images.size() != points.size() || (images.empty() && job_->size() == 1)) {
    throw Error("imitation_cnn: a batch needs as many points and cells as images");
  }
  const int n = static_cast<int>(images.size());
  if (n > checked_batch_) {  // before the first batch of this size allocates its activations
    const TrainingMemory need = memory_.For(n);
    bool limited = false;
    const double memory = MachineMemory(&limited);
    if (memory > 0 && need.total > memory) {
      throw Error("imitation_cnn: " + need.Describe(memory, limited) + "; make train_estimator's 'batch' or the network smaller");
    }
    checked_batch_ = n;
  }
  // Under mpirun: this rank's share of the global batch (its frames over all ranks' frames). Its
  // loss's gradient is scaled by it before the backward pass, so that the sum of the ranks'
  // gradients (in place, SumAndStep) is the mean over the global batch: no pass over the
  // 2.1 M gradients to weight or average them (nn::GradientSum's two: 2.7 ms a step here).
  float share = 1.0f;
  if (job_->size() > 1) {
    double frames = n;
    job_->AllreduceSum(&frames, 1);
    if (!(frames > 0)) throw Error("imitation_cnn: a training step with no frames on any of the " + std::to_string(job_->size()) + " ranks");
    share = float(n / frames);
  }
  if (n == 0) {  // this rank's shard of a batch smaller than the job: it takes the others' step
    net_->ZeroGrad();
    return SumAndStep(0.0);
  }
  batch_.Resize(n, net_->input_shape());
  for (int i = 0; i < n; ++i) Preprocess(images[i], i, batch_);
  net_->ZeroGrad();
  const nn::Tensor& logits = net_->Forward(batch_);
  double loss;
  const int k = outputs_;
  if (label_sigma_ > 0) {
    targets_.resize(n, k * k);
    const double s2 = 2.0 * label_sigma_ * label_sigma_;
    for (int i = 0; i < n; ++i) {
      for (int c = 0; c < k * k; ++c) {
        const ImagePoint centre = CellCenter(c, k);
        const double du = (centre.u - points[i].u) * k, dv = (centre.v - points[i].v) * k;
        targets_(i, c) = float(std::exp(-(du * du + dv * dv) / s2));
      }
      targets_.row(i) /= targets_.row(i).sum();
    }
    loss = nn::SoftmaxCrossEntropy(logits.m, targets_, &grad_logits_);
  } else if (subcells_ == 1) {
    loss = nn::SoftmaxCrossEntropy(logits.m, cells, &grad_logits_);
  } else {
    fine_cells_.resize(size_t(n));
    for (int i = 0; i < n; ++i) fine_cells_[size_t(i)] = CellOf(points[i].u, points[i].v, k);
    loss = nn::SoftmaxCrossEntropy(logits.m, fine_cells_, &grad_logits_);
  }
  if (point_loss_ > 0) {
    point_targets_.resize(n, 2);
    for (int i = 0; i < n; ++i) point_targets_.row(i) << float(points[i].u * grid_), float(points[i].v * grid_);
    loss += point_loss_ * nn::HeatmapPointL1(logits.m, k, grid_, point_targets_, &grad_point_);
    grad_logits_ += float(point_loss_) * grad_point_;
  }
  grad_.Resize(n, net_->output_shape());
  grad_.m = grad_logits_;
  if (share != 1.0f) grad_.m *= share;
  net_->Backward(grad_);
  return SumAndStep(loss * share);
}

double ImitationCnn::SumAndStep(double loss) {
  if (job_->size() > 1) {
    // The mean gradient (and loss) over every rank's shard of the global batch: the fully
    // connected layer's 2.1 M gradients reduce-scattered in place (this rank's shard of them
    // summed, ZeRO stage 1: nn::ShardedAdam), the other parameters' and the loss in one sum.
    float loss_share = float(loss);
    sharded_->SumGradients({&loss_share});
    loss = loss_share;
  }
  return Step(loss);
}

double ImitationCnn::Step(double loss) {
  if (!std::isfinite(loss)) throw Error("imitation_cnn: the training loss is " + std::to_string(loss) + "; stopping (lower the learning rate?)");
  sharded_->Step();  // one rank: Adam's step; more: each its shard, then the new weights all-gathered
  // Every 100 steps, as Baselines: the same weights on every rank, or the job stops.
  if (job_->size() > 1 && adam_->steps() % 100 == 0 && !job_->SameOnEveryRank(nn::HashParameters(net_->Parameters()))) {
    throw Error("imitation_cnn: after step " + std::to_string(adam_->steps()) + " the weights differ between the " +
                std::to_string(job_->size()) + " ranks of the MPI job (a rank that skipped a step, or a reduction "
                "that is not the same on every rank)");
  }
  if (average_) {
    // Early steps count more (the average would otherwise remember the random start for long):
    // the decay grows as (1 + t) / (10 + t) up to its value, as TensorFlow's moving average.
    const double t = double(adam_->steps());
    average_->SoftUpdateFrom(*net_, float(1.0 - std::min(average_decay_, (1.0 + t) / (10.0 + t))));
  }
  stale_ = true;
  return loss;
}

void ImitationCnn::SetLearningRate(double learning_rate) {
  if (adam_) adam_->set_learning_rate(learning_rate);
}

void ImitationCnn::SaveWeights(const std::filesystem::path& path) const { inference().Save(path); }
void ImitationCnn::LoadWeights(const std::filesystem::path& path) {
  net_->Load(path);
  if (average_) average_->CopyFrom(*net_);
  stale_ = true;
}

std::string ImitationCnn::ExportOnnx(const std::filesystem::path& path) const {
  nn::OnnxExportOptions o;
  o.input_name = "image";
  o.output_name = "logits";
  o.graph_name = "imitation_cnn";
  const std::string size = std::to_string(input_), cells = std::to_string(outputs_ * outputs_);
  const std::string map = std::to_string(outputs_) + "x" + std::to_string(outputs_);
  o.doc = "mimic imitation_cnn: input 1x3x" + size + "x" + size + " RGB, each image scaled to [0, 1] then standardised " +
          "(minus its mean, over its standard deviation, both over all pixels and channels); output " + cells +
          (subcells_ == 1 ? " logits, one per cell of a " + map + " grid, row-major from the top left"
                          : " logits as a 1x1x" + map + " heat map over the image (softmax over all of them; each " +
                                std::to_string(subcells_) + "x" + std::to_string(subcells_) + " block is one cell of the " +
                                std::to_string(grid_) + "x" + std::to_string(grid_) + " grid)");
  if (subcells_ > 1) o.output_shape = {1, 1, outputs_, outputs_};
  o.metadata = {{"mimic.estimator", "imitation_cnn"}, {"mimic.grid", std::to_string(grid_)}, {"mimic.subcells", std::to_string(subcells_)},
                {"mimic.input", size}, {"mimic.normalize", "per_image"}, {"mimic.channels", "rgb"}};
  nn::ExportOnnx(inference(), path, o);
  return "{width: " + size + ", height: " + size + ", channels: rgb, normalize: per_image, output: " +
         (subcells_ == 1 ? "logits" : "heatmap") + ", grid: " + std::to_string(grid_) + "}";
}

void ImitationCnn::SaveCheckpoint(const std::filesystem::path& path) const {
  if (!adam_) throw Error("imitation_cnn: no training state to checkpoint");
  std::vector<std::pair<std::string, const nn::Matrix*>> blobs;
  const auto params = net_->Parameters();
  for (size_t i = 0; i < params.size(); ++i) blobs.emplace_back("param." + std::to_string(i), &params[i]->value);
  std::vector<nn::Parameter*> averaged;
  if (average_) averaged = average_->Parameters();
  for (size_t i = 0; i < averaged.size(); ++i) blobs.emplace_back("average." + std::to_string(i), &averaged[i]->value);
  for (const auto& s : adam_->State()) blobs.push_back(s);
  nn::Matrix steps(1, 1);
  steps(0, 0) = float(adam_->steps());
  blobs.emplace_back("adam.t", &steps);
  nn::SaveBlobFile(path, "checkpoint", net_->Describe(), blobs);
}

void ImitationCnn::PrepareCheckpoint() {
  if (sharded_) sharded_->GatherState();
}

void ImitationCnn::LoadCheckpoint(const std::filesystem::path& path) {
  const nn::BlobFile file = nn::LoadBlobFile(path);
  if (file.description != net_->Describe()) {
    throw Error(path.string() + ": a checkpoint of the network \"" + file.description + "\", not \"" + net_->Describe() + "\"");
  }
  const auto params = net_->Parameters();
  for (size_t i = 0; i < params.size(); ++i) {
    const nn::Matrix* m = file.Find("param." + std::to_string(i));
    if (m == nullptr || m->rows() != params[i]->value.rows() || m->cols() != params[i]->value.cols()) {
      throw Error(path.string() + ": parameter " + std::to_string(i) + " is missing or has the wrong shape");
    }
    params[i]->value = *m;
  }
  if (average_) {
    // A checkpoint written without `average` starts the average at its weights.
    average_->CopyFrom(*net_);
    const auto averaged = average_->Parameters();
    for (size_t i = 0; i < averaged.size(); ++i) {
      const nn::Matrix* m = file.Find("average." + std::to_string(i));
      if (m == nullptr) continue;
      if (m->rows() != averaged[i]->value.rows() || m->cols() != averaged[i]->value.cols()) {
        throw Error(path.string() + ": averaged parameter " + std::to_string(i) + " has the wrong shape");
      }
      averaged[i]->value = *m;
    }
  }
  stale_ = true;
  if (!adam_) BeginTraining(0, 1e-3);
  const nn::Matrix* t = file.Find("adam.t");
  adam_->SetState(t ? int64_t((*t)(0, 0)) : 0, file.blobs);
}

}  // namespace mimic::vision
