#include "mimic/dataset.h"

#include <ctime>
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

}  // namespace

Dataset Dataset::Load(const fs::path& dir) {
  Dataset d;
  d.dir_ = dir;
  const fs::path manifest_path = dir / "manifest.json";
  nlohmann::json manifest;
  try {
    manifest = nlohmann::json::parse(ReadFile(manifest_path));
  } catch (const nlohmann::json::exception& e) {
    throw Error(manifest_path.string() + ": not valid JSON: " + e.what());
  }
  if (manifest.value("format", "") != "mimic-dataset") {
    throw Error(manifest_path.string() + ": field 'format' must be \"mimic-dataset\"");
  }
  if (!manifest.contains("grid") || !manifest["grid"].is_number_integer() || manifest["grid"].get<int>() < 1) {
    throw Error(manifest_path.string() + ": field 'grid' must be a positive integer");
  }
  d.grid_ = manifest["grid"].get<int>();

  const fs::path csv_path = dir / "labels.csv";
  std::ifstream csv(csv_path);
  if (!csv) throw Error(csv_path.string() + ": cannot open");
  std::string line;
  int line_no = 0;
  while (std::getline(csv, line)) {
    ++line_no;
    const std::string where = csv_path.string() + ":" + std::to_string(line_no);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line_no == 1) {
      if (line != kHeader) throw Error(where + ": the header must be '" + std::string(kHeader) + "'");
      continue;
    }
    if (line.empty()) continue;
    const std::vector<std::string> f = SplitCsvLine(line);
    if (f.size() != 6) {
      throw Error(where + ": expected 6 fields (" + kHeader + "), got " + std::to_string(f.size()));
    }
    DatasetItem item;
    item.file = f[0];
    if (item.file.empty()) throw Error(where + ": field 'file' is empty");
    if (!fs::is_regular_file(dir / item.file)) throw Error(where + ": field 'file': " + (dir / item.file).string() + " does not exist");
    item.point.u = ParseNumber(f[1], where, "u");
    item.point.v = ParseNumber(f[2], where, "v");
    if (item.point.u < 0 || item.point.u > 1) throw Error(where + ": field 'u' must be in [0, 1], got " + f[1]);
    if (item.point.v < 0 || item.point.v > 1) throw Error(where + ": field 'v' must be in [0, 1], got " + f[2]);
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
  }
  return d;
}

cv::Mat Dataset::Image(size_t i) const { return ReadPng(dir_ / items_.at(i).file); }

DatasetWriter::DatasetWriter(const fs::path& dir, int grid, std::string made_by)
    : dir_(dir), grid_(grid), made_by_(std::move(made_by)) {
  std::error_code ec;
  fs::create_directories(dir_ / "images", ec);
  if (ec) throw Error(dir_.string() + ": cannot create the dataset folder: " + ec.message());
  const bool existing = fs::exists(dir_ / "labels.csv");
  if (existing) {
    if (!fs::exists(dir_ / "manifest.json")) WriteManifest();  // interrupted before its first manifest
    const Dataset old = Dataset::Load(dir_);
    if (old.grid() != grid_) {
      throw Error(dir_.string() + ": holds a dataset on a " + std::to_string(old.grid()) + "x" +
                  std::to_string(old.grid()) + " grid, not " + std::to_string(grid_));
    }
    items_ = old.items();
  }
  csv_.open(dir_ / "labels.csv", std::ios::app);
  if (!csv_) throw Error((dir_ / "labels.csv").string() + ": cannot open for writing");
  if (!existing) csv_ << kHeader << "\n" << std::flush;
  WriteManifest();  // the folder is a valid (maybe empty) dataset from now on
}

DatasetWriter::~DatasetWriter() {
  try {
    WriteManifest();
  } catch (...) {
    // A destructor must not throw; the rows are already on disk.
  }
}

const DatasetItem& DatasetWriter::Add(const cv::Mat& image, const Label& label,
                                      const std::string& source) {
  char name[32];
  std::snprintf(name, sizeof name, "images/%06zu.png", items_.size());
  WritePng(dir_ / name, image);
  width_ = image.cols;
  height_ = image.rows;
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
  return items_.back();
}

void DatasetWriter::WriteManifest() {
  nlohmann::json m = {{"format", "mimic-dataset"}, {"version", 1},       {"grid", grid_},
                      {"width", width_},           {"height", height_}, {"count", items_.size()},
                      {"made_by", made_by_},       {"created", Now()}};
  WriteFileAtomic(dir_ / "manifest.json", m.dump(2) + "\n");
}

}  // namespace mimic
