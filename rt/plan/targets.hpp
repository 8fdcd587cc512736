// Fixed-size, trivially copyable messages between sai-rt's threads (DESIGN.md §3 hand-off):
//   comms -> planner: GoalPose, ObstacleSet (latest value wins, TripleBuffer)
//   planner -> servo: Plan (latest plan wins, TripleBuffer)
#pragma once

#include <array>
#include <cstdint>

#include "hal/types.hpp"

namespace sai::rt {

inline constexpr int kMaxAllowedContacts = 8;

// End-effector goal in the world frame (the robot YAML's base frames are in the world frame).
// Grasp fields (issue 20 §3, docs/protocol.md GoalPose): `allowed_contacts` lists the obstacle
// ids the hand may touch at the goal (the object to grasp; the goal check leaves them out);
// `approach_m` > 0 makes the planner's target the pre-grasp pose approach_m back along the
// goal's tool z (the goal check tests the hand at both poses).
struct GoalPose {
  std::array<double, 3> position{};                 // m
  std::array<double, 4> orientation{1.0, 0, 0, 0};  // unit quaternion w, x, y, z
  std::int64_t stamp_ns = 0;
  std::uint64_t seq = 0;
  std::array<std::uint32_t, kMaxAllowedContacts> allowed_contacts{};
  int allowed_contacts_count = 0;  // 0..kMaxAllowedContacts
  double approach_m = 0.0;         // [0, kMaxApproachM]
};
inline constexpr double kMaxApproachM = 0.5;

enum class ObstacleShape : std::uint8_t { kSphere = 0, kBox, kCapsule, kCylinder };

struct Obstacle {
  std::uint32_t id = 0;
  ObstacleShape shape = ObstacleShape::kSphere;
  std::array<double, 3> position{};                 // centre, world frame, at stamp_ns
  std::array<double, 4> orientation{1.0, 0, 0, 0};  // w, x, y, z
  // sphere: {radius}; box: {x, y, z} full edge lengths; capsule / cylinder: {radius, length}
  // (axis along the local z).
  std::array<double, 3> size{};
  std::array<double, 3> velocity{};  // m/s, linear; used to predict the pose over the horizon
};

inline constexpr int kMaxObstacles = 32;

struct ObstacleSet {
  int count = 0;
  std::array<Obstacle, kMaxObstacles> items{};
  std::int64_t stamp_ns = 0;  // time the positions refer to
  std::uint64_t seq = 0;
};

inline constexpr int kMaxPlanSteps = 64;

// Joint-velocity plan: velocity[k] applies during [stamp + k dt, stamp + (k+1) dt); the last one
// is held after the end (until the plan goes stale). `stamp_ns` is the plan's time origin (the
// planning step it was computed in: interpolation and planner liveness); `goal_stamp_ns` /
// `goal_seq` name the goal it serves (motion authority, docs/safety.md): the servo loop executes
// a plan only while that goal is current (not cleared by an e-stop, fault, hold, reset, cancel or
// a later jog). The PlannerThread fills the goal fields, not the planners.
struct Plan {
  int steps = 0;
  double dt = 0.0;  // s
  std::array<hal::JointArray, kMaxPlanSteps> velocity{};
  std::int64_t stamp_ns = 0;
  std::uint64_t seq = 0;
  std::int64_t goal_stamp_ns = 0;  // GoalPose::stamp_ns of the goal served (0: none, never runs)
  std::uint64_t goal_seq = 0;
};

}  // namespace sai::rt
