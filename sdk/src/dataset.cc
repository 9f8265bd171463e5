#include "mimic/dataset.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "mimic/csv.h"
#include "mimic/error.h"
#include "mimic/files.h"
#include "mimic/image_io.h"

namespace mimic {

namespace fs = std::filesystem;

namespace {

constexpr const char* kHeader = "file,u,v,cell,kind,source";
constexpr const char* kFramesHeader = "file,index,stamp_s";

double ParseNumber(const std::string& text, const std::string& where, const char* field) {
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {
  }
  throw Error(where + ": field '" + field + "' is not a number: '" + text + "'");
}

std::string Now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

void WriteManifestFile(const fs::path& dir, int grid, int width, int height, size_t count, size_t frames,
                       const std::string& made_by, bool in_progress = false);

// ": got <value>" for messages (shortened).
std::string Got(const nlohmann::json& object, const char* key) {
  if (!object.contains(key)) return " (it is missing)";
  std::string text = object[key].dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return ", got " + text;
}

// Parses `text`, refusing a key given twice in one object (nlohmann keeps the last silently).
nlohmann::json ParseJsonObjectNoDuplicates(const std::string& text, const std::string& where) {
  std::vector<std::vector<std::string>> keys;  // per open object
  std::string duplicate;
  const nlohmann::json::parser_callback_t check = [&](int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    if (event == E::object_start) {
      keys.emplace_back();
    } else if (event == E::object_end) {
      if (!keys.empty()) keys.pop_back();
    } else if (event == E::key && !keys.empty() && duplicate.empty()) {
      const std::string k = parsed.get<std::string>();
      if (std::find(keys.back().begin(), keys.back().end(), k) != keys.back().end()) duplicate = k;
      keys.back().push_back(k);
    }
    return true;
  };
  nlohmann::json j = nlohmann::json::parse(text, check);
  if (!duplicate.empty()) throw Error(where + ": field '" + duplicate + "' is given twice; keep one");
  return j;
}

// The width and height in a PNG file's header (IHDR); false if it is not a PNG file.
bool PngSize(const fs::path& path, int& width, int& height) {
  std::ifstream in(path, std::ios::binary);
  unsigned char h[24];
  if (!in.read(reinterpret_cast<char*>(h), sizeof h)) return false;
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::memcmp(h, kSignature, 8) != 0 || std::memcmp(h + 12, "IHDR", 4) != 0) return false;
  const auto be = [](const unsigned char* p) { return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | p[3]; };
  if (be(h + 16) > 1u << 30 || be(h + 20) > 1u << 30) return false;
  width = int(be(h + 16));
  height = int(be(h + 20));
  return true;
}

// "a, b, c" (sorted, at most five, then "...").
std::string NameList(std::vector<std::string> names) {
  std::sort(names.begin(), names.end());
  std::string list;
  for (size_t i = 0; i < names.size() && i < 5; ++i) list += (i ? ", " : "") + names[i];
  if (names.size() > 5) list += ", ... (" + std::to_string(names.size()) + " in all)";
  return list;
}

// The number of an image named like the writer's (NNNNNN.png), or -1.
int64_t ImageNumber(const std::string& name) {
  const fs::path p(name);
  const std::string stem = p.stem().string();
  if (p.extension() != ".png" || stem.empty() || stem.find_first_not_of("0123456789") != std::string::npos) return -1;
  int64_t number = 0;
  const auto [end, error] = std::from_chars(stem.data(), stem.data() + stem.size(), number);
  if (error != std::errc() || number >= (int64_t{1} << 50)) return -1;  // not one of ours
  return number;
}

// Calls `row(where, fields)` for every non-empty line after the header of `path`, which must be
// `header`; each row must have as many fields as the header. `where` is "path:line".
void ForEachRow(const fs::path& path, const char* header,
                const std::function<void(const std::string&, const std::vector<std::string>&)>& row) {
  const std::string text = ReadFile(path, kMaxCsvBytes);
  const size_t fields = SplitCsvLine(header).size();
  int64_t line_no = 0;
  for (size_t start = 0; start < text.size();) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    start = end + 1;
    ++line_no;
    const std::string where = path.string() + ":" + std::to_string(line_no);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line_no == 1) {
      if (line != header) throw Error(where + ": the header must be '" + std::string(header) + "'");
      continue;
    }
    if (line.empty()) continue;
    const std::vector<std::string> f = SplitCsvLine(line);
    if (f.size() != fields) {
      throw Error(where + ": expected " + std::to_string(fields) + " fields (" + header + "), got " +
                  std::to_string(f.size()));
    }
    row(where, f);
  }
}

// A row's file must name an image inside the dataset folder: relative, no "..", a regular file.
void CheckRowFile(const fs::path& dir, const std::string& file, const std::string& where) {
  if (file.empty()) throw Error(where + ": field 'file' is empty");
  const fs::path p(file);
  bool escapes = p.is_absolute() || p.has_root_name() || p.has_root_directory();
  for (const fs::path& part : p) escapes = escapes || part == "..";
  if (escapes) {
    throw Error(where + ": field 'file' is '" + file +
                "', which is outside the dataset folder; a row names an image relative to it, without '..'");
  }
  const std::string why = WhyNotAFile(dir / p);
  if (!why.empty()) throw Error(where + ": field 'file': " + (dir / p).string() + " " + why);
}

// An existing CSV file about to be appended to: an empty one gets its header, and a last line
// without its newline (a crash mid-write of a row, or an editor) gets one, so that the next row
// starts a line of its own.
void CompleteLastLine(const fs::path& path, const char* header) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return;
  const std::string text = ReadFile(path, kMaxCsvBytes);
  if (text.empty()) {
    WriteFileAtomic(path, std::string(header) + "\n");
  } else if (text.back() != '\n') {
    WriteFileAtomic(path, text + "\n");
  }
}

}  // namespace

Dataset Dataset::Load(const fs::path& dir) {
  Dataset d;
  d.dir_ = dir;
  const fs::path manifest_path = dir / "manifest.json";
  std::error_code ec;
  const fs::file_status status = fs::status(dir, ec);
  if (!fs::exists(status)) throw Error(dir.string() + ": does not exist (a dataset is a folder; `mimic record` makes one)");
  if (!fs::is_directory(status)) throw Error(dir.string() + ": is not a folder; a dataset is a folder with manifest.json, labels.csv and images/");
  if (!fs::exists(manifest_path, ec) && !fs::is_symlink(manifest_path, ec)) {
    throw Error(dir.string() + ": is not a mimic dataset: it has no manifest.json (`mimic record` or the collect stage make datasets)");
  }
  const std::string mp = manifest_path.string();
  nlohmann::json manifest;
  try {
    manifest = ParseJsonObjectNoDuplicates(ReadFile(manifest_path), mp);
  } catch (const nlohmann::json::exception& e) {
    throw Error(mp + ": not valid JSON: " + e.what());
  }
  if (!manifest.is_object()) {
    throw Error(mp + ": must be a JSON object ({\"format\": \"mimic-dataset\", ...}), not " +
                std::string(manifest.type_name()));
  }
  if (!manifest.contains("format") || !manifest["format"].is_string() || manifest["format"] != "mimic-dataset") {
    throw Error(mp + ": field 'format' must be \"mimic-dataset\"");
  }
  if (!manifest.contains("grid") || !manifest["grid"].is_number_integer() || manifest["grid"].get<int64_t>() < 1 ||
      manifest["grid"].get<int64_t>() > 64) {
    throw Error(mp + ": field 'grid' must be an integer from 1 to 64" + Got(manifest, "grid"));
  }
  d.grid_ = static_cast<int>(manifest["grid"].get<int64_t>());
  // An integer field from `min` to `max`, or -1 when absent.
  const auto integer = [&](const char* key, int64_t min, int64_t max) -> int64_t {
    if (!manifest.contains(key)) return -1;
    const nlohmann::json& v = manifest[key];
    if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(max)) ||
        v.get<int64_t>() < min || v.get<int64_t>() > max) {
      throw Error(mp + ": field '" + key + "' must be an integer from " + std::to_string(min) + " to " +
                  std::to_string(max) + Got(manifest, key));
    }
    return v.get<int64_t>();
  };
  const int64_t version = integer("version", 1, 1000000);
  if (version > 1) {
    throw Error(mp + ": field 'version' is " + std::to_string(version) +
                "; this mimic reads version 1 datasets (a newer mimic made this one)");
  }
  d.width_ = static_cast<int>(std::max<int64_t>(0, integer("width", 0, 65536)));
  d.height_ = static_cast<int>(std::max<int64_t>(0, integer("height", 0, 65536)));
  const int64_t count = integer("count", 0, int64_t{1} << 50), frames = integer("frames", 0, int64_t{1} << 50);
  for (const char* key : {"made_by", "created"}) {
    if (manifest.contains(key) && !manifest[key].is_string()) throw Error(mp + ": field '" + key + "' must be a string" + Got(manifest, key));
  }
  if (manifest.contains("in_progress") && !manifest["in_progress"].is_boolean()) {
    throw Error(mp + ": field 'in_progress' must be true or false" + Got(manifest, "in_progress"));
  }
  // A writer that has the folder open (or was interrupted) counts fewer rows than the CSV files
  // may already hold; a finished dataset's counts are exact.
  const bool in_progress = manifest.value("in_progress", false);

  ForEachRow(dir / "labels.csv", kHeader, [&](const std::string& where, const std::vector<std::string>& f) {
    DatasetItem item;
    item.file = f[0];
    CheckRowFile(dir, item.file, where);
    item.point.u = ParseNumber(f[1], where, "u");
    item.point.v = ParseNumber(f[2], where, "v");
    if (!(item.point.u >= 0 && item.point.u <= 1)) throw Error(where + ": field 'u' must be in [0, 1], got " + f[1]);
    if (!(item.point.v >= 0 && item.point.v <= 1)) throw Error(where + ": field 'v' must be in [0, 1], got " + f[2]);
    const double cell = ParseNumber(f[3], where, "cell");
    const int expected = CellOf(item.point.u, item.point.v, d.grid_);
    if (cell != expected) {
      throw Error(where + ": field 'cell' is " + f[3] + ", but u, v lie in cell " + std::to_string(expected) +
                  " of the " + std::to_string(d.grid_) + "x" + std::to_string(d.grid_) + " grid");
    }
    item.cell = expected;
    if (f[4] == "hand") {
      item.kind = LabelKind::kHand;
    } else if (f[4] == "robot") {
      item.kind = LabelKind::kRobot;
    } else {
      throw Error(where + ": field 'kind' must be hand or robot, got '" + f[4] + "'");
    }
    item.source = f[5];
    d.items_.push_back(std::move(item));
  });

  const fs::path frames_path = dir / "frames.csv";
  if (fs::exists(frames_path) || fs::is_symlink(frames_path)) {
    ForEachRow(frames_path, kFramesHeader, [&](const std::string& where, const std::vector<std::string>& f) {
      DatasetFrame frame;
      frame.file = f[0];
      CheckRowFile(dir, frame.file, where);
      const double index = ParseNumber(f[1], where, "index");
      if (!(index >= 0 && index < 9e15) || index != std::floor(index)) {
        throw Error(where + ": field 'index' must be a non-negative integer, got " + f[1]);
      }
      frame.index = static_cast<int64_t>(index);
      frame.stamp_s = ParseNumber(f[2], where, "stamp_s");
      if (!std::isfinite(frame.stamp_s)) throw Error(where + ": field 'stamp_s' must be a finite number, got " + f[2]);
      d.frames_.push_back(std::move(frame));
    });
  } else {
    for (const DatasetItem& item : d.items_) {
      if (d.frames_.empty() || d.frames_.back().file != item.file) {
        d.frames_.push_back({item.file, static_cast<int64_t>(d.frames_.size()), 0.0});
      }
    }
  }
  const auto check_count = [&](const char* key, int64_t said, size_t rows, const std::string& what) {
    if (said < 0 || said == int64_t(rows) || (in_progress && said < int64_t(rows))) return;
    throw Error(mp + ": field '" + key + "' is " + std::to_string(said) + ", but " + what + " " + std::to_string(rows) +
                "; set it to " + std::to_string(rows) + " if the CSV files are right");
  };
  check_count("count", count, d.items_.size(), "labels.csv has labels:");
  check_count("frames", frames, d.frames_.size(), (fs::exists(frames_path) ? "frames.csv lists images:" : "labels.csv names images:"));
  // Every image has the manifest's size (a dataset holds frames of one size).
  for (const DatasetFrame& frame : d.frames_) {
    const fs::path image = dir / frame.file;
    int w = 0, h = 0;
    if (!PngSize(image, w, h)) throw Error(image.string() + ": is not a PNG image (a dataset's images are PNG files)");
    if (d.width_ == 0 && d.height_ == 0 && in_progress) {
      d.width_ = w;  // not in the manifest yet: the first image's
      d.height_ = h;
    }
    if (w != d.width_ || h != d.height_) {
      const bool first = &frame == &d.frames_.front();
      throw Error(mp + ": fields 'width' and 'height' are " + std::to_string(d.width_) + "x" + std::to_string(d.height_) +
                  ", but " + image.string() + " is " + std::to_string(w) + "x" + std::to_string(h) +
                  (first ? "; correct the manifest if the images are right"
                         : "; a dataset holds frames of one size (move the others to a folder of their own)"));
    }
  }
  return d;
}

cv::Mat Dataset::Image(size_t i) const { return ReadPng(dir_ / items_.at(i).file); }

DatasetWriter::DatasetWriter(const fs::path& dir, int grid, std::string made_by)
    : dir_(dir), grid_(grid), made_by_(std::move(made_by)) {
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec)) {
    throw Error(dir_.string() + ": is not a folder; a dataset is written into a folder");
  }
  // What this constructor creates is removed again when it refuses the folder: nothing is left
  // behind (the folder itself, and its parents, if they were made here and are empty).
  std::vector<fs::path> created;
  for (fs::path p = dir_; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created.insert(created.begin(), p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(dir_, ec);
  if (ec) throw Error(dir_.string() + ": cannot create the dataset folder: " + ec.message());
  for (const char* name : {"images", "labels.csv", "frames.csv", "manifest.json"}) {
    if (!fs::exists(fs::symlink_status(dir_ / name, ec))) created.push_back(dir_ / name);
  }
  try {
    if (!lock_.Lock(dir_)) {
      throw Error(dir_.string() + ": another mimic is writing into this dataset right now (`mimic record`, `mimic label`, "
                  "or a run's record, collect or label stage); wait for it to end, or record into another folder");
    }
    Open();
  } catch (...) {
    csv_.close();
    frames_csv_.close();
    lock_.Unlock();
    for (auto it = created.rbegin(); it != created.rend(); ++it) fs::remove(*it, ec);  // a folder only if empty
    throw;
  }
}

void DatasetWriter::Open() {
  std::error_code ec;
  const bool had_manifest = fs::exists(dir_ / "manifest.json", ec);
  if (!had_manifest) {
    // Not a dataset: only what a writer interrupted before its first manifest leaves (labels.csv
    // with the dataset's header, frames.csv, images/) may be there, so that the user's own files
    // are never appended to.
    std::vector<std::string> foreign;
    for (const fs::directory_entry& e : fs::directory_iterator(dir_, ec)) {
      const std::string name = e.path().filename().string();
      bool ours = false;
      if (name == "images") {
        ours = e.is_directory(ec);
      } else if (name == "labels.csv" || name == "frames.csv") {
        try {
          const std::string text = ReadFile(e.path(), kMaxCsvBytes);
          const std::string first = text.substr(0, text.find('\n'));
          ours = first == (name == "labels.csv" ? kHeader : kFramesHeader) || text.empty();
        } catch (const Error&) {
        }
      }
      if (!ours) foreign.push_back(name);
    }
    if (!foreign.empty()) {
      throw Error(dir_.string() + ": holds files that are not part of a mimic dataset (" + NameList(foreign) +
                  "); record into a new or empty folder, or into an existing dataset");
    }
  }
  fs::create_directories(dir_ / "images", ec);
  if (ec) throw Error(dir_.string() + ": cannot create the dataset folder: " + ec.message());
  // Anything of a dataset already there is loaded (so checked) before a row is appended to it.
  const bool existing_frames = fs::exists(dir_ / "frames.csv") || fs::is_symlink(dir_ / "frames.csv");
  const bool existing = fs::exists(dir_ / "labels.csv") || fs::is_symlink(dir_ / "labels.csv") ||
                        fs::exists(dir_ / "manifest.json") || existing_frames;
  std::vector<std::string> listed;
  if (existing) {
    if (!fs::exists(dir_ / "labels.csv") && !fs::is_symlink(dir_ / "labels.csv")) {
      WriteFileAtomic(dir_ / "labels.csv", std::string(kHeader) + "\n");  // interrupted before it
    }
    if (!fs::exists(dir_ / "manifest.json")) WriteManifest();  // interrupted before its first manifest
    const Dataset old = Dataset::Load(dir_);
    if (old.grid() != grid_) {
      throw Error(dir_.string() + ": holds a dataset on a " + std::to_string(old.grid()) + "x" +
                  std::to_string(old.grid()) + " grid, not " + std::to_string(grid_));
    }
    items_ = old.items();
    frames_ = old.frames().size();
    width_ = old.width();
    height_ = old.height();
    for (const DatasetFrame& f : old.frames()) listed.push_back(fs::path(f.file).lexically_normal().string());
    for (const DatasetItem& i : old.items()) listed.push_back(fs::path(i.file).lexically_normal().string());
  }
  std::sort(listed.begin(), listed.end());
  // images/ holds the dataset's images, and after a crash an image of the writer's (its name, the
  // dataset's frame size) or a PNG's temporary file, written just before its row: the user's own
  // files there are not recorded next to.
  std::vector<std::string> foreign;
  for (const auto& entry : fs::directory_iterator(dir_ / "images")) {
    const std::string name = entry.path().filename().string();
    if (std::binary_search(listed.begin(), listed.end(), "images/" + name)) continue;
    bool crash_leftover = false;
    if (had_manifest && entry.is_regular_file(ec)) {
      int w = 0, h = 0;
      crash_leftover = name.find(".png.tmp") != std::string::npos ||
                       (ImageNumber(name) >= 0 && (frames_ == 0 || (PngSize(entry.path(), w, h) && w == width_ && h == height_)));
    }
    if (!crash_leftover) foreign.push_back(name);
  }
  if (!foreign.empty()) {
    throw Error((dir_ / "images").string() + ": holds files that the dataset does not list (" + NameList(foreign) +
                "); record into a new or empty folder, or move them out of images/");
  }
  // New images are numbered past every image on disk, listed or not: nothing is overwritten.
  for (const auto& entry : fs::directory_iterator(dir_ / "images")) {
    next_number_ = std::max<int64_t>(next_number_, ImageNumber(entry.path().filename().string()) + 1);
  }
  CompleteLastLine(dir_ / "labels.csv", kHeader);
  csv_.open(dir_ / "labels.csv", std::ios::app);
  if (!csv_) throw Error((dir_ / "labels.csv").string() + ": cannot open for writing");
  if (!existing) csv_ << kHeader << "\n" << std::flush;
  if (existing && !existing_frames && frames_ > 0) {
    // An older dataset without frames.csv: list its images first, so the new file is complete.
    std::string text = std::string(kFramesHeader) + "\n";
    const Dataset old = Dataset::Load(dir_);
    for (const DatasetFrame& f : old.frames()) text += f.file + "," + std::to_string(f.index) + ",0\n";
    WriteFileAtomic(dir_ / "frames.csv", text);
  }
  CompleteLastLine(dir_ / "frames.csv", kFramesHeader);
  const bool frames_header = !fs::exists(dir_ / "frames.csv");
  frames_csv_.open(dir_ / "frames.csv", std::ios::app);
  if (!frames_csv_) throw Error((dir_ / "frames.csv").string() + ": cannot open for writing");
  if (frames_header) frames_csv_ << kFramesHeader << "\n" << std::flush;
  WriteManifest();  // the folder is a valid (maybe empty) dataset from now on
}

DatasetWriter::~DatasetWriter() {
  try {
    if (lock_.locked()) WriteManifestFile(dir_, grid_, width_, height_, items_.size(), frames_, made_by_);  // finished
  } catch (...) {
    // A destructor must not throw; the rows are already on disk.
  }
}

const DatasetItem& DatasetWriter::Add(const cv::Mat& image, const Label& label,
                                      const std::string& source) {
  const size_t before = items_.size();
  AddFrame(image, {label}, source, static_cast<int64_t>(frames_), 0.0);
  if (items_.size() == before) throw Error("DatasetWriter::Add: the label is not visible");
  return items_.back();
}

std::string DatasetWriter::AddFrame(const cv::Mat& image, const std::vector<Label>& labels,
                                    const std::string& source, int64_t index, double stamp_s) {
  if (source.find_first_of(",\n\r") != std::string::npos) {
    throw Error("dataset source '" + source + "' must not contain a comma or a line break");
  }
  if (frames_ > 0 && width_ > 0 && height_ > 0 && (image.cols != width_ || image.rows != height_)) {
    throw Error(dir_.string() + ": holds frames of " + std::to_string(width_) + "x" + std::to_string(height_) +
                ", not " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                "; frames of another size go into another folder");
  }
  char name[32];
  std::snprintf(name, sizeof name, "images/%06lld.png", static_cast<long long>(next_number_));
  WritePng(dir_ / name, image);
  ++next_number_;
  width_ = image.cols;
  height_ = image.rows;
  for (const Label& label : labels) {
    if (!label.visible) continue;
    DatasetItem item;
    item.file = name;
    item.point = label.point;
    item.cell = CellOf(label.point.u, label.point.v, grid_);
    item.kind = label.kind;
    item.source = source;
    char row[256];
    std::snprintf(row, sizeof row, "%s,%.6f,%.6f,%d,%s,", name, item.point.u, item.point.v, item.cell,
                  ToString(item.kind));
    csv_ << row << source << "\n" << std::flush;
    if (!csv_) throw Error((dir_ / "labels.csv").string() + ": write failed (disk full?)");
    items_.push_back(std::move(item));
  }
  char row[96];
  std::snprintf(row, sizeof row, "%s,%lld,%.6f\n", name, static_cast<long long>(index), stamp_s);
  frames_csv_ << row << std::flush;
  if (!frames_csv_) throw Error((dir_ / "frames.csv").string() + ": write failed (disk full?)");
  ++frames_;
  return name;
}

namespace {

void WriteManifestFile(const fs::path& dir, int grid, int width, int height, size_t count, size_t frames,
                       const std::string& made_by, bool in_progress) {
  nlohmann::json m = {{"format", "mimic-dataset"}, {"version", 1},       {"grid", grid},
                      {"width", width},            {"height", height},   {"count", count},
                      {"frames", frames},          {"made_by", made_by}, {"created", Now()}};
  if (in_progress) m["in_progress"] = true;  // a writer has it open: rows may be ahead of the counts
  WriteFileAtomic(dir / "manifest.json", m.dump(2) + "\n");
}

std::string MadeBy(const fs::path& dir) {
  try {
    return nlohmann::json::parse(ReadFile(dir / "manifest.json")).value("made_by", "");
  } catch (const std::exception&) {
    return "";
  }
}

}  // namespace

void DatasetWriter::WriteManifest() {
  WriteManifestFile(dir_, grid_, width_, height_, items_.size(), frames_, made_by_, true);
}

namespace {
const fs::path& LockedForLabels(FolderLock& lock, const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return dir;  // Dataset::Load says what is wrong with it
  if (!lock.Lock(dir)) {
    throw Error(dir.string() + ": another mimic is writing into this dataset right now (`mimic record`, `mimic label`, "
                "or a run's record, collect or label stage); wait for it to end, then label it");
  }
  return dir;
}
}  // namespace

LabelBook::LabelBook(const fs::path& dir)
    : dataset_(Dataset::Load(LockedForLabels(lock_, dir))), items_(dataset_.items()) {}

const DatasetItem* LabelBook::Find(const std::string& file, LabelKind kind) const {
  for (const DatasetItem& item : items_) {
    if (item.file == file && item.kind == kind) return &item;
  }
  return nullptr;
}

void LabelBook::Set(const std::string& file, LabelKind kind, ImagePoint point, const std::string& source) {
  if (!(point.u >= 0 && point.u <= 1 && point.v >= 0 && point.v <= 1)) {
    throw Error("label of " + file + ": u, v must lie in [0, 1]");
  }
  if (source.find_first_of(",\n\r") != std::string::npos) {
    throw Error("label source '" + source + "' must not contain a comma or a line break");
  }
  DatasetItem item{file, point, CellOf(point.u, point.v, dataset_.grid()), kind, source};
  for (DatasetItem& existing : items_) {
    if (existing.file == file && existing.kind == kind) {
      existing = item;
      return;
    }
  }
  items_.push_back(std::move(item));
}

bool LabelBook::Remove(const std::string& file, LabelKind kind) {
  const auto it = std::find_if(items_.begin(), items_.end(),
                               [&](const DatasetItem& i) { return i.file == file && i.kind == kind; });
  if (it == items_.end()) return false;
  items_.erase(it);
  return true;
}

void LabelBook::Save() {
  std::string text = std::string(kHeader) + "\n";
  char row[256];
  for (const DatasetItem& item : items_) {
    std::snprintf(row, sizeof row, "%s,%.6f,%.6f,%d,%s,", item.file.c_str(), item.point.u, item.point.v, item.cell,
                  ToString(item.kind));
    text += row + item.source + "\n";
  }
  const fs::path& dir = dataset_.dir();
  WriteFileAtomic(dir / "labels.csv", text);
  WriteManifestFile(dir, dataset_.grid(), dataset_.width(), dataset_.height(), items_.size(),
                    dataset_.frames().size(), MadeBy(dir));
}

}  // namespace mimic
