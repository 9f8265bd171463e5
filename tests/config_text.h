// A shipped config's text, edited for a test: configs/pendulum.yaml in short, and so on.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace mimic::test {

// MIMIC_SOURCE_DIR/relative with each {from, to} replaced (its first occurrence). A `from` the
// file no longer holds fails the test, naming it: a config that changed under a test must not
// leave the test running on the unedited one.
inline std::string EditedConfig(const std::string& relative, const std::vector<std::pair<std::string, std::string>>& edits) {
  std::ifstream in(std::filesystem::path(MIMIC_SOURCE_DIR) / relative);
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  for (const auto& [from, to] : edits) {
    const size_t at = s.find(from);
    if (at == std::string::npos) {
      ADD_FAILURE() << relative << " no longer holds '" << from << "'";
      continue;
    }
    s.replace(at, from.size(), to);
  }
  return s;
}

}  // namespace mimic::test
