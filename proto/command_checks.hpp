// Field checks of the commands an operator sends (via sai-host) to sai-rt, shared by both ends of
// the link (issue 13 §2, defence in depth): sai-host's gateway runs them before it forwards a
// command, and sai-rt's comms thread runs them again on everything it receives, so a process
// that talks to sai-rt directly gets no further than one that goes through sai-host.
// proto::decode has already checked size, parse, version and that every double is finite.
// Each check returns the wire Error to report (code + message naming the field and the value),
// or nothing when the field is valid.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>

#include "proto/codec.hpp"
#include "proto/limits.hpp"

namespace sai::proto {

inline constexpr double kMaxObstacleSize = 10.0;       // m, each size component
inline constexpr double kMaxObstacleDistance = 100.0;  // m, |position| per axis
inline constexpr double kMaxObstacleSpeed = 10.0;      // m/s, per axis
inline constexpr double kQuaternionNormTolerance = 0.1;

// Axis-aligned box in the world frame (the workspace of one robot).
struct Box3 {
  std::array<double, 3> min{};
  std::array<double, 3> max{};
  bool contains(double x, double y, double z) const {
    return x >= min[0] && x <= max[0] && y >= min[1] && y <= max[1] && z >= min[2] && z <= max[2];
  }
};

// `what`: the field path for messages, e.g. "goal.pose".
std::optional<v1::Error> check_orientation(const v1::Pose& pose, const std::string& what);
// Position inside `box`; `where` says whose box it is (for the message).
std::optional<v1::Error> check_position(const v1::Pose& pose, const std::string& what,
                                        const Box3& box, const std::string& where);
// Size dof, every |velocity[j]| <= vel_max[j].
std::optional<v1::Error> check_jog(const v1::JointJog& jog, std::span<const double> vel_max);
// At most kMaxObstaclesPerSet; known shapes; sizes in 0..kMaxObstacleSize; positions and
// velocities within bounds; an orientation, when given, a unit quaternion.
std::optional<v1::Error> check_obstacles(const v1::ObstacleSet& set);
// GoalPose grasp fields: at most kMaxGoalContacts non-zero allowed_contacts, approach_m in
// [0, kMaxGoalApproach] m.
inline constexpr int kMaxGoalContacts = 8;
inline constexpr double kMaxGoalApproach = 0.5;
std::optional<v1::Error> check_goal_grasp(const v1::GoalPose& goal);
// MODE_DIRECT, MODE_SHARED or MODE_AUTONOMOUS.
std::optional<v1::Error> check_mode(v1::Mode mode);

}  // namespace sai::proto
