#include "export/parquet_writer.h"

#include <cstring>

#include <mimic/error.h>
#include <mimic/files.h>

namespace mimic {

namespace {

// Thrift's compact protocol, as parquet.thrift's structs are written.
class Thrift {
 public:
  enum : uint8_t { kTrue = 1, kFalse = 2, kI32 = 5, kI64 = 6, kBinary = 8, kList = 9, kStruct = 12 };
  void I32(int16_t id, int32_t v) { Field(id, kI32); Varint(Zigzag(v)); }
  void I64(int16_t id, int64_t v) { Field(id, kI64); Varint(Zigzag(v)); }
  void Binary(int16_t id, const std::string& v) { Field(id, kBinary); Bytes(v); }
  void BeginStruct(int16_t id) { Field(id, kStruct); Push(); }
  void EndStruct() { Stop(); }
  void BeginList(int16_t id, uint8_t element, size_t size) {
    Field(id, kList);
    if (size < 15) {
      out_ += char((size << 4) | element);
    } else {
      out_ += char(0xf0 | element);
      Varint(size);
    }
  }
  // A struct as a list element.
  void BeginElement() { Push(); }
  void EndElement() { Stop(); }
  void ElementI32(int32_t v) { Varint(Zigzag(v)); }
  void ElementBinary(const std::string& v) { Bytes(v); }
  // The end of the outermost struct.
  void Finish() { out_ += '\0'; }
  const std::string& str() const { return out_; }

 private:
  static uint64_t Zigzag(int64_t v) { return (uint64_t(v) << 1) ^ uint64_t(v >> 63); }
  void Varint(uint64_t v) {
    while (v >= 0x80) {
      out_ += char((v & 0x7f) | 0x80);
      v >>= 7;
    }
    out_ += char(v);
  }
  void Bytes(const std::string& v) {
    Varint(v.size());
    out_ += v;
  }
  void Field(int16_t id, uint8_t type) {
    const int d = id - last_;
    if (d > 0 && d <= 15) {
      out_ += char((d << 4) | type);
    } else {
      out_ += char(type);
      Varint(Zigzag(id));
    }
    last_ = id;
  }
  void Push() {
    stack_.push_back(last_);
    last_ = 0;
  }
  void Stop() {
    out_ += '\0';
    last_ = stack_.back();
    stack_.pop_back();
  }
  std::string out_;
  int16_t last_ = 0;
  std::vector<int16_t> stack_;
};

template <typename T>
void Plain(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // little-endian on every machine mimic builds for
  s.append(b, sizeof(T));
}

void PlainString(std::string& s, const std::string& v) {
  Plain(s, uint32_t(v.size()));
  s += v;
}

void PlainValue(std::string& s, float v) { Plain(s, v); }
void PlainValue(std::string& s, const std::string& v) { PlainString(s, v); }

// A LIST column's levels and values: repetition 0 opens a row, 1 continues it; an empty list is
// one level entry (definition 0) with no value.
template <typename ColumnT, typename Row>
void FillList(ColumnT& c, const std::vector<Row>& rows) {
  for (const Row& row : rows) {
    if (row.empty()) {
      c.repetition.push_back(0);
      c.definition.push_back(0);
      ++c.num_values;
    }
    for (size_t k = 0; k < row.size(); ++k) {
      c.repetition.push_back(k == 0 ? 0 : 1);
      c.definition.push_back(1);
      PlainValue(c.values, row[k]);
      ++c.num_values;
    }
  }
  c.rows = int64_t(rows.size());
}

// The RLE/bit-packed hybrid of levels 0 or 1 (bit width 1), as runs, with its 4-byte length.
std::string Levels(const std::vector<uint8_t>& levels) {
  std::string runs;
  for (size_t i = 0; i < levels.size();) {
    size_t j = i;
    while (j < levels.size() && levels[j] == levels[i]) ++j;
    uint64_t header = uint64_t(j - i) << 1;
    while (header >= 0x80) {
      runs += char((header & 0x7f) | 0x80);
      header >>= 7;
    }
    runs += char(header);
    runs += char(levels[i]);
    i = j;
  }
  std::string out;
  Plain(out, uint32_t(runs.size()));
  return out + runs;
}

enum Type { kBoolean = 0, kInt64 = 2, kFloat = 4, kDouble = 5, kByteArray = 6 };

}  // namespace

ParquetWriter::Column ParquetWriter::Make(const std::string& name, int type, bool utf8, bool list) {
  Column c;
  c.name = name;
  c.type = type;
  c.utf8 = utf8;
  c.list = list;
  return c;
}

void ParquetWriter::Add(Column c) {
  if (!columns_.empty() && columns_.front().rows != c.rows) {
    throw Error("parquet: column '" + c.name + "' has " + std::to_string(c.rows) + " rows, '" + columns_.front().name +
                "' " + std::to_string(columns_.front().rows));
  }
  columns_.push_back(std::move(c));
}

void ParquetWriter::Int64(const std::string& name, const std::vector<int64_t>& values) {
  Column c = Make(name, kInt64);
  for (int64_t v : values) Plain(c.values, v);
  c.num_values = c.rows = int64_t(values.size());
  Add(std::move(c));
}

void ParquetWriter::Float(const std::string& name, const std::vector<float>& values) {
  Column c = Make(name, kFloat);
  for (float v : values) Plain(c.values, v);
  c.num_values = c.rows = int64_t(values.size());
  Add(std::move(c));
}

void ParquetWriter::Double(const std::string& name, const std::vector<double>& values) {
  Column c = Make(name, kDouble);
  for (double v : values) Plain(c.values, v);
  c.num_values = c.rows = int64_t(values.size());
  Add(std::move(c));
}

void ParquetWriter::Bool(const std::string& name, const std::vector<bool>& values) {
  Column c = Make(name, kBoolean);
  c.values.assign((values.size() + 7) / 8, '\0');
  for (size_t i = 0; i < values.size(); ++i) {
    if (values[i]) c.values[i / 8] = char(uint8_t(c.values[i / 8]) | (1u << (i % 8)));
  }
  c.num_values = c.rows = int64_t(values.size());
  Add(std::move(c));
}

void ParquetWriter::String(const std::string& name, const std::vector<std::string>& values) {
  Column c = Make(name, kByteArray, true);
  for (const std::string& v : values) PlainString(c.values, v);
  c.num_values = c.rows = int64_t(values.size());
  Add(std::move(c));
}

void ParquetWriter::FloatList(const std::string& name, const std::vector<std::vector<float>>& values) {
  Column c = Make(name, kFloat, false, true);
  FillList(c, values);
  Add(std::move(c));
}

void ParquetWriter::StringList(const std::string& name, const std::vector<std::vector<std::string>>& values) {
  Column c = Make(name, kByteArray, true, true);
  FillList(c, values);
  Add(std::move(c));
}

void ParquetWriter::Metadata(const std::string& key, const std::string& value) { metadata_.emplace_back(key, value); }

void ParquetWriter::Write(const std::filesystem::path& path) const {
  std::string file = "PAR1";
  struct Written {
    int64_t offset, size;
  };
  std::vector<Written> written;
  for (const Column& c : columns_) {
    std::string page;
    if (c.list) page = Levels(c.repetition) + Levels(c.definition);
    page += c.values;
    Thrift h;
    h.I32(1, 0);  // DATA_PAGE
    h.I32(2, int32_t(page.size()));
    h.I32(3, int32_t(page.size()));
    h.BeginStruct(5);  // DataPageHeader
    h.I32(1, int32_t(c.num_values));
    h.I32(2, 0);  // PLAIN
    h.I32(3, 3);  // definition levels: RLE
    h.I32(4, 3);  // repetition levels: RLE
    h.EndStruct();
    h.Finish();
    written.push_back({int64_t(file.size()), int64_t(h.str().size() + page.size())});
    file += h.str();
    file += page;
  }
  const int64_t rows = columns_.empty() ? 0 : columns_.front().rows;
  Thrift m;
  m.I32(1, 1);  // version
  // The schema, depth-first: the root, then each column (a list: its group, "list", "element").
  size_t elements = 1;
  for (const Column& c : columns_) elements += c.list ? 3 : 1;
  m.BeginList(2, Thrift::kStruct, elements);
  m.BeginElement();
  m.Binary(4, "schema");
  m.I32(5, int32_t(columns_.size()));
  m.EndElement();
  for (const Column& c : columns_) {
    if (c.list) {
      m.BeginElement();
      m.I32(3, 0);  // REQUIRED
      m.Binary(4, c.name);
      m.I32(5, 1);
      m.I32(6, 3);  // converted type LIST
      m.EndElement();
      m.BeginElement();
      m.I32(3, 2);  // REPEATED
      m.Binary(4, "list");
      m.I32(5, 1);
      m.EndElement();
    }
    m.BeginElement();
    m.I32(1, c.type);
    m.I32(3, 0);  // REQUIRED
    m.Binary(4, c.list ? "element" : c.name);
    if (c.utf8) m.I32(6, 0);  // converted type UTF8
    m.EndElement();
  }
  m.I64(3, rows);
  m.BeginList(4, Thrift::kStruct, 1);  // one row group
  m.BeginElement();
  m.BeginList(1, Thrift::kStruct, columns_.size());
  int64_t total = 0;
  for (size_t i = 0; i < columns_.size(); ++i) {
    const Column& c = columns_[i];
    m.BeginElement();
    m.I64(2, written[i].offset);
    m.BeginStruct(3);  // ColumnMetaData
    m.I32(1, c.type);
    m.BeginList(2, Thrift::kI32, 2);
    m.ElementI32(0);  // PLAIN
    m.ElementI32(3);  // RLE
    const std::vector<std::string> path = c.list ? std::vector<std::string>{c.name, "list", "element"}
                                                 : std::vector<std::string>{c.name};
    m.BeginList(3, Thrift::kBinary, path.size());
    for (const std::string& p : path) m.ElementBinary(p);
    m.I32(4, 0);  // UNCOMPRESSED
    m.I64(5, c.num_values);
    m.I64(6, written[i].size);
    m.I64(7, written[i].size);
    m.I64(9, written[i].offset);
    m.EndStruct();
    m.EndElement();
    total += written[i].size;
  }
  m.I64(2, total);
  m.I64(3, rows);
  m.EndElement();
  if (!metadata_.empty()) {
    m.BeginList(5, Thrift::kStruct, metadata_.size());
    for (const auto& [k, v] : metadata_) {
      m.BeginElement();
      m.Binary(1, k);
      m.Binary(2, v);
      m.EndElement();
    }
  }
  m.Binary(6, "mimic parquet writer (PLAIN, uncompressed)");
  m.Finish();
  file += m.str();
  Plain(file, uint32_t(m.str().size()));
  file += "PAR1";
  WriteFileAtomic(path, file);
}

}  // namespace mimic
