// JsonText: a JSON text built by appending, for messages published every control step (a few
// microseconds each; nlohmann::json builds a tree first and is several times slower). Numbers
// are written shortest-exact (std::to_chars), of a double or of a float; a number that is not
// finite is written as null.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace mimic {

class JsonText {
 public:
  // `single`: numbers to float32's precision (at most 9 digits), for streams where the last
  // digits of a double only cost bytes.
  explicit JsonText(bool single = false) : single_(single) {}
  JsonText& Open() { Sep(); s_ += '{'; first_ = true; return *this; }
  JsonText& Close() { s_ += '}'; first_ = false; return *this; }
  JsonText& OpenArray() { Sep(); s_ += '['; first_ = true; return *this; }
  JsonText& CloseArray() { s_ += ']'; first_ = false; return *this; }
  JsonText& Key(std::string_view k) { Sep(); Quoted(k); s_ += ':'; first_ = true; return *this; }
  JsonText& Num(double v) {
    Sep();
    if (!std::isfinite(v)) {
      s_ += "null";
    } else {
      char buf[32];
      const auto r = single_ && std::abs(v) < 3e38 ? std::to_chars(buf, buf + sizeof buf, float(v))
                                                   : std::to_chars(buf, buf + sizeof buf, v);
      s_.append(buf, r.ptr);
    }
    return *this;
  }
  JsonText& Int(int64_t v) { Sep(); s_ += std::to_string(v); return *this; }
  JsonText& Bool(bool v) { Sep(); s_ += v ? "true" : "false"; return *this; }
  JsonText& Str(std::string_view v) { Sep(); Quoted(v); return *this; }
  // A string written as given (already JSON-safe, e.g. base64).
  JsonText& RawStr(std::string_view v) { Sep(); s_ += '"'; s_ += v; s_ += '"'; return *this; }
  JsonText& Nums(const std::vector<double>& v) {
    OpenArray();
    for (double x : v) Num(x);
    return CloseArray();
  }
  JsonText& Nums(const std::vector<float>& v) {
    OpenArray();
    for (float x : v) Num(double(x));
    return CloseArray();
  }
  // {"sec": ..., "nsec": ...}, Foxglove's time.
  JsonText& Time(uint64_t ns) {
    Open().Key("sec").Int(int64_t(ns / 1000000000u)).Key("nsec").Int(int64_t(ns % 1000000000u));
    return Close();
  }
  const std::string& str() const { return s_; }
  void clear() { s_.clear(); first_ = true; }

 private:
  void Sep() {
    if (!first_) s_ += ',';
    first_ = false;
  }
  void Quoted(std::string_view v) {
    s_ += '"';
    for (char c : v) {
      if (c == '"' || c == '\\') {
        s_ += '\\';
        s_ += c;
      } else if (static_cast<unsigned char>(c) < 0x20) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", c);
        s_ += buf;
      } else {
        s_ += c;
      }
    }
    s_ += '"';
  }
  std::string s_;
  bool first_ = true;
  bool single_ = false;
};

}  // namespace mimic
