#include "export/lerobot_export.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <mimic/csv.h>
#include <mimic/dataset.h>
#include <mimic/error.h>
#include <mimic/files.h>
#include <mimic/image_io.h>
#include <mimic/progress.h>
#include <nlohmann/json.hpp>

#include "export/mp4_writer.h"
#include "export/parquet_writer.h"

namespace mimic {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The episodes folder of `source`: itself, or the last stage folder of a run that has one.
fs::path FindEpisodes(const fs::path& source) {
  if (fs::exists(source / "episodes.json")) return source;
  if (fs::exists(source / "manifest.json")) return source;  // a recording (mimic record)
  if (!fs::is_directory(source)) throw Error(source.string() + ": no such folder");
  if (!fs::exists(source / "summary.json")) {
    throw Error(source.string() + ": neither a run folder (no summary.json), an episodes folder (no episodes.json) "
                "nor a dataset (no manifest.json)");
  }
  std::vector<fs::path> found;
  for (const auto& e : fs::directory_iterator(source)) {
    if (e.is_directory() && fs::exists(e.path() / "episodes" / "episodes.json")) found.push_back(e.path() / "episodes");
  }
  if (found.empty()) {
    throw Error(source.string() + ": the run kept no episodes; give its evaluate stage `save_episodes: true` and run it "
                "again (docs/user-guide.md, \"LeRobot datasets\")");
  }
  std::sort(found.begin(), found.end());
  return found.back();
}

double ParseNumber(const std::string& text, const fs::path& file, size_t line, const std::string& column) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v)) {
    throw Error(file.string() + ":" + std::to_string(line) + ": column '" + column + "' is '" + text + "', not a finite number");
  }
  return v;
}

// Running min, max, mean and std of vectors of one size.
struct Stats {
  std::vector<double> min, max, sum, sum2;
  int64_t count = 0;
  void Add(const std::vector<double>& v) {
    if (min.empty()) {
      min = max = v;
      sum.assign(v.size(), 0);
      sum2.assign(v.size(), 0);
    }
    for (size_t i = 0; i < v.size(); ++i) {
      min[i] = std::min(min[i], v[i]);
      max[i] = std::max(max[i], v[i]);
      sum[i] += v[i];
      sum2[i] += v[i] * v[i];
    }
    ++count;
  }
  // `image`: LeRobot's per-channel shape [3, 1, 1].
  json Json(bool image = false) const {
    std::vector<double> mean(sum.size()), sd(sum.size());
    for (size_t i = 0; i < sum.size(); ++i) {
      mean[i] = count ? sum[i] / double(count) : 0;
      sd[i] = count ? std::sqrt(std::max(0.0, sum2[i] / double(count) - mean[i] * mean[i])) : 0;
    }
    auto shape = [&](const std::vector<double>& v) {
      if (!image) return json(v);
      json a = json::array();
      for (double x : v) a.push_back(json::array({json::array({x})}));
      return a;
    };
    return {{"min", shape(min)}, {"max", shape(max)}, {"mean", shape(mean)}, {"std", shape(sd)}, {"count", {count}}};
  }
};

json Feature(const std::string& dtype, std::vector<int> shape, json names = nullptr) {
  return {{"dtype", dtype}, {"shape", shape}, {"names", names}};
}

// What marks a folder as mimic's export, and lists the files the export wrote (LeRobot reads
// only the files info.json names, so it is ignored there).
constexpr const char* kExportMark = "meta/mimic_export.json";

// Removes an earlier export from `out`: the files its mark lists, then the folders they leave
// empty; anything else (the user's own files) stays. A folder that holds files but no mark is
// refused.
void RemoveEarlierExport(const fs::path& out) {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(out, ec))) return;
  if (!fs::is_directory(out, ec)) throw Error(out.string() + ": exists and is not a folder; export into a new or empty folder");
  if (fs::is_empty(out, ec)) return;
  const fs::path mark = out / kExportMark;
  if (!WhyNotAFile(mark).empty()) {
    throw Error(out.string() + ": holds files and is not an export of mimic (it has no " + std::string(kExportMark) +
                "); export into a new or empty folder (nothing in it was touched)");
  }
  std::vector<std::string> files;
  try {
    const json j = json::parse(ReadFile(mark));
    if (!j.is_object() || j.value("format", "") != "mimic-lerobot-export") throw Error("'format' is not \"mimic-lerobot-export\"");
    if (!j.contains("files") || !j["files"].is_array()) throw Error("'files' is not a list");
    for (const json& f : j["files"]) {
      if (!f.is_string()) throw Error("'files' holds " + f.dump() + ", not a file name");
      const fs::path p(f.get<std::string>());
      bool outside = p.empty() || p.is_absolute() || p.has_root_name();
      for (const fs::path& part : p) outside = outside || part == "..";
      if (outside) throw Error("'files' names " + f.dump() + ", which is not inside the export");
      files.push_back(p.lexically_normal().string());
    }
  } catch (const std::exception& e) {
    throw Error(mark.string() + ": " + e.what() + "; the mark of mimic's export is damaged, so nothing in " +
                out.string() + " was touched (delete the folder yourself if it is an export, or export elsewhere)");
  }
  files.push_back(kExportMark);
  for (const std::string& f : files) {
    const fs::path p = out / f;
    if (fs::is_regular_file(fs::symlink_status(p, ec)) || fs::is_symlink(fs::symlink_status(p, ec))) fs::remove(p, ec);
    // The folders it leaves empty (remove() leaves a folder that is not).
    for (fs::path d = fs::path(f).parent_path(); !d.empty(); d = d.parent_path()) {
      if (!fs::remove(out / d, ec)) break;
    }
  }
}

}  // namespace

LeRobotExportResult ExportLeRobot(const fs::path& source, const fs::path& out) {
  LeRobotExportResult result;
  const fs::path dir = FindEpisodes(source);
  result.episodes_dir = dir;
  // A recording (a dataset of frames, `mimic record`) is one episode of frames only: no joints,
  // no actions, no rewards; its frame rate is the median interval of its time stamps.
  const bool recorded = !fs::exists(dir / "episodes.json");
  fs::path meta_file = dir / "episodes.json", steps_file = dir / "steps.csv";
  json meta;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  if (recorded) {
    meta_file = steps_file = dir / "frames.csv";
    const Dataset dataset = Dataset::Load(dir);
    const std::vector<DatasetFrame>& frames = dataset.frames();
    if (frames.size() < 2) throw Error(dir.string() + ": " + std::to_string(frames.size()) + " frames; an episode needs at least 2");
    std::vector<double> dt;
    for (size_t i = 1; i < frames.size(); ++i) dt.push_back(frames[i].stamp_s - frames[i - 1].stamp_s);
    std::nth_element(dt.begin(), dt.begin() + long(dt.size() / 2), dt.end());
    const double median = dt[dt.size() / 2];
    const double rate = median > 0 ? 1.0 / median : 0.0;
    if (!(rate > 0) || std::abs(rate - std::round(rate)) > 0.05 * rate) {
      throw Error(meta_file.string() + ": frames " + std::to_string(median) + " s apart (median), " + std::to_string(rate) +
                  " per second; LeRobot needs a whole number of frames per second");
    }
    meta = {{"format", "mimic-episodes"}, {"fps", std::round(rate)}, {"task", "recording " + dir.filename().string()},
            {"camera", "camera"}, {"robot", ""}, {"joints", json::array()}};
    header = {"episode_index", "frame_index", "timestamp", "file", "reward", "done", "success"};
    for (size_t i = 0; i < frames.size(); ++i) {
      rows.push_back({"0", std::to_string(i), "", frames[i].file, "0", i + 1 == frames.size() ? "1" : "0", "0"});
    }
  } else {
    try {
      meta = json::parse(ReadFile(meta_file));
    } catch (const json::exception& e) {
      throw Error(meta_file.string() + ": not valid JSON (" + e.what() + ")");
    }
    if (meta.value("format", "") != "mimic-episodes") throw Error(meta_file.string() + ": 'format' is not \"mimic-episodes\"");
    header = ReadCsvHeader(steps_file);
    rows = ReadCsvRows(steps_file);
  }
  const double fps_value = meta.value("fps", 0.0);
  const int fps = int(std::lround(fps_value));
  if (fps <= 0 || std::abs(fps_value - fps) > 1e-6) {
    throw Error(meta_file.string() + ": 'fps' is " + std::to_string(fps_value) + "; LeRobot needs a whole number of frames per second");
  }
  const std::string task = meta.value("task", "");
  const std::string camera = meta.value("camera", "");
  std::vector<std::string> joints;
  for (const auto& j : meta.value("joints", json::array())) joints.push_back(j.get<std::string>());

  auto column = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw Error(steps_file.string() + ": no column '" + name + "'");
    return size_t(it - header.begin());
  };
  const size_t c_episode = column("episode_index"), c_frame = column("frame_index"), c_file = column("file");
  const size_t c_reward = column("reward"), c_done = column("done"), c_success = column("success");
  std::vector<size_t> c_state, c_action;
  for (const std::string& j : joints) {
    c_state.push_back(column("state." + j));
    c_action.push_back(column("action." + j));
  }
  if (rows.empty()) throw Error(steps_file.string() + ": no steps");

  // The data table, with episodes renumbered 0, 1, ... in the order they appear.
  std::vector<std::vector<float>> state, action;
  std::vector<float> reward, timestamp;
  std::vector<bool> done, success;
  std::vector<int64_t> frame_index, episode_index, index, task_index;
  std::vector<int64_t> lengths;
  std::map<std::string, int64_t> renumber;
  std::vector<std::string> files;
  Stats s_state, s_action, s_reward, s_time, s_frame, s_episode, s_index, s_task, s_done, s_success, s_image;
  for (size_t r = 0; r < rows.size(); ++r) {
    const auto& row = rows[r];
    const size_t line = r + 2;
    if (row.size() != header.size()) {
      throw Error(steps_file.string() + ":" + std::to_string(line) + ": " + std::to_string(row.size()) + " fields, the header has " + std::to_string(header.size()));
    }
    auto [it, fresh] = renumber.emplace(row[c_episode], int64_t(renumber.size()));
    const int64_t e = it->second;
    if (fresh) lengths.push_back(0);
    if (e != int64_t(lengths.size()) - 1) throw Error(steps_file.string() + ":" + std::to_string(line) + ": episode " + row[c_episode] + " again after another one");
    const int64_t f = int64_t(ParseNumber(row[c_frame], steps_file, line, "frame_index"));
    if (f != lengths.back()) {
      throw Error(steps_file.string() + ":" + std::to_string(line) + ": frame_index " + row[c_frame] + ", expected " + std::to_string(lengths.back()));
    }
    std::vector<float> q, a;
    std::vector<double> qd, ad;
    for (size_t k = 0; k < joints.size(); ++k) {
      qd.push_back(ParseNumber(row[c_state[k]], steps_file, line, header[c_state[k]]));
      ad.push_back(ParseNumber(row[c_action[k]], steps_file, line, header[c_action[k]]));
      q.push_back(float(qd.back()));
      a.push_back(float(ad.back()));
    }
    state.push_back(q);
    action.push_back(a);
    reward.push_back(float(ParseNumber(row[c_reward], steps_file, line, "reward")));
    done.push_back(row[c_done] == "1");
    success.push_back(row[c_success] == "1");
    const int64_t global = int64_t(index.size());
    frame_index.push_back(f);
    episode_index.push_back(e);
    index.push_back(global);
    task_index.push_back(0);
    timestamp.push_back(float(double(f) / fps));  // LeRobot: frame_index / fps
    files.push_back(row[c_file]);
    ++lengths.back();
    s_state.Add(qd);
    s_action.Add(ad);
    s_reward.Add({reward.back()});
    s_time.Add({timestamp.back()});
    s_frame.Add({double(f)});
    s_episode.Add({double(e)});
    s_index.Add({double(global)});
    s_task.Add({0.0});
    s_done.Add({done.back() ? 1.0 : 0.0});
    s_success.Add({success.back() ? 1.0 : 0.0});
  }
  result.episodes = int64_t(lengths.size());
  result.frames = int64_t(index.size());

  json features = json::object();
  const std::string video_key = "observation.images." + (camera.empty() ? std::string("camera") : camera);
  int width = 0, height = 0;
  const bool video = !camera.empty() && !files.front().empty();

  // Replace an earlier export (only the files it wrote), never anything else. The mark goes
  // first, so that an interrupted export is replaced by the next one too.
  RemoveEarlierExport(out);
  fs::create_directories(out / "meta" / "episodes" / "chunk-000");
  fs::create_directories(out / "data" / "chunk-000");
  std::vector<std::string> written = {"meta/info.json", "meta/stats.json", "meta/tasks.parquet",
                                      "meta/episodes/chunk-000/file-000.parquet", "data/chunk-000/file-000.parquet"};
  if (video) written.push_back("videos/" + video_key + "/chunk-000/file-000.mp4");
  WriteFileAtomic(out / kExportMark,
                  json({{"format", "mimic-lerobot-export"}, {"version", 1}, {"files", written}}).dump(2) + "\n");
  if (video) {
    fs::create_directories(out / "videos" / video_key / "chunk-000");
    std::unique_ptr<Mp4Writer> mp4;
    Progress progress("export lerobot: video", int64_t(files.size()));
    for (size_t i = 0; i < files.size(); ++i) {
      if (files[i].empty()) throw Error(steps_file.string() + ":" + std::to_string(i + 2) + ": no frame file, the others have one");
      const cv::Mat image = ReadPng(dir / files[i]);
      if (!mp4) {
        mp4 = std::make_unique<Mp4Writer>(out / "videos" / video_key / "chunk-000" / "file-000.mp4", image.cols, image.rows, fps);
        width = mp4->width();
        height = mp4->height();
      }
      if (image.cols != width || image.rows != height) {
        if (image.cols < width || image.rows < height) throw Error((dir / files[i]).string() + ": a frame of another size than the first");
      }
      mp4->Write(image);
      // Pixel statistics, RGB in [0, 1], as LeRobot keeps them; every 4th pixel is plenty.
      for (int y = 0; y < height; y += 2) {
        const uint8_t* p = image.ptr<uint8_t>(y);
        for (int x = 0; x < width; x += 2) s_image.Add({p[3 * x + 2] / 255.0, p[3 * x + 1] / 255.0, p[3 * x] / 255.0});
      }
      if (i % 64 == 0) progress.Update(int64_t(i));
    }
    mp4->Close();
    progress.Finish();
    features[video_key] = {{"dtype", "video"},
                           {"shape", {height, width, 3}},
                           {"names", {"height", "width", "channels"}},
                           {"info",
                            {{"video.height", height},
                             {"video.width", width},
                             {"video.codec", "h264"},
                             {"video.pix_fmt", "yuv420p"},
                             {"video.is_depth_map", false},
                             {"video.fps", fps},
                             {"video.channels", 3},
                             {"has_audio", false}}}};
    result.video = true;
  }
  if (!joints.empty()) {
    features["observation.state"] = Feature("float32", {int(joints.size())}, joints);
    features["action"] = Feature("float32", {int(joints.size())}, joints);
  }
  if (!recorded) features["next.reward"] = Feature("float32", {1});
  features["next.done"] = Feature("bool", {1});
  if (!recorded) features["next.success"] = Feature("bool", {1});
  features["timestamp"] = Feature("float32", {1});
  features["frame_index"] = Feature("int64", {1});
  features["episode_index"] = Feature("int64", {1});
  features["index"] = Feature("int64", {1});
  features["task_index"] = Feature("int64", {1});

  ParquetWriter data;
  if (!joints.empty()) {
    data.FloatList("observation.state", state);
    data.FloatList("action", action);
  }
  if (!recorded) data.Float("next.reward", reward);
  data.Bool("next.done", done);
  if (!recorded) data.Bool("next.success", success);
  data.Float("timestamp", timestamp);
  data.Int64("frame_index", frame_index);
  data.Int64("episode_index", episode_index);
  data.Int64("index", index);
  data.Int64("task_index", task_index);
  data.Write(out / "data" / "chunk-000" / "file-000.parquet");

  ParquetWriter episodes;
  std::vector<int64_t> e_index, zeros(lengths.size(), 0), from, to;
  std::vector<double> t_from, t_to;
  int64_t at = 0;
  for (size_t e = 0; e < lengths.size(); ++e) {
    e_index.push_back(int64_t(e));
    from.push_back(at);
    t_from.push_back(double(at) / fps);
    at += lengths[e];
    to.push_back(at);
    t_to.push_back(double(at) / fps);
  }
  episodes.Int64("episode_index", e_index);
  episodes.StringList("tasks", std::vector<std::vector<std::string>>(lengths.size(), {task}));
  episodes.Int64("length", lengths);
  episodes.Int64("data/chunk_index", zeros);
  episodes.Int64("data/file_index", zeros);
  episodes.Int64("dataset_from_index", from);
  episodes.Int64("dataset_to_index", to);
  if (video) {
    episodes.Int64("videos/" + video_key + "/chunk_index", zeros);
    episodes.Int64("videos/" + video_key + "/file_index", zeros);
    episodes.Double("videos/" + video_key + "/from_timestamp", t_from);
    episodes.Double("videos/" + video_key + "/to_timestamp", t_to);
  }
  episodes.Int64("meta/episodes/chunk_index", zeros);
  episodes.Int64("meta/episodes/file_index", zeros);
  episodes.Write(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet");

  // tasks.parquet as pandas writes it: the task text is the frame's index (LeRobot looks tasks up
  // by it), task_index a column.
  ParquetWriter tasks;
  tasks.Int64("task_index", {0});
  tasks.String("task", {task});
  const json pandas = {
      {"index_columns", {"task"}},
      {"column_indexes", json::array()},
      {"columns",
       {{{"name", "task_index"}, {"field_name", "task_index"}, {"pandas_type", "int64"}, {"numpy_type", "int64"}, {"metadata", nullptr}},
        {{"name", "task"}, {"field_name", "task"}, {"pandas_type", "unicode"}, {"numpy_type", "object"}, {"metadata", nullptr}}}},
      {"creator", {{"library", "mimic"}, {"version", "1"}}},
      {"pandas_version", "2.0.0"}};
  tasks.Metadata("pandas", pandas.dump());
  tasks.Write(out / "meta" / "tasks.parquet");

  json stats = {{"next.done", s_done.Json()},    {"timestamp", s_time.Json()}, {"frame_index", s_frame.Json()},
                {"episode_index", s_episode.Json()}, {"index", s_index.Json()}, {"task_index", s_task.Json()}};
  if (!joints.empty()) {
    stats["observation.state"] = s_state.Json();
    stats["action"] = s_action.Json();
  }
  if (!recorded) {
    stats["next.reward"] = s_reward.Json();
    stats["next.success"] = s_success.Json();
  }
  if (video) stats[video_key] = s_image.Json(true);
  WriteFileAtomic(out / "meta" / "stats.json", stats.dump(2));

  json info = {{"codebase_version", "v3.0"},
               {"robot_type", meta.value("robot", "")},
               {"total_episodes", result.episodes},
               {"total_frames", result.frames},
               {"total_tasks", 1},
               {"chunks_size", 1000},
               {"data_files_size_in_mb", 100},
               {"video_files_size_in_mb", 200},
               {"fps", fps},
               {"splits", {{"train", "0:" + std::to_string(result.episodes)}}},
               {"data_path", "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"},
               {"video_path", video ? json("videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4") : json(nullptr)},
               {"features", features}};
  WriteFileAtomic(out / "meta" / "info.json", info.dump(4));
  return result;
}

}  // namespace mimic
