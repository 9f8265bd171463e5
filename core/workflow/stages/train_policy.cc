// The `train_policy` stage: the learning loop (episode_loop.h) with learning, for any task:
// episodes of the task's length, the explorer (the paper's heuristic, or noise) fading as
// training goes on, metrics.csv per episode (the return, each reward term, the task's metrics,
// the noise-free evaluations), curves.png, a checkpoint every few episodes (Ctrl-C and --resume
// safe), the policy saved for evaluate.
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include <mimic/csv.h>
#include <mimic/files.h>
#include <mimic/image_io.h>
#include <mimic/progress.h>
#include <mimic/stop.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "builtin_stages.h"
#include "workflow/loop_stage.h"
#include "workflow/plot.h"
#include "workflow/progress_record.h"

namespace mimic {

namespace fs = std::filesystem;

namespace {

// Updates between two agreements on a stop within a round under mpirun (train_policy's loop).
constexpr int64_t kStopCheck = 50;

// metrics.csv's columns for a task's layout.
std::vector<std::string> Columns(const TaskLayout& layout) {
  std::vector<std::string> c = {"episode", "steps", "return"};
  for (const std::string& t : layout.reward_terms) c.push_back("reward_" + t);
  c.insert(c.end(), {"success", "success_step", "terminated"});
  for (const std::string& m : layout.metrics) c.push_back(m);
  c.insert(c.end(), {"critic_loss", "actor_q", "seconds", "eval_return", "eval_std_return", "eval_success_rate"});
  for (const std::string& m : layout.metrics) c.push_back("eval_" + m);
  return c;
}

// One panel per quantity: the return, the reward terms, and each task metric (training and
// noise-free evaluation); two panels a row.
void Curves(const fs::path& metrics_path, const fs::path& out) {
  const std::vector<std::string> header = ReadCsvHeader(metrics_path);
  const std::vector<std::vector<std::string>> rows = ReadCsvRows(metrics_path);
  if (rows.empty()) return;
  auto column = [&](const std::string& name) {
    Series s{name, {}, {}, PlotColour(0), {}};
    const auto it = std::find(header.begin(), header.end(), name);
    const auto steps = std::find(header.begin(), header.end(), "steps");
    if (it == header.end() || steps == header.end()) return s;
    const size_t c = size_t(it - header.begin()), x = size_t(steps - header.begin());
    for (size_t r = 0; r < rows.size(); ++r) {
      if (c >= rows[r].size() || rows[r][c].empty()) continue;
      const double v = std::atof(rows[r][c].c_str());
      if (!std::isfinite(v)) continue;
      s.x.push_back(std::atof(rows[r][x].c_str()));
      s.y.push_back(v);
    }
    return s;
  };
  std::vector<cv::Mat> panels;
  Series ret = column("return"), eval = column("eval_return");
  ret.name = "training episode";
  eval.name = "noise-free evaluation (mean)";
  eval.colour = PlotColour(3);
  panels.push_back(LinePlot({ret, eval}, "return", "environment steps", "return", 560, 360));
  std::vector<Series> terms;
  for (const std::string& h : header) {
    if (h.rfind("reward_", 0) != 0) continue;
    Series s = column(h);
    s.name = h.substr(7);
    s.colour = PlotColour(int(terms.size()));
    terms.push_back(std::move(s));
  }
  if (!terms.empty()) panels.push_back(LinePlot(terms, "reward terms (sum per episode)", "environment steps", "reward", 560, 360));
  const auto first = std::find(header.begin(), header.end(), "terminated");
  const auto last = std::find(header.begin(), header.end(), "critic_loss");
  for (auto it = first == header.end() ? header.end() : first + 1; it < last; ++it) {
    Series train = column(*it), ev = column("eval_" + *it);
    if (train.y.empty() && ev.y.empty()) continue;
    train.name = "training";
    ev.name = "noise-free evaluation";
    ev.colour = PlotColour(3);
    panels.push_back(LinePlot({train, ev}, *it, "environment steps", *it, 560, 360));
  }
  if (panels.size() % 2 == 1) panels.push_back(cv::Mat(panels[0].size(), panels[0].type(), cv::Scalar(255, 255, 255)));
  std::vector<cv::Mat> lines;
  for (size_t i = 0; i < panels.size(); i += 2) {
    cv::Mat line;
    cv::hconcat(panels[i], panels[i + 1], line);
    lines.push_back(line);
  }
  cv::Mat all;
  cv::vconcat(lines, all);
  WritePng(out, all);
}

// Where the checkpoint says training is (policy/progress.json), every field checked (a damaged
// or hand-edited file would otherwise be believed: episode 999 of 40, a success rate of 7):
// episode from 1 to `episodes`, total_steps at most episode_steps per episode and what
// metrics.csv's row for that episode says, the best evaluation's episode, success rate and return.
void ReadProgress(const fs::path& file, int64_t episodes, int64_t episode_steps, const fs::path& metrics_path,
                  const std::string& keep_best_by, int64_t& episode, int64_t& total_steps, int64_t& best_episode,
                  double& best_success, double& best_return) {
  const ProgressRecord st(file, "the stage's policy/ folder");
  // The best so far was judged by the checkpoint's criterion (a checkpoint without the field is
  // older than the choice: success_then_return); another one would compare unlike figures.
  const std::string was = st.Has("keep_best_by") ? st.Value("keep_best_by") : "\"success_then_return\"";
  if (was != "\"return\"" && was != "\"success_then_return\"") st.Fail("'keep_best_by' is " + was + ", not \"return\" or \"success_then_return\"");
  if (was != "\"" + keep_best_by + "\"") {
    throw Error(file.string() + ": 'keep_best_by' is " + was + ", but the stage's keep_best_by is \"" + keep_best_by +
                "\": the best evaluation so far was judged by the checkpoint's; resume with keep_best_by: " +
                was.substr(1, was.size() - 2) + ", or delete the stage's policy/ folder to train it from the start");
  }
  episode = st.Int("episode", 1, episodes, "from 1 to the stage's " + std::to_string(episodes) + " episodes");
  const int64_t most = episode * episode_steps;
  total_steps = st.Int("total_steps", 0, most,
                       "from 0 to " + std::to_string(most) + " (" + std::to_string(episode) + " episodes of at most " +
                           std::to_string(episode_steps) + " steps)");
  // metrics.csv's row for the checkpoint's episode is written just before the checkpoint.
  std::error_code ec;
  if (fs::is_regular_file(metrics_path, ec)) {
    const std::string text = ReadFile(metrics_path, kMaxCsvBytes);
    const std::string key = "\n" + std::to_string(episode) + ",";
    const size_t at = text.find(key);
    if (at != std::string::npos) {
      const size_t from = at + key.size(), to = text.find_first_of(",\n", from);
      const std::string steps = text.substr(from, to == std::string::npos ? std::string::npos : to - from);
      if (steps != std::to_string(total_steps)) {
        st.Fail("'total_steps' is " + std::to_string(total_steps) + ", but " + metrics_path.string() +
                " says episode " + std::to_string(episode) + " ended at step " + steps);
      }
    }
  }
  best_episode = st.Has("best_episode") ? st.Int("best_episode", -1, episode, "-1 (no evaluation yet) or from 1 to 'episode' (" +
                                                                              std::to_string(episode) + ")")
                                        : -1;
  if (best_episode == 0) st.Fail("'best_episode' is 0, not -1 (no evaluation yet) or from 1 to 'episode' (" + std::to_string(episode) + ")");
  if (best_episode < 0) {
    if (st.Has("best_success") && st.Value("best_success") != "-1" && st.Value("best_success") != "-1.0") {
      st.Fail("'best_success' is " + st.Value("best_success") + ", but 'best_episode' is -1 (no evaluation yet): it must be -1");
    }
    if (st.Has("best_return")) st.Fail("'best_return' is " + st.Value("best_return") + ", but 'best_episode' is -1 (no evaluation yet)");
    best_success = -1;
    best_return = -INFINITY;
    return;
  }
  best_success = st.Number("best_success", 0, 1, "a success rate from 0 to 1");
  best_return = st.Has("best_return") ? st.Number("best_return", -1e300, 1e300, "a finite number (a mean return)") : -INFINITY;
}

// Every rank's share of the evaluation episodes (rank r ran episodes r, r + N, ...), on every
// rank in the order of one process: the return, success and the task's metrics of each. Empty on
// every rank when a stop request reached any rank before its share was done (an episode run
// with a stop pending ends at once: its return is not the policy's); the stop is then requested
// on every rank.
std::vector<EpisodeResult> GatherEvaluations(const Collective& job, const std::vector<EpisodeResult>& mine,
                                             int64_t episodes, size_t metrics) {
  const size_t width = 2 + metrics;
  std::vector<double> all(size_t(episodes) * width + 1, 0.0);
  all.back() = StopRequested() ? 1.0 : 0.0;  // summed: the ranks cut short
  double ran = double(mine.size());
  for (size_t j = 0; j < mine.size(); ++j) {
    double* slot = &all[(size_t(job.rank()) + j * size_t(job.size())) * width];
    slot[0] = mine[j].ret;
    slot[1] = mine[j].success ? 1 : 0;
    for (size_t m = 0; m < metrics; ++m) slot[2 + m] = m < mine[j].metrics.size() ? mine[j].metrics[m] : NAN;
  }
  {
    const PatientWaits patient;  // every live rank comes, however long its share takes
    job.AllreduceSum(all.data(), all.size());
    job.AllreduceSum(&ran, 1);
  }
  if (all.back() > 0) {
    RequestStop();
    return {};
  }
  std::vector<EpisodeResult> out(static_cast<size_t>(ran));
  for (size_t k = 0; k < out.size(); ++k) {
    const double* slot = &all[k * width];
    out[k].ret = slot[0];
    out[k].success = slot[1] > 0.5;
    out[k].metrics.assign(slot + 2, slot + width);
  }
  return out;
}

class TrainPolicyStage : public Stage {
 public:
  void Run(StageContext& ctx) override {
    const Params& p = ctx.params;
    // Under mpirun: every rank its own arm, camera and world (its components' seeds differ) and
    // its own replay; one episode on each rank a round; then as many updates as the longest of
    // the round's episodes had steps, each with the gradients summed over the ranks (the policy
    // does that: Baselines' DDPG). `episodes` counts them all. Only rank 0 writes the folder.
    const Collective& job = ctx.collective;
    const bool writer = job.rank() == 0, several = job.size() > 1;
    const LoopComponents names = ReadLoopComponents(p);
    const std::optional<Demonstration> demo = LoadLoopDemonstration(ctx, names);
    LoopOptions options = ReadLoopOptions(p);
    options.learn = true;
    const int updates_per_step = int(p.GetInt("updates_per_step"));
    options.updates_per_step = several ? 0 : updates_per_step;
    EpisodeLoop loop(ctx.components, names, demo ? &*demo : nullptr, options);
    LoopComponents eval_names = names;
    // The evaluations are noise-free, unless the explorer is the controller (the heuristic
    // alone, with the zero policy).
    if (!p.GetBool("evaluate_with_explorer")) eval_names.explorer.clear();
    LoopOptions eval_options = options;
    eval_options.learn = false;
    EpisodeLoop eval_loop(ctx.components, eval_names, demo ? &*demo : nullptr, eval_options);
    const TaskLayout& layout = loop.layout();
    spdlog::info("train_policy: {}", loop.Describe());
    const int64_t eval_every = p.GetInt("eval_every"), eval_episodes = p.GetInt("eval_episodes");
    Policy& policy = ctx.components.Get<Policy>(names.policy);
    Explorer* explorer = names.explorer.empty() ? nullptr : &ctx.components.Get<Explorer>(names.explorer);
    const int actions = int(ctx.components.Get<Robot>(names.robot).Info().joints.size());
    policy.Configure({layout.ObservationSize(), actions, ctx.seed});

    const int64_t episodes = p.GetInt("episodes"), every = p.GetInt("checkpoint_every");
    const int64_t budget = episodes * layout.episode_steps;
    // policy/ is the checkpoint: the policy's files and progress.json, committed as one folder
    // (a SIGKILL at any moment leaves the last whole one); best_policy/ likewise.
    FolderCommit policy_commit(ctx.out_dir / "policy"), best_commit(ctx.out_dir / "best_policy");
    const fs::path policy_dir = policy_commit.dir(), state = policy_dir / "progress.json";
    const fs::path best_dir = best_commit.dir();
    // The best policy so far over eval_episodes noise-free episodes (keep_best_by): the highest
    // mean return (`return`: the task's reward already weighs what it wants, as Stable-Baselines3's
    // EvalCallback keeps the best mean reward), or the highest success rate, then the mean return
    // (`success_then_return`). Only what a real arm knows: the reward and the success signal, never
    // the simulator's truth. DDPG's evaluations swing from one to the next; the last policy is
    // often not the best.
    const std::string keep_best_by = p.GetString("keep_best_by");
    double best_success = -1, best_return = -INFINITY;
    int64_t best_episode = -1;
    const fs::path metrics_path = ctx.out_dir / "metrics.csv";
    const std::vector<std::string> columns = Columns(layout);
    int64_t episode = 0, total_steps = 0;
    if (writer) best_commit.Recover();
    char have_checkpoint = writer && ctx.resuming && policy_commit.Recover() && fs::exists(state);
    job.Broadcast(&have_checkpoint, 1);
    if (have_checkpoint) {
      policy.Load(policy_dir);
      if (explorer) explorer->LoadState(policy_dir / "explorer");
      ReadProgress(state, episodes, layout.episode_steps, metrics_path, keep_best_by, episode, total_steps, best_episode,
                   best_success, best_return);
      if (writer) {  // episodes after the checkpoint are run again
        std::string header;
        for (size_t i = 0; i < columns.size(); ++i) header += (i ? "," : "") + columns[i];
        ResumeCsvRows(metrics_path, header, episode);
      }
      spdlog::info("train_policy: resuming after episode {} ({} steps)", episode, total_steps);
    } else if (writer) {
      std::ofstream header(metrics_path);
      for (size_t i = 0; i < columns.size(); ++i) header << (i ? "," : "") << columns[i];
      header << '\n';
    }
    std::ofstream metrics;
    if (writer) metrics.open(metrics_path, std::ios::app);
    if (several) spdlog::info("train_policy: {} ranks, one episode on each a round", job.size());
    Progress progress("train_policy", episodes);
    progress.Update(episode);
    bool stopped = false;
    int64_t skipped = 0;
    EpisodeSummary last_eval;
    auto checkpoint = [&] {
      if (!writer) return;
      const fs::path next = policy_commit.Begin();
      policy.Save(next);
      if (explorer) explorer->SaveState(next / "explorer");
      nlohmann::json st = {{"episode", episode}, {"total_steps", total_steps}, {"best_episode", best_episode},
                           {"best_success", best_success}, {"keep_best_by", keep_best_by}};
      if (std::isfinite(best_return)) st["best_return"] = best_return;
      WriteFileAtomic(next / "progress.json", st.dump(2));
      policy_commit.Commit();
    };
    while (episode < episodes) {
      const auto start = std::chrono::steady_clock::now();
      const int64_t steps_before = total_steps, episode_before = episode;
      // This rank's episode of the round: global episode `episode + rank` (none past the end).
      const bool active = episode + job.rank() < episodes;
      int64_t my_steps = total_steps;
      EpisodeResult r;
      if (active) r = loop.Run(ctx.seed + uint64_t(episode + job.rank()) * 7919, my_steps, budget);
      skipped += r.skipped;
      bool agreed_stop = false;
      if (several) {
        // The round's end, on every rank: a stop anywhere stops all; the steps of every rank;
        // the updates (as many as the longest episode's steps), each a collective step.
        double agree[3] = {StopRequested() ? 1.0 : 0.0, double(r.steps) * updates_per_step, 0};
        {
          const PatientWaits patient;  // a rank the stop reached first waits for the others' episodes
          job.AllreduceMax(agree, 2);
        }
        agreed_stop = agree[0] > 0;
        if (agreed_stop) RequestStop();
        double steps = double(r.steps);
        job.AllreduceSum(&steps, 1);
        my_steps = total_steps + int64_t(steps);
        for (int64_t u = 0; u < int64_t(agree[1]) && !agreed_stop; ++u) {
          // Every kStopCheck updates, agree on a stop again: the round's updates (thousands with a
          // camera task's long episodes) must not keep a Ctrl-C waiting (mpirun's SIGKILL follows
          // its SIGTERM after about a second). A maximum changes no figure.
          if (u > 0 && u % kStopCheck == 0) {
            double stop = StopRequested() ? 1.0 : 0.0;
            {
              const PatientWaits patient;
              job.AllreduceMax(&stop, 1);
            }
            agreed_stop = stop > 0;
            if (agreed_stop) {
              RequestStop();
              break;
            }
          }
          UpdateStats stats = policy.Update();
          if (!stats.empty()) r.last_update = std::move(stats);
        }
      }
      // Under mpirun the ranks stop at the round's end they agreed on: a stop request that reaches
      // a rank during the updates waits for the next round's agreement, so that every rank makes
      // the same collective calls.
      if (several ? agreed_stop : StopRequested()) {  // the unfinished episode's steps stay in the replay buffer only
        total_steps = steps_before;
        stopped = true;
        break;
      }
      total_steps = my_steps;
      episode = std::min(episodes, episode + job.size());
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      auto stat = [&](const char* k) { auto it = r.last_update.find(k); return it == r.last_update.end() ? NAN : it->second; };
      std::vector<std::string> row = {std::to_string(episode), std::to_string(total_steps), CsvNumber(r.ret)};
      for (double t : r.terms) row.push_back(CsvNumber(t));
      row.insert(row.end(), {r.success ? "1" : "0", r.success ? std::to_string(r.success_step) : "", r.terminated ? "1" : "0"});
      for (double m : r.metrics) row.push_back(CsvNumber(m));
      row.insert(row.end(), {CsvNumber(stat("critic_loss")), CsvNumber(stat("actor_q")), CsvNumber(seconds)});
      const bool evaluate = eval_every > 0 && (episode / eval_every != episode_before / eval_every || episode == episodes);
      bool evaluated = false;  // and not dropped
      if (evaluate) {
        // Noise-free episodes of the current policy (no learning, not counted as training);
        // under mpirun each rank runs every size()-th of them: the same episodes whatever N.
        std::vector<EpisodeResult> evals;
        for (int64_t k = job.rank(); k < eval_episodes && !StopRequested(); k += job.size()) {
          int64_t eval_steps = 0;
          evals.push_back(eval_loop.Run(ctx.seed + 1000003 + uint64_t(episode) * 1009 + uint64_t(k), eval_steps, 0));
        }
        // A stop during the evaluation (on any rank) cuts its episodes short: it is dropped (its
        // cells stay empty, the best policy is not judged by it) and the run stops after this row.
        if (several) evals = GatherEvaluations(job, evals, eval_episodes, layout.metrics.size());
        else if (StopRequested()) evals.clear();
        evaluated = !evals.empty();
        if (evaluated) last_eval = Summarise(evals, layout.metrics.size());
        if (evals.empty()) {
          row.resize(columns.size());
        } else {
          row.insert(row.end(), {CsvNumber(last_eval.mean_return), CsvNumber(last_eval.std_return), CsvNumber(last_eval.success_rate)});
          for (double m : last_eval.metrics) row.push_back(CsvNumber(m));
        }
        const bool better = !evals.empty() && BetterEvaluation(keep_best_by, last_eval, best_success, best_return);
        if (better) {
          best_success = last_eval.success_rate;
          best_return = last_eval.mean_return;
          best_episode = episode;
          if (writer) {
            policy.Save(best_commit.Begin());
            best_commit.Commit();
          }
        }
      } else {
        row.resize(columns.size());
      }
      if (writer) {
        for (size_t i = 0; i < row.size(); ++i) metrics << (i ? "," : "") << row[i];
        metrics << '\n' << std::flush;
      }
      if (episode / every != episode_before / every || episode == episodes) checkpoint();
      char note[160];
      std::snprintf(note, sizeof note, "return %.1f%s", r.ret, r.success ? "  success" : "");
      std::string text = note;
      if (evaluated) {
        std::snprintf(note, sizeof note, "  eval %.1f", last_eval.mean_return);
        text += note;
      }
      progress.Update(episode, text);
    }
    if (several && !stopped) {
      // A stop one rank saw after the last round's agreement: every rank's stage ends stopped
      // (not "ok" on rank 0 with the stop carried into the next stage).
      double stop = StopRequested() ? 1.0 : 0.0;
      {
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
    if (writer) Curves(metrics_path, ctx.out_dir / "curves.png");
    ctx.result.outputs = {"metrics.csv", "curves.png", "policy/"};
    ctx.result.metrics = {{"episodes", double(episode)}, {"steps", double(total_steps)}, {"skipped_steps", double(skipped)},
                          {"best_episode", double(best_episode)}};
    if (last_eval.episodes > 0) {
      ctx.result.metrics["last_eval_mean_return"] = last_eval.mean_return;
      ctx.result.metrics["last_eval_success_rate"] = last_eval.success_rate;
    }
    if (p.GetBool("keep_best") && best_episode > 0 && fs::exists(best_dir)) {
      ctx.result.artifacts["policy"] = fs::absolute(best_dir).string();  // what evaluate loads
      ctx.result.outputs.push_back("best_policy/");
      spdlog::info("train_policy: the best noise-free evaluation was after episode {}; evaluate uses that policy", best_episode);
    } else if (fs::exists(policy_dir)) {
      ctx.result.artifacts["policy"] = fs::absolute(policy_dir).string();
    }
  }
};

}  // namespace

StageInfo TrainPolicyStageInfo() {
  StageInfo info;
  info.name = "train_policy";
  info.summary = "the learning loop for any task: a_t = mu(s_t) + H_t, the task's reward terms";
  ParamSchema& s = info.schema;
  AddLoopParams(s);
  s.Component("explorer", Interface::kExplorer, "exploration: heuristic (the paper), gaussian, ou, none");
  s.Int("episodes", 40, "episodes, each the task's length (imitate: the demonstration's)").Range(1, 10000000);
  s.Int("updates_per_step", 1, "policy updates after each environment step").Range(0, 1000);
  s.Int("checkpoint_every", 5, "episodes between checkpoints").Range(1, 1000000);
  s.Bool("keep_best", true, "publish the policy of the best noise-free evaluation (keep_best_by) for evaluate, not the last");
  s.String("keep_best_by", "return", "what makes an evaluation the best: return (the highest mean return, the task's "
                                     "reward weighing tracking and event), success_then_return (the highest success "
                                     "rate, then the mean return)")
      .Choices({"return", "success_then_return"});
  s.Bool("evaluate_with_explorer", false, "keep the explorer in the evaluations (for the heuristic alone)");
  s.Int("eval_every", 5, "episodes between noise-free evaluations in metrics.csv; 0 = none").Range(0, 1000000);
  s.Int("eval_episodes", 5, "noise-free episodes per evaluation (keep_best judges their mean)").Range(1, 100000);
  info.check = CheckLoopStage;
  info.ready = LoopStageReady;
  info.factory = [] { return std::make_unique<TrainPolicyStage>(); };
  info.collective = true;  // under mpirun: many arms, one policy
  return info;
}

}  // namespace mimic
