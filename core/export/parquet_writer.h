// A small Parquet writer (https://parquet.apache.org/docs/file-format/), enough for LeRobot's
// tables: one row group, one data page per column, PLAIN encoding, no compression; columns of
// int64, float32, float64, bool, UTF-8 strings, and lists of float32 or of strings (3-level LIST
// groups with repetition and definition levels, RLE-encoded). No nulls, no dictionary, no
// statistics. Debian 12 has no Arrow package; this is what a reader such as pyarrow, pandas or
// hyparquet needs to read the tables back.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace mimic {

class ParquetWriter {
 public:
  // Each column must have the same number of rows.
  void Int64(const std::string& name, const std::vector<int64_t>& values);
  void Float(const std::string& name, const std::vector<float>& values);
  void Double(const std::string& name, const std::vector<double>& values);
  void Bool(const std::string& name, const std::vector<bool>& values);
  void String(const std::string& name, const std::vector<std::string>& values);
  void FloatList(const std::string& name, const std::vector<std::vector<float>>& values);
  void StringList(const std::string& name, const std::vector<std::vector<std::string>>& values);
  // A key of the file's key-value metadata (e.g. "pandas").
  void Metadata(const std::string& key, const std::string& value);
  // Writes the file (atomically: a temporary file renamed); throws mimic::Error naming it.
  void Write(const std::filesystem::path& path) const;

 private:
  struct Column {
    std::string name;
    int type = 0;          // parquet Type: BOOLEAN 0, INT64 2, FLOAT 4, DOUBLE 5, BYTE_ARRAY 6
    bool utf8 = false;     // converted type UTF8
    bool list = false;     // a LIST of the type
    std::string values;    // PLAIN-encoded
    std::vector<uint8_t> repetition, definition;  // for lists
    int64_t num_values = 0, rows = 0;
  };
  static Column Make(const std::string& name, int type, bool utf8 = false, bool list = false);
  void Add(Column c);
  std::vector<Column> columns_;
  std::vector<std::pair<std::string, std::string>> metadata_;
};

}  // namespace mimic
