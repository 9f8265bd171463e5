#include "runner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <new>
#include <iostream>
#include <memory>

#include <sys/resource.h>
#include <unistd.h>

#include <mimic/stop.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/spdlog.h>

#include <mimic/files.h>
#include "run_folder.h"
#include "streams.h"
#include "watchdog.h"

#ifndef MIMIC_VERSION_STRING
#include <mimic/version.h>
#endif

#include <set>
#include <unordered_map>
#include <unordered_set>

namespace mimic {

namespace fs = std::filesystem;

void BuildComponents(const ValidatedPipeline& pipeline, ComponentSet& out, const fs::path& run_dir,
                     const Collective* collective) {
  std::vector<std::string> all;
  for (const ResolvedComponent& c : pipeline.components) all.push_back(c.name);
  BuildComponents(pipeline, out, all, run_dir, collective);
}

std::vector<Diagnostic> CheckReady(const ValidatedPipeline& pipeline, ComponentSet& components) {
  std::vector<Diagnostic> out;
  for (const ResolvedStage& s : pipeline.stages) {
    if (!s.info->ready) continue;
    std::vector<ParamProblem> problems;
    try {
      problems = s.info->ready(s.params, components);
    } catch (const std::exception& e) {
      problems.push_back({"", e.what()});
    }
    for (const ParamProblem& p : problems) {
      Diagnostic d;
      d.file = pipeline.spec.file.string();
      auto it = s.marks.find(p.param);
      d.mark = it != s.marks.end() ? it->second : s.mark;
      d.message = "stage '" + s.name + "' (" + s.info->name + "): " +
                  (p.param.empty() ? "" : "parameter '" + p.param + "': ") + p.message;
      out.push_back(std::move(d));
    }
  }
  return out;
}

void BuildComponents(const ValidatedPipeline& pipeline, ComponentSet& out, const std::vector<std::string>& only,
                     const fs::path& run_dir, const Collective* collective) {
  const int rank = collective ? collective->rank() : 0;
  // Everything `only` needs, transitively (a work list: linear in the pipeline's size).
  std::unordered_map<std::string, const ResolvedComponent*> by_name;
  for (const ResolvedComponent& c : pipeline.components) by_name.emplace(c.name, &c);
  for (const std::string& name : only) {
    if (!by_name.count(name)) throw Error("the pipeline has no component named '" + name + "'");
  }
  std::unordered_set<std::string> wanted(only.begin(), only.end());
  std::vector<std::string> todo(only.begin(), only.end());
  while (!todo.empty()) {
    const auto it = by_name.find(todo.back());
    todo.pop_back();
    if (it == by_name.end()) continue;
    for (const std::string& d : it->second->depends_on) {
      if (wanted.insert(d).second) todo.push_back(d);
    }
  }
  for (const ResolvedComponent& c : pipeline.components) {
    if (!wanted.count(c.name)) continue;
    const std::string where = "component '" + c.name + "' (plugin " + c.kind.info->name + " from " +
                              c.kind.plugin->path.string() + ")";
    // Rank 0 keeps the pipeline's seeds (a job of one is the run it always was).
    const uint64_t seed = rank == 0 ? c.seed : c.seed ^ (0x9e3779b97f4a7c15ull * uint64_t(rank) + 0x632be59bd9b4e019ull);
    ComponentContext context(c.name, c.kind.info->name, c.params, seed, pipeline.spec.base_dir,
                             [&out](const std::string& name) { return out.Find(name); }, run_dir, collective);
    try {
      out.Add(c.name, c.kind.info->name, CreateComponent(c.kind.plugin, *c.kind.info, context), c.kind.info, seed,
              c.depends_on);
    } catch (const std::exception& e) {
      throw Error(where + " failed to start: " + e.what());
    } catch (...) {
      throw Error(where + " failed to start: a non-standard exception");
    }
  }
}

namespace {

// "this machine has 23.4 GiB" (and the process's limit under `ulimit -v`), for out-of-memory messages.
std::string MemoryNote() {
  char text[160];
  const double gib = double(1ull << 30);
  std::snprintf(text, sizeof text, "this machine has %.1f GiB", double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE)) / gib);
  std::string note = text;
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    std::snprintf(text, sizeof text, ", this process may use %.1f GiB (ulimit -v)", double(limit.rlim_cur) / gib);
    note += text;
  }
  return note;
}

// `path` relative to `run_dir` when it lies inside it ("01_collect/dataset"), else as it is.
std::string InRunFolder(const fs::path& run_dir, const std::string& path) {
  std::error_code ec;
  const fs::path base = fs::absolute(run_dir, ec).lexically_normal();
  const fs::path p = fs::absolute(path, ec).lexically_normal();
  const fs::path rel = p.lexically_relative(base);
  if (rel.empty() || *rel.begin() == "..") return path;
  return rel.string();
}

// The inverse: a relative path in summary.json is inside the run folder.
std::string FromRunFolder(const fs::path& run_dir, const std::string& path) {
  const fs::path p(path);
  if (p.is_absolute()) return path;
  std::error_code ec;
  return (fs::absolute(run_dir, ec) / p).lexically_normal().string();
}

// What the components see of the job: the MPI job while a collective stage runs (every rank
// makes the same calls), one process of one while rank 0 runs a stage of its own alone (the
// policy that evaluate configures must not wait for ranks that are not there). The ranks on this
// machine are always the job's (threads per rank are chosen from them at construction).
class StageJob final : public Collective {
 public:
  explicit StageJob(const Collective& job) : job_(job) {}
  void set_active(bool active) { active_ = active; }
  int rank() const override { return active_ ? job_.rank() : 0; }
  int size() const override { return active_ ? job_.size() : 1; }
  int local_size() const override { return job_.local_size(); }
  void AllreduceSum(float* data, size_t n) const override { if (active_) job_.AllreduceSum(data, n); }
  void AllreduceSum(double* data, size_t n) const override { if (active_) job_.AllreduceSum(data, n); }
  void AllreduceMax(double* data, size_t n) const override { if (active_) job_.AllreduceMax(data, n); }
  void Broadcast(void* data, size_t bytes, int root) const override { if (active_) job_.Broadcast(data, bytes, root); }
  void Barrier() const override { if (active_) job_.Barrier(); }
  void ReduceScatterSum(float* data, size_t n) const override { if (active_) job_.ReduceScatterSum(data, n); }
  void AllGather(float* data, size_t n) const override { if (active_) job_.AllGather(data, n); }

 private:
  const Collective& job_;
  bool active_ = false;
};

// The pipeline cannot run with the components it built (a stage's `ready` check): exit status 2.
struct InvalidPipeline : Error {
  using Error::Error;
};

// Adds the run folder's log.txt to the default logger for the lifetime of the run.
class RunLog {
 public:
  explicit RunLog(const fs::path& file) {
    sink_ = std::make_shared<spdlog::sinks::basic_file_sink_mt>(file.string());
    sink_->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
    spdlog::default_logger()->sinks().push_back(sink_);
  }
  ~RunLog() {
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
    try {
      sink_->flush();  // throws spdlog_ex when the disk is full: never out of a destructor
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mimic: the run's log could not be written to the end: %s\n", e.what());
    }
  }

 private:
  std::shared_ptr<spdlog::sinks::basic_file_sink_mt> sink_;
};

// A rank other than 0 of an MPI job: its shard log in rank 0's run folder, the components built
// with its own seeds, and the collective stages run with rank 0, which says (a broadcast before
// each) which stage, in which folder, resuming or not, with which artifacts; the other stages
// are rank 0's alone. Rank 0 ends the job when it is done: every rank then leaves.
// "MPI: ..." for the log: what the stage's collective calls cost this rank.
std::string DescribeStats(const CollectiveStats& st) {
  return fmt::format("{} collective calls, {:.2f} s in them, {:.2f} s of it polling (waiting for the other ranks or for "
                     "MPI to move the numbers)", st.calls, st.seconds, st.waiting_seconds);
}

int RunFollower(const ValidatedPipeline& pipeline, const Collective& job, const RunOptions& options) {
  std::string dir;
  job.Broadcast(dir);
  if (dir.empty()) return kExitInvalid;  // rank 0 could not make the run folder: it says why
  const fs::path run_dir(dir);
  const std::string rank = std::to_string(job.rank());
  // The console is rank 0's; this rank's own messages go to its shard log, warnings to both.
  for (auto& sink : spdlog::default_logger()->sinks()) sink->set_level(spdlog::level::warn);
  RunLog log(run_dir / ("log.rank" + rank + ".txt"));
  spdlog::info("rank {} of {} (pid {}), run folder {}", rank, job.size(), ::getpid(), run_dir.string());
  spdlog::default_logger()->flush();
  StageJob stage_job(job);
  stage_job.set_active(true);  // a follower runs collective stages only
  ComponentSet components;
  BuildComponents(pipeline, components, fs::absolute(run_dir), &stage_job);
  std::map<std::string, std::string> artifacts;
  for (;;) {
    std::string text;
    {
      // Rank 0 decides what comes next, however long its own stages take: a stop request that
      // reached this rank waits for it (the next collective stage passes it on at its first
      // agreement).
      const PatientWaits patient;
      job.Broadcast(text);
    }
    const nlohmann::json m = nlohmann::json::parse(text);
    if (m.at("action") == "end") {
      if (options.agreed_end) options.agreed_end();
      return m.at("status").get<int>();
    }
    artifacts = m.at("artifacts").get<std::map<std::string, std::string>>();
    const size_t i = m.at("stage").get<size_t>();
    const ResolvedStage& s = pipeline.stages.at(i);
    if (m.at("action") == "restore") {  // a stage rank 0 skipped: what it left, put back here too
      s.info->restore(s.params, components, artifacts);
      continue;
    }
    StageResult result;
    StageContext context{s.name, s.params, s.seed, run_dir / m.at("folder").get<std::string>(), components,
                         result, artifacts, m.at("resuming").get<bool>(), job};
    spdlog::info("stage {}/{}: {} ({}){}", i + 1, pipeline.stages.size(), s.name, s.info->name,
                 context.resuming ? ", resuming" : "");
    if (options.collective_stats) options.collective_stats();  // from the stage's start
    try {
      s.info->factory()->Run(context);
    } catch (const std::exception& e) {
      throw Error("stage '" + s.name + "' (" + s.info->name + "): " + e.what());
    }
    if (options.collective_stats) spdlog::info("stage {}: MPI: {}", s.name, DescribeStats(options.collective_stats()));
  }
}

}  // namespace

int RunPipeline(const ValidatedPipeline& pipeline, const RunOptions& options) {
  if (options.resume && options.run_dir.empty()) throw Error("--resume needs the run folder");
  const Collective& job = options.collective ? *options.collective : SingleProcess();
  if (job.rank() != 0) return RunFollower(pipeline, job, options);
  std::unique_ptr<RunFolder> run_folder;
  try {
    run_folder = std::make_unique<RunFolder>(options.runs_root, pipeline.spec.name, options.run_dir, options.resume);
  } catch (const RunFolderRefused& e) {
    spdlog::error("{}", e.what());
    std::string none;
    job.Broadcast(none);
    return kExitInvalid;
  }
  {
    std::string dir = fs::absolute(run_folder->dir()).string();
    job.Broadcast(dir);
  }
  RunFolder& run = *run_folder;
  nlohmann::json& summary = run.summary();
  // A run killed before it wrote its first summary has nothing to resume: it starts afresh in
  // its folder (whatever a stage left there is picked up by that stage, as on any resume).
  bool resume = options.resume;
  if (resume && !fs::exists(run.dir() / "summary.json")) {
    spdlog::warn("{}: no summary.json (the run stopped before writing one): starting it in this folder",
                 run.dir().string());
    resume = false;
  }
  if (resume) {
    run.LoadSummary();
    std::string before;
    try {
      before = ReadFile(run.dir() / "pipeline.yaml", kMaxPipelineBytes);
    } catch (const Error& e) {
      throw RunFolderRefused(std::string(e.what()) + ": resume compares it with " + pipeline.spec.file.string() +
                             " (the run's own copy of its pipeline)");
    }
    if (before != pipeline.spec.text) {
      throw RunFolderRefused(pipeline.spec.file.string() + " has changed since the run in " + run.dir().string() +
                             " started; resume needs the same pipeline (start a new run instead)");
    }
  } else {
    WriteFileAtomic(run.dir() / "pipeline.yaml", pipeline.spec.text);
  }
  WriteFileAtomic(run.dir() / "resolved.yaml", ResolvedYaml(pipeline));
  RunLog log(run.dir() / "log.txt");
  spdlog::info("run folder: {}{}", run.dir().string(), resume ? " (resuming)" : "");
  if (!run.latest_problem().empty()) spdlog::warn("{}", run.latest_problem());
  if (job.size() > 1) {
    spdlog::info("MPI job of {} ranks; this is rank 0 (pid {}), the others log to log.rank<N>.txt", job.size(), ::getpid());
    summary["ranks"] = job.size();
  }
  if (options.open_streams) options.open_streams(run.dir());

  const nlohmann::json previous = resume ? summary.value("stages", nlohmann::json::array())
                                                 : nlohmann::json::array();
  summary["mimic_version"] = MIMIC_VERSION_STRING;
  summary["pipeline"] = pipeline.spec.name;
  summary["pipeline_file"] = fs::absolute(pipeline.spec.file).string();
  summary["seed"] = pipeline.spec.seed;
  if (!resume) summary["started"] = LocalTimestamp();
  summary["status"] = "running";
  summary.erase("error");
  summary["stages"] = nlohmann::json::array();
  for (size_t i = 0; i < pipeline.stages.size(); ++i) {
    const ResolvedStage& s = pipeline.stages[i];
    if (i < previous.size() && previous[i].value("name", "") == s.name) {
      summary["stages"].push_back(previous[i]);
    } else {
      summary["stages"].push_back({{"name", s.name}, {"stage", s.info->name}, {"status", "pending"}});
    }
  }
  run.WriteSummary();

  int status = kExitOk;
  std::string error;
  StageJob stage_job(job);
  ComponentSet components;
  // A failure no stage can catch (a stalled plugin): the watchdog's thread records it here
  // before the process ends.
  SetFatalHook([&](const std::string& message) {
    for (auto& entry : summary["stages"]) {
      if (entry.value("status", "") == "running") entry["status"] = "failed";
    }
    summary["status"] = "failed";
    summary["error"] = message;
    summary["finished"] = LocalTimestamp();
    run.WriteSummary();
  });
  struct ClearHook {
    ~ClearHook() { SetFatalHook(nullptr); }
  } clear_hook;
  std::map<std::string, std::string> artifacts;
  try {
    {
      StartupStopGuard guard(2.0, [&] {
        summary["status"] = "stopped";
        summary["finished"] = LocalTimestamp();
        run.WriteSummary();
      });
      BuildComponents(pipeline, components, fs::absolute(run.dir()), &stage_job);
    }
    spdlog::info("{} components built", components.size());
    if (const std::vector<Diagnostic> problems = CheckReady(pipeline, components); !problems.empty()) {
      for (const Diagnostic& d : problems) std::cerr << FormatDiagnostic(d) << "\n";
      throw InvalidPipeline(problems.front().message + (problems.size() > 1 ? " (and " + std::to_string(problems.size() - 1) + " more)" : ""));
    }
    for (size_t i = 0; i < pipeline.stages.size(); ++i) {
      if (StopRequested()) {
        status = kExitStopped;
        break;
      }
      const ResolvedStage& s = pipeline.stages[i];
      nlohmann::json& entry = summary["stages"][i];
      if (resume && entry.value("status", "") == "ok") {
        const nlohmann::json kept = entry.value("artifacts", nlohmann::json::object());
        std::map<std::string, std::string> own;
        for (const auto& item : kept.items()) {
          if (!item.value().is_string()) continue;
          own[item.key()] = artifacts[item.key()] = FromRunFolder(run.dir(), item.value().get<std::string>());
        }
        spdlog::info("stage {}/{}: {} finished before; skipped", i + 1, pipeline.stages.size(), s.name);
        if (s.info->restore) {  // what it left in the components, put back (on every rank)
          if (job.size() > 1) {
            std::string message = nlohmann::json({{"action", "restore"}, {"stage", i}, {"artifacts", own}}).dump();
            job.Broadcast(message);
          }
          try {
            s.info->restore(s.params, components, own);
          } catch (const std::exception& e) {
            throw Error("stage '" + s.name + "' (" + s.info->name + "), finished before: putting back what it left: " + e.what());
          }
        }
        continue;
      }
      const bool resuming = resume && entry.value("status", "pending") != "pending";
      StageResult result;
      const bool together = job.size() > 1 && s.info->collective;
      stage_job.set_active(together);
      StageContext context{s.name, s.params, s.seed, run.StageDir(i, s.name), components,
                           result, artifacts, resuming, together ? job : SingleProcess()};
      if (together) {  // the other ranks run it too
        std::string message = nlohmann::json({{"action", "run"}, {"stage", i}, {"resuming", resuming},
                                               {"folder", context.out_dir.filename().string()}, {"artifacts", artifacts}}).dump();
        job.Broadcast(message);
      }
      entry["status"] = "running";
      entry["folder"] = context.out_dir.filename().string();
      run.WriteSummary();
      spdlog::info("stage {}/{}: {} ({}){}", i + 1, pipeline.stages.size(), s.name, s.info->name,
                   resuming ? ", resuming" : "");
      const bool measured = together && options.collective_stats;
      if (measured) options.collective_stats();  // from the stage's start
      const auto start = std::chrono::steady_clock::now();
      StreamBus::Global().SetStage(s.name);
      try {
        s.info->factory()->Run(context);
      } catch (const std::bad_alloc&) {
        // What ran out, not a bare "std::bad_alloc".
        entry["status"] = "failed";
        throw Error("stage '" + s.name + "' (" + s.info->name + "): ran out of memory (an allocation failed; " +
                    MemoryNote() + "); make what it builds smaller (a network's sizes, a batch), or free memory, "
                    "then continue with: mimic run --resume " + run.dir().string());
      } catch (const std::exception& e) {
        // A stage that gave up on a stop request (e.g. a large read it was asked to cut short)
        // stopped; it did not fail.
        entry["status"] = StopRequested() ? "stopped" : "failed";
        throw Error("stage '" + s.name + "' (" + s.info->name + "): " + e.what());
      }
      entry["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      entry["metrics"] = result.metrics;
      if (measured) {
        const CollectiveStats st = options.collective_stats();
        entry["mpi"] = {{"calls", st.calls}, {"seconds", st.seconds}, {"waiting_seconds", st.waiting_seconds}};
        spdlog::info("stage {}: MPI: {}", s.name, DescribeStats(st));
      }
      entry["outputs"] = result.outputs;
      // Paths inside the run folder are kept relative to it, so that a copied or moved run
      // folder resumes with its own files.
      entry["artifacts"] = nlohmann::json::object();
      for (const auto& [name, path] : result.artifacts) entry["artifacts"][name] = InRunFolder(run.dir(), path);
      for (const auto& [name, path] : result.artifacts) artifacts[name] = path;
      entry["status"] = result.stopped || StopRequested() ? "stopped" : "ok";
      run.WriteSummary();
      if (result.stopped || StopRequested()) {
        status = kExitStopped;
        break;
      }
    }
  } catch (const InvalidPipeline& e) {
    error = e.what();
    status = kExitInvalid;
  } catch (const std::exception& e) {
    components.StopRobots();
    error = e.what();
    if (StopRequested()) {
      // Interrupted while starting (a model still loading): a stop, not a failure.
      spdlog::warn("{}", error);
      status = kExitStopped;
    } else {
      spdlog::error("{}", error);
      status = kExitFailed;
    }
  }
  summary["finished"] = LocalTimestamp();
  summary["status"] = status == kExitOk        ? "ok"
                      : status == kExitStopped ? "stopped"
                      : status == kExitInvalid ? "invalid"
                                               : "failed";
  if (!error.empty()) summary["error"] = error;
  run.WriteSummary();
  // Done, or stopped at a point the ranks agreed on (a stage that returned stopped; the other
  // ranks wait for the next message): every rank ends with this status. Otherwise (a failure, an
  // interrupted wait) the others may be anywhere, and the host ends the whole job (Job::End).
  if (job.size() > 1 && (status == kExitOk || (status == kExitStopped && error.empty()))) {
    std::string message = nlohmann::json({{"action", "end"}, {"status", status}}).dump();
    job.Broadcast(message);
    if (options.agreed_end) options.agreed_end();
  }
  if (status == kExitStopped) {
    spdlog::warn("stopped on request; everything written so far is kept. Continue with: mimic run --resume {}",
                 run.dir().string());
  }
  spdlog::info("report: {}", (run.dir() / "summary.json").string());
  return status;
}

}  // namespace mimic
