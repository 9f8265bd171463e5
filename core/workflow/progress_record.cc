#include "workflow/progress_record.h"

#include <cmath>
#include <cstdlib>
#include <map>

#include <spdlog/spdlog.h>

#include <mimic/error.h>
#include <mimic/files.h>

namespace mimic {

ProgressRecord::ProgressRecord(std::filesystem::path path, std::string folder)
    : path_(std::move(path)), folder_(std::move(folder)) {
  const std::string text = ReadFile(path_);
  try {
    json_ = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path_.string() + ": not a valid checkpoint record (not JSON: " + e.what() + "); delete " + folder_ +
                " to train this stage from the start");
  }
  if (!json_.is_object()) Fail("it is " + std::string(json_.type_name()) + ", not a JSON object");
}

void ProgressRecord::Fail(const std::string& what) const {
  throw Error(path_.string() + ": " + what + "; the checkpoint record is damaged or was edited (delete " + folder_ +
              " to train this stage from the start)");
}

std::string ProgressRecord::Value(const std::string& field) const {
  if (!json_.contains(field)) return "missing";
  std::string text = json_.at(field).dump();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

const nlohmann::json& ProgressRecord::Field(const std::string& field) const {
  if (!json_.contains(field)) Fail("'" + field + "' is missing");
  return json_.at(field);
}

int64_t ProgressRecord::Int(const std::string& field, int64_t min, int64_t max, const std::string& range) const {
  const nlohmann::json& v = Field(field);
  if (!v.is_number_integer()) Fail("'" + field + "' is " + Value(field) + ", not a whole number");
  if (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(INT64_MAX)) Fail("'" + field + "' is " + Value(field) + ", not " + range);
  const int64_t x = v.get<int64_t>();
  if (x < min || x > max) Fail("'" + field + "' is " + std::to_string(x) + ", not " + range);
  return x;
}

double ProgressRecord::Number(const std::string& field, double min, double max, const std::string& range) const {
  const nlohmann::json& v = Field(field);
  if (!v.is_number()) Fail("'" + field + "' is " + Value(field) + ", not a number");
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < min || x > max) Fail("'" + field + "' is " + Value(field) + ", not " + range);
  return x;
}

int64_t ResumeCsvRows(const std::filesystem::path& path, const std::string& header, int64_t last) {
  std::map<int64_t, std::string> rows;  // the first row of each number
  bool header_ok = true, existed = std::filesystem::exists(path);
  if (existed) {
    const std::string text = ReadFile(path, kMaxCsvBytes);
    size_t start = 0;
    bool first_line = true;
    while (start < text.size()) {
      const size_t end = text.find('\n', start);
      if (end == std::string::npos) break;  // a last line without its newline was cut off: dropped
      std::string line = text.substr(start, end - start);
      start = end + 1;
      if (!line.empty() && line.back() == '\r') line.pop_back();  // written on Windows, or edited there
      if (first_line) {
        first_line = false;
        header_ok = line == header;
        if (!header_ok) break;
        continue;
      }
      char* rest = nullptr;
      const long long n = std::strtoll(line.c_str(), &rest, 10);
      if (rest != line.c_str() && *rest == ',' && n >= 1 && n <= last) rows.emplace(n, line);
    }
    if (first_line) header_ok = false;  // empty, or no whole line
  }
  std::string out = header + "\n";
  for (const auto& [n, line] : rows) out += line + "\n";
  WriteFileAtomic(path, out);
  const int64_t kept = static_cast<int64_t>(rows.size());
  // Rows need not be every number (train_policy under mpirun writes one a round: N, 2N, ...);
  // the checkpoint's own row is there in a file nothing happened to.
  if (last > 0 && (!existed || !header_ok || rows.count(last) == 0)) {
    const std::string why = !existed ? "it was not there" : !header_ok ? "its header is not this stage's" : "it was cut short or edited";
    spdlog::warn("{}: holds {} rows of the {} the checkpoint came after, not its last ({}): the stage goes on from its "
                 "checkpoint, and its learning curve lacks the rows that are not there", path.string(), kept, last, why);
  }
  return kept;
}

}  // namespace mimic
