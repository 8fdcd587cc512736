#include "host/pour/action_handler.hpp"

#include <algorithm>
#include <cmath>

namespace sai::host::pour {

Eigen::Vector3d pour_position(const Eigen::Vector3d& receiver_position,
                              double source_inner_diameter, double source_depth,
                              double grasp_height, double pivot_z) {
  const double lead = 0.5 * source_inner_diameter + 0.25 * (source_depth - grasp_height);
  return Eigen::Vector3d(receiver_position.x() - lead, receiver_position.y(), pivot_z);
}

HandlerState apply_action(const HandlerGeometry& g, const HandlerLimits& l, const HandlerState& s,
                          const PourCommand& action, double weight_g, double target_g, double dt) {
  const double w = std::clamp(action.rotation_speed, -l.max_rotation_speed, l.max_rotation_speed);
  const double v = std::clamp(std::abs(action.translation_speed), 0.0, l.max_translation_speed);
  const Eigen::Vector3d& t = g.pour_position;
  const double rx = g.receiver_inner_radius;
  HandlerState n = s;
  n.above =
      std::abs(s.pivot.x() - t.x()) <= 0.25 * rx && std::abs(s.pivot.y() - t.y()) <= 0.25 * rx;
  if (!n.above) {
    Eigen::Vector3d d;
    if (s.pivot.z() - g.source_clearance >= g.receiver_top_z + 0.01) {
      d = Eigen::Vector3d(t.x(), t.y(), s.pivot.z()) - s.pivot;  // horizontally towards T
    } else {
      d = Eigen::Vector3d::UnitZ();  // too low: move up first
    }
    const double len = d.norm();
    if (len > 1e-9) n.pivot = s.pivot + std::min(len, v * dt) * d / len;
    n.tilt = std::max(0.0, s.tilt - l.max_rotation_speed * dt);  // stay upright while moving
  } else if (!l.stop_rule) {
    n.tilt = std::clamp(s.tilt + w * dt, 0.0, l.max_tilt_rad);
  } else if (!s.filled && weight_g < target_g - l.tolerance_g) {
    n.tilt = std::clamp(s.tilt + w * dt, 0.0, l.max_tilt_rad);
  } else {
    n.filled = true;
    n.tilt = std::max(0.0, s.tilt - std::max(std::abs(w), 0.5) * dt);
  }
  return n;
}

}  // namespace sai::host::pour
