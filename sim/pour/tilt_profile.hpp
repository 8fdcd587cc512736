// Tilt profiles for scripted pours: the source container's tilt angle versus time, piecewise
// linear between (time, angle) points and held after the last one. The default profile is the
// same for every liquid (docs/pouring.md). Files: YAML `points: [[t_s, angle_deg], ...]`,
// optional `duration_s`; errors name the file and the field.
#pragma once

#include <filesystem>
#include <utility>
#include <vector>

#include "shared/error.hpp"

namespace sai::sim::pour {

struct TiltProfile {
  std::vector<std::pair<double, double>> points;  // (t in s, angle in rad), t increasing
  double duration_s = 0.0;                        // length of the scripted pour

  double angle_at(double t) const;
  // 0.3 s upright, then 0 -> 110 deg over 3 s, held until 5 s.
  static TiltProfile default_profile();
  // The default timing with another final angle and ramp time (tests: steeper tilt).
  static TiltProfile ramp(double final_deg, double ramp_s, double duration_s);
  static Result<TiltProfile> load(const std::filesystem::path& file);
};

}  // namespace sai::sim::pour
