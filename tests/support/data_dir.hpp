// Where tests and benches find the team's datasets (DESIGN.md §2): SAI_DATA_DIR when set (and not
// empty), else the build's default, the checkout's ../shared/data (SAI_DEFAULT_DATA_DIR, defined
// for sai_test_support and the bench/ binaries only; installed code searches with
// shared/config/search_path.hpp's find_data_file). No gtest here, so benches include it too.
#pragma once

#include <cstdlib>
#include <filesystem>

#ifndef SAI_DEFAULT_DATA_DIR
#error "SAI_DEFAULT_DATA_DIR is defined for tests (sai_test_support) and bench/ binaries only"
#endif

namespace sai::test {

inline std::filesystem::path data_dir() {
  const char* env = std::getenv("SAI_DATA_DIR");
  return std::filesystem::path(env != nullptr && *env != '\0' ? env : SAI_DEFAULT_DATA_DIR);
}

// The PbDlib 2D letters as CSV (one file per letter).
inline std::filesystem::path letters_dir() { return data_dir() / "letters2d" / "csv"; }

}  // namespace sai::test
