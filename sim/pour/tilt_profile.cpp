#include "sim/pour/tilt_profile.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "shared/config/yaml_util.hpp"

namespace sai::sim::pour {

double TiltProfile::angle_at(double t) const {
  if (points.empty()) return 0.0;
  if (t <= points.front().first) return points.front().second;
  for (std::size_t i = 1; i < points.size(); ++i) {
    if (t <= points[i].first) {
      const auto [t0, a0] = points[i - 1];
      const auto [t1, a1] = points[i];
      const double s = t1 > t0 ? (t - t0) / (t1 - t0) : 1.0;
      return a0 + s * (a1 - a0);
    }
  }
  return points.back().second;
}

TiltProfile TiltProfile::ramp(double final_deg, double ramp_s, double duration_s) {
  TiltProfile p;
  const double k = std::numbers::pi / 180.0;
  p.points = {{0.0, 0.0}, {0.3, 0.0}, {0.3 + ramp_s, final_deg * k}};
  p.duration_s = duration_s;
  return p;
}

TiltProfile TiltProfile::default_profile() { return ramp(110.0, 3.0, 5.0); }

Result<TiltProfile> TiltProfile::load(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  auto keys = root->expect_keys({"points", "duration_s"});
  if (!keys) return std::unexpected(keys.error());
  auto pts = root->child("points");
  if (!pts) return std::unexpected(pts.error());
  if (!pts->is_sequence() || pts->size() < 2) {
    return std::unexpected(pts->error(
        ErrorCode::kInvalidArgument,
        "expected a list of at least two [time_s, angle_deg] pairs, e.g. [[0, 0], [3, 110]]"));
  }
  TiltProfile p;
  for (std::size_t i = 0; i < pts->size(); ++i) {
    auto item = pts->at(i);
    if (!item) return std::unexpected(item.error());
    auto v = item->as_doubles();
    if (!v) return std::unexpected(v.error());
    if (v->size() != 2) {
      return std::unexpected(item->error(
          ErrorCode::kInvalidArgument,
          "expected [time_s, angle_deg], got " + std::to_string(v->size()) + " numbers"));
    }
    const double t = (*v)[0], a = (*v)[1];
    if (!p.points.empty() && t <= p.points.back().first) {
      return std::unexpected(item->error(
          ErrorCode::kInvalidArgument, "times must increase, got " + std::to_string(t) + " after " +
                                           std::to_string(p.points.back().first)));
    }
    if (t < 0.0 || a < -30.0 || a > 180.0) {
      return std::unexpected(item->error(ErrorCode::kInvalidArgument,
                                         "time must be >= 0 and angle in [-30, 180] deg, got [" +
                                             std::to_string(t) + ", " + std::to_string(a) + "]"));
    }
    p.points.emplace_back(t, a * std::numbers::pi / 180.0);
  }
  auto dur = root->get_double("duration_s", p.points.back().first + 1.0);
  if (!dur) return std::unexpected(dur.error());
  if (*dur <= 0.0 || *dur > 600.0) {
    return make_error(
        ErrorCode::kInvalidArgument,
        file.string() + ": duration_s: must be in (0, 600] s, got " + std::to_string(*dur));
  }
  p.duration_s = *dur;
  return p;
}

}  // namespace sai::sim::pour
