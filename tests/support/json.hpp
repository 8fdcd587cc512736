// Reading a binary's --json output back in tests: nlohmann-json, never regex / find.
#pragma once

#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace sai::test {

// The last line of `out` that parses as a JSON object (binaries print one object per report,
// possibly after log lines); a null json (and a test failure naming the text) when there is none.
inline nlohmann::json last_json_object(const std::string& out) {
  std::istringstream in(out);
  std::string line;
  nlohmann::json found;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] != '{') continue;
    auto j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!j.is_discarded() && j.is_object()) found = std::move(j);
  }
  if (found.is_null()) ADD_FAILURE() << "no JSON object in the output:\n" << out;
  return found;
}

}  // namespace sai::test
