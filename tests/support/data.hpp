// The team's datasets for tests (DESIGN.md §2): read at run time from SAI_DATA_DIR (default
// ../shared/data beside the checkout; support/data_dir.hpp), never copied into the repository.
// One policy for every test that needs them: missing data is a FAILURE with a message that says
// which path was looked for and how to point the tests at the data, never a skip or a pass.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "support/data_dir.hpp"

namespace sai::test {

// Empty when `path` exists; otherwise what is missing and what to do.
inline std::string missing_data_message(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) return {};
  const char* env = std::getenv("SAI_DATA_DIR");
  return "test data missing: " + path.string() + " does not exist (data folder " +
         data_dir().string() +
         (env != nullptr && *env != '\0' ? ", from SAI_DATA_DIR"
                                         : ", the default; SAI_DATA_DIR unset") +
         ") -> set SAI_DATA_DIR to the folder holding letters2d/ (the team's shared/data), or put "
         "that folder at ../shared/data beside the checkout";
}

}  // namespace sai::test

// Fails the current test (fatally, like ASSERT_*) when the dataset file or folder is missing.
#define SAI_REQUIRE_DATA(path)                                                     \
  do {                                                                             \
    const std::string sai_missing_data_ = ::sai::test::missing_data_message(path); \
    ASSERT_TRUE(sai_missing_data_.empty()) << sai_missing_data_;                   \
  } while (0)
