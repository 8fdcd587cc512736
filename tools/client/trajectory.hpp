// Teleop trajectories for `saictl stream`: a letter of the letters2d dataset (PbDlib 2D
// letters, CSV demo,t,x,y,...; dt 0.01 s, 1 unit = 1 cm) mapped onto a plane of the workspace,
// or a generic CSV t,x,y,z (seconds, metres, world frame).
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "shared/error.hpp"

namespace sai::client {

struct TrajectorySample {
  double t = 0.0;                    // s from the start
  std::array<double, 3> position{};  // world frame, m
};

struct PlaneMapping {
  std::string plane = "yz";        // letter x,y -> these two world axes
  std::array<double, 3> center{};  // world point of the letter origin
  double scale = 0.01;             // m per letter unit (1 unit = 1 cm)
};

// Letter CSV: demo `demo` (0-based) of the file, mapped by `map`. Generic CSV: as written.
Result<std::vector<TrajectorySample>> load_trajectory(const std::filesystem::path& file, int demo,
                                                      const PlaneMapping& map);
// True when the file is in the letters2d format (a header with demo,t,x,y; read by
// shared/io/demo_csv.hpp, the reader sai-skills uses too).
bool is_letter_file(const std::filesystem::path& file);
// Linear resampling to `rate_hz` (the recorded timing is kept).
std::vector<TrajectorySample> resample(const std::vector<TrajectorySample>& in, double rate_hz);
// Distance from p to the polyline through the samples.
double distance_to_path(const std::vector<TrajectorySample>& path, const std::array<double, 3>& p);
// The file `saictl stream` plays: a single letter A..Z (either case) is letters2d/csv/<L>.csv in
// the data search path (shared/config/search_path.hpp: --data-dir, SAI_DATA_DIR,
// <prefix>/share/sai/data, the checkout's ../shared/data from a build tree); anything else is a
// path, used as given. Not found: kNotFound naming every folder searched.
Result<std::filesystem::path> trajectory_file(std::string_view letter_or_path);

}  // namespace sai::client
