// Demonstration files (../shared/data/letters2d/README.md format): CSV with header
// `demo,t,x,y[,z],...`, one row per sample, grouped by `demo`, ordered by `t`.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "host/skill/hsmm.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

Result<std::vector<Trajectory>> load_demos_csv(const std::filesystem::path& file);

// Subset of demonstrations: "all", "first:N", "last:N", "first:-N" (all but the last N),
// "last:-N" (all but the first N).
Result<std::vector<Trajectory>> select_demos(const std::vector<Trajectory>& demos,
                                             const std::string& spec);

// Sorted *.csv files of a folder (the skill name is the file stem).
Result<std::vector<std::filesystem::path>> list_files(const std::filesystem::path& dir,
                                                      const std::string& suffix);

}  // namespace sai::host::skill
