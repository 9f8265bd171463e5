// A training stage's record of where it is (progress.json in its checkpoint), read back on
// --resume. Every field is checked before it is believed: a damaged or hand-edited file would
// otherwise resume at episode 999 of 40 or with a best success rate of 7. Every error names the
// file, the field and its value, and says what to do (delete the checkpoint folder to train the
// stage from the start). Used by train_estimator and train_policy.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace mimic {

class ProgressRecord {
 public:
  // Reads `path` (a JSON object). `folder` is what to delete to start again, for messages
  // ("the stage's checkpoint/ folder"). Throws mimic::Error naming the file.
  ProgressRecord(std::filesystem::path path, std::string folder);

  bool Has(const std::string& field) const { return json_.contains(field); }
  // A whole number from `min` to `max`; `range` says what they are, for the message ("from 1 to
  // the stage's 20 epochs").
  int64_t Int(const std::string& field, int64_t min, int64_t max, const std::string& range) const;
  // A finite number from `min` to `max`.
  double Number(const std::string& field, double min, double max, const std::string& range) const;
  // The field's value as JSON text (for messages).
  std::string Value(const std::string& field) const;
  // Throws: "<file>: <what>; the checkpoint record is damaged or was edited (delete ...)".
  [[noreturn]] void Fail(const std::string& what) const;

 private:
  const nlohmann::json& Field(const std::string& field) const;
  std::filesystem::path path_;
  std::string folder_;
  nlohmann::json json_;
};

// On --resume, a stage's CSV of rows numbered by their first field (epoch or episode 1, 2, ...):
// made to hold `header` and rows 1..`last` (the work the checkpoint came after), each once and in
// order, whatever happened to the file (deleted, cut short, edited: a row twice, rows after the
// checkpoint, which are done again and so dropped). Rewritten atomically. A file whose header is
// not `header` keeps none of its rows (a line's trailing \r is not part of it). A file without the
// checkpoint's own row (`last`) is warned about, naming the file: the learning curve will lack
// rows. Returns the rows kept.
int64_t ResumeCsvRows(const std::filesystem::path& path, const std::string& header, int64_t last);

}  // namespace mimic
