#include "tools/client/trajectory.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "shared/config/search_path.hpp"
#include "shared/io/demo_csv.hpp"

namespace sai::client {

Result<std::filesystem::path> trajectory_file(std::string_view letter_or_path) {
  if (letter_or_path.size() == 1 && std::isalpha(static_cast<unsigned char>(letter_or_path[0]))) {
    const char letter =
        static_cast<char>(std::toupper(static_cast<unsigned char>(letter_or_path[0])));
    return config::find_data_file("letters2d/csv/" + std::string(1, letter) + ".csv");
  }
  if (letter_or_path.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "empty trajectory: give a letter A..Z or a CSV file");
  }
  return std::filesystem::path(letter_or_path);
}

bool is_letter_file(const std::filesystem::path& file) { return io::is_demo_csv(file); }

namespace {

Result<std::vector<TrajectorySample>> load_letter(const std::filesystem::path& file, int demo,
                                                  const PlaneMapping& map) {
  auto axis = [](char c) { return c == 'x' ? 0 : c == 'y' ? 1 : c == 'z' ? 2 : -1; };
  const int a0 = map.plane.size() == 2 ? axis(map.plane[0]) : -1;
  const int a1 = map.plane.size() == 2 ? axis(map.plane[1]) : -1;
  if (a0 < 0 || a1 < 0 || a0 == a1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--plane '" + map.plane + "': use xy, xz, yz, yx, zx or zy");
  }
  auto csv = io::read_demo_csv(file);  // the one letters2d reader (shared/io/demo_csv.hpp)
  if (!csv) return std::unexpected(csv.error());
  const auto it = csv->demos.find(demo);
  if (it == csv->demos.end()) {
    return make_error(ErrorCode::kNotFound, file.string() + ": no samples for demo " +
                                                std::to_string(demo) + "; the file has demos " +
                                                std::to_string(csv->demos.begin()->first) + ".." +
                                                std::to_string(csv->demos.rbegin()->first));
  }
  std::vector<TrajectorySample> out;
  for (const auto& d : it->second) {
    TrajectorySample s;
    s.t = d.t * 0.01;  // sample index, dt = 0.01 s
    s.position = map.center;
    s.position[static_cast<std::size_t>(a0)] += map.scale * d.p[0];
    s.position[static_cast<std::size_t>(a1)] += map.scale * d.p[1];
    out.push_back(s);
  }
  return out;
}

// CSV t,x,y,z (seconds, metres, world frame) after one header line.
Result<std::vector<TrajectorySample>> load_world_csv(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);  // header
  std::vector<TrajectorySample> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      char* end = nullptr;
      const double d = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || !std::isfinite(d)) {
        return make_error(ErrorCode::kParse, file.string() + ":" + std::to_string(line_no) + ": '" +
                                                 cell + "' is not a finite number");
      }
      v.push_back(d);
    }
    if (v.size() < 4) {
      return make_error(ErrorCode::kParse, file.string() + ":" + std::to_string(line_no) +
                                               ": expected t,x,y,z (header line first)");
    }
    out.push_back({v[0], {v[1], v[2], v[3]}});
  }
  if (out.empty()) return make_error(ErrorCode::kNotFound, file.string() + ": no samples");
  return out;
}

}  // namespace

Result<std::vector<TrajectorySample>> load_trajectory(const std::filesystem::path& file, int demo,
                                                      const PlaneMapping& map) {
  if (!std::ifstream(file)) {
    return make_error(ErrorCode::kNotFound,
                      "cannot read trajectory " + file.string() +
                          " (a letter A..Z is looked up in the data search path)");
  }
  auto out = is_letter_file(file) ? load_letter(file, demo, map) : load_world_csv(file);
  if (!out) return out;
  const double t0 = out->front().t;
  for (auto& s : *out) s.t -= t0;
  return out;
}

std::vector<TrajectorySample> resample(const std::vector<TrajectorySample>& in, double rate_hz) {
  if (in.size() < 2 || !(rate_hz > 0)) return in;
  std::vector<TrajectorySample> out;
  const double dt = 1.0 / rate_hz;
  std::size_t k = 0;
  for (double t = 0.0; t <= in.back().t + 1e-9; t += dt) {
    while (k + 2 < in.size() && in[k + 1].t < t) ++k;
    const auto& a = in[k];
    const auto& b = in[k + 1];
    const double u = b.t > a.t ? std::clamp((t - a.t) / (b.t - a.t), 0.0, 1.0) : 0.0;
    TrajectorySample s;
    s.t = t;
    for (int i = 0; i < 3; ++i) {
      s.position[static_cast<std::size_t>(i)] = a.position[static_cast<std::size_t>(i)] * (1 - u) +
                                                b.position[static_cast<std::size_t>(i)] * u;
    }
    out.push_back(s);
  }
  return out;
}

double distance_to_path(const std::vector<TrajectorySample>& path, const std::array<double, 3>& p) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < path.size() || (i == 0 && path.size() == 1); ++i) {
    const auto& a = path[i].position;
    const auto& b = path.size() == 1 ? a : path[i + 1].position;
    double ab2 = 0, apab = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = b[k] - a[k];
      ab2 += d * d;
      apab += (p[k] - a[k]) * d;
    }
    const double u = ab2 > 0 ? std::clamp(apab / ab2, 0.0, 1.0) : 0.0;
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double c = a[k] + u * (b[k] - a[k]) - p[k];
      d2 += c * c;
    }
    best = std::min(best, d2);
    if (path.size() == 1) break;
  }
  return std::sqrt(best);
}

}  // namespace sai::client
