// GoalCheck (issue 20 §3): is a goal unsolvable because the hand itself would be in collision
// there? With `collision_model: spheres` the arm's bodies on its last link (the hand, finger and
// wrist spheres) are placed where the goal puts them (last-link pose = goal * tool^-1) and tested
// against the static obstacles: a body within TH of one, other than those in the goal's
// allowed_contacts, refuses the goal. With approach_m > 0 the pre-grasp pose is tested too, with
// no contact allowed. The capsule model (whose r 0.09 wrist + hand capsule would swallow any
// grasped object) and arms without bodies on the last link keep the former test of a point at
// the TCP, so the shipped capsule scenes are unchanged. Allocation: only in the constructor.
#pragma once

#include <span>
#include <vector>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/horizon_obstacles.hpp"
#include "rt/plan/targets.hpp"

namespace sai::rt::nmpc {

class GoalCheck {
 public:
  GoalCheck(const robot::ArmModel& arm, std::span<const CapsuleGeom> bodies, double th);

  bool in_collision(const GoalPose& goal, const HorizonObstacles& obstacles) const noexcept;
  // The TCP position the planner steers to: the goal, or approach_m back along its tool z.
  static Eigen::Vector3d target_position(const GoalPose& goal) noexcept;
  int hand_bodies() const noexcept { return static_cast<int>(hand_.size()); }

 private:
  bool hits(const Eigen::Isometry3d& tcp, const GoalPose& goal, bool allow,
            const HorizonObstacles& obstacles) const noexcept;

  std::vector<CapsuleGeom> hand_;  // bodies on the last link
  Eigen::Isometry3d tool_inv_;     // TCP -> last link
  Geometry probe_;                 // the TCP point (no hand bodies)
  double th_;
};

}  // namespace sai::rt::nmpc
