#include "workflow/progress_record.h"

#include <cmath>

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

}  // namespace mimic
