#include "proto/command_checks.hpp"

#include <cmath>
#include <cstdio>

namespace sai::proto {

namespace {

std::string fmt3(double x, double y, double z) {
  char b[96];
  std::snprintf(b, sizeof(b), "(%.3f, %.3f, %.3f)", x, y, z);
  return b;
}

std::string num(double v) {
  char b[48];
  std::snprintf(b, sizeof(b), "%.6g", v);
  return b;
}

bool within(double v, double lo, double hi) { return v >= lo && v <= hi; }  // false for NaN

}  // namespace

std::optional<v1::Error> check_orientation(const v1::Pose& pose, const std::string& what) {
  const auto& q = pose.orientation();
  const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (!pose.has_orientation() || !(std::abs(n - 1.0) <= kQuaternionNormTolerance)) {
    return wire_error(v1::Error::OUT_OF_RANGE, what + ".orientation has norm " + num(n) +
                                                   "; send a unit quaternion (w, x, y, z)");
  }
  return std::nullopt;
}

std::optional<v1::Error> check_goal_grasp(const v1::GoalPose& goal) {
  if (goal.allowed_contacts_size() > kMaxGoalContacts) {
    return wire_error(v1::Error::OUT_OF_RANGE,
                      "goal.allowed_contacts has " + std::to_string(goal.allowed_contacts_size()) +
                          " ids; at most " + std::to_string(kMaxGoalContacts));
  }
  for (int i = 0; i < goal.allowed_contacts_size(); ++i) {
    if (goal.allowed_contacts(i) == 0) {
      return wire_error(v1::Error::OUT_OF_RANGE,
                        "goal.allowed_contacts[" + std::to_string(i) +
                            "] is 0; name obstacles by their non-zero ObstacleSet ids");
    }
  }
  if (!(goal.approach_m() >= 0.0 && goal.approach_m() <= kMaxGoalApproach)) {
    return wire_error(v1::Error::OUT_OF_RANGE,
                      "goal.approach_m " + num(goal.approach_m()) + " m is outside [0, 0.5]");
  }
  return std::nullopt;
}

std::optional<v1::Error> check_position(const v1::Pose& pose, const std::string& what,
                                        const Box3& box, const std::string& where) {
  const auto& v = pose.position();
  if (!box.contains(v.x(), v.y(), v.z())) {
    return wire_error(v1::Error::OUT_OF_RANGE,
                      what + ".position " + fmt3(v.x(), v.y(), v.z()) +
                          " m is outside the workspace " +
                          fmt3(box.min[0], box.min[1], box.min[2]) + " .. " +
                          fmt3(box.max[0], box.max[1], box.max[2]) + " of " + where);
  }
  return std::nullopt;
}

std::optional<v1::Error> check_jog(const v1::JointJog& jog, std::span<const double> vel_max) {
  if (static_cast<std::size_t>(jog.velocity_size()) != vel_max.size()) {
    return wire_error(v1::Error::OUT_OF_RANGE,
                      "jog.velocity has " + std::to_string(jog.velocity_size()) + " values; arm '" +
                          jog.arm() + "' has " + std::to_string(vel_max.size()) + " joints");
  }
  for (std::size_t j = 0; j < vel_max.size(); ++j) {
    const double v = jog.velocity(static_cast<int>(j));
    if (!(std::abs(v) <= vel_max[j])) {
      return wire_error(v1::Error::OUT_OF_RANGE, "jog.velocity[" + std::to_string(j) +
                                                     "] = " + num(v) + " exceeds the joint limit " +
                                                     num(vel_max[j]));
    }
  }
  return std::nullopt;
}

std::optional<v1::Error> check_obstacles(const v1::ObstacleSet& set) {
  if (set.obstacles_size() > kMaxObstaclesPerSet) {
    return wire_error(v1::Error::OUT_OF_RANGE,
                      std::to_string(set.obstacles_size()) + " obstacles; at most " +
                          std::to_string(kMaxObstaclesPerSet) + " per set");
  }
  for (int i = 0; i < set.obstacles_size(); ++i) {
    const auto& o = set.obstacles(i);
    const std::string what = "obstacles[" + std::to_string(i) + "]";
    if (!v1::Obstacle::Shape_IsValid(o.shape())) {
      return wire_error(v1::Error::OUT_OF_RANGE,
                        what + ".shape = " + std::to_string(static_cast<int>(o.shape())) +
                            " is not a known shape (SPHERE, BOX, CAPSULE, CYLINDER); an obstacle "
                            "that cannot be modelled is refused, not ignored");
    }
    const auto& s = o.size();
    if (!within(s.x(), 0, kMaxObstacleSize) || !within(s.y(), 0, kMaxObstacleSize) ||
        !within(s.z(), 0, kMaxObstacleSize)) {
      return wire_error(v1::Error::OUT_OF_RANGE, what + ".size " + fmt3(s.x(), s.y(), s.z()) +
                                                     " must be within 0..10 m on each axis");
    }
    const auto& p = o.pose().position();
    if (!within(p.x(), -kMaxObstacleDistance, kMaxObstacleDistance) ||
        !within(p.y(), -kMaxObstacleDistance, kMaxObstacleDistance) ||
        !within(p.z(), -kMaxObstacleDistance, kMaxObstacleDistance)) {
      return wire_error(v1::Error::OUT_OF_RANGE, what + ".pose.position " +
                                                     fmt3(p.x(), p.y(), p.z()) +
                                                     " is more than 100 m from the origin");
    }
    if (o.pose().has_orientation()) {
      if (auto e = check_orientation(o.pose(), what + ".pose")) return e;
    }
    const auto& v = o.velocity();
    if (!within(v.x(), -kMaxObstacleSpeed, kMaxObstacleSpeed) ||
        !within(v.y(), -kMaxObstacleSpeed, kMaxObstacleSpeed) ||
        !within(v.z(), -kMaxObstacleSpeed, kMaxObstacleSpeed)) {
      return wire_error(v1::Error::OUT_OF_RANGE, what + ".velocity " + fmt3(v.x(), v.y(), v.z()) +
                                                     " m/s exceeds 10 m/s on an axis");
    }
  }
  return std::nullopt;
}

std::optional<v1::Error> check_mode(v1::Mode mode) {
  if (mode != v1::MODE_DIRECT && mode != v1::MODE_SHARED && mode != v1::MODE_AUTONOMOUS) {
    return wire_error(v1::Error::OUT_OF_RANGE, "set_mode.mode = " + std::to_string(mode) +
                                                   " must be DIRECT, SHARED or AUTONOMOUS");
  }
  return std::nullopt;
}

}  // namespace sai::proto
