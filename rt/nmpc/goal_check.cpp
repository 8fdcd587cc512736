#include "rt/nmpc/goal_check.hpp"

#include <algorithm>

#include "shared/math/quaternion.hpp"

namespace sai::rt::nmpc {

GoalCheck::GoalCheck(const robot::ArmModel& arm, std::span<const CapsuleGeom> bodies, double th)
    : tool_inv_(arm.chain.tool().inverse()),
      probe_(Geometry::primitive_with_mirror(geometry::Primitive::sphere(1e-3))),
      th_(th) {
  if (arm.collision_model != robot::CollisionModel::kSpheres) return;  // the TCP point
  const int last = arm.chain.dof();
  for (const auto& b : bodies) {
    if (b.link == last) hand_.push_back(b);
  }
}

Eigen::Vector3d GoalCheck::target_position(const GoalPose& goal) noexcept {
  const Eigen::Vector3d p(goal.position[0], goal.position[1], goal.position[2]);
  if (!(goal.approach_m > 0.0)) return p;
  const Eigen::Quaterniond q = math::quaternion_from_wxyz(goal.orientation);
  return p - goal.approach_m * (q.toRotationMatrix().col(2));
}

bool GoalCheck::hits(const Eigen::Isometry3d& tcp, const GoalPose& goal, bool allow,
                     const HorizonObstacles& obstacles) const noexcept {
  const Eigen::Isometry3d link = tcp * tool_inv_;
  const int n_allowed = std::clamp(goal.allowed_contacts_count, 0, kMaxAllowedContacts);
  Eigen::Vector3d a;
  Eigen::Vector3d b;
  for (int l = 0; l < obstacles.count(); ++l) {
    if (!obstacles.is_static(l)) continue;
    if (allow && obstacles.id(l) != 0) {
      const auto* end = goal.allowed_contacts.begin() + n_allowed;
      if (std::find(goal.allowed_contacts.begin(), end, obstacles.id(l)) != end) continue;
    }
    const auto& to = obstacles.pose(l, 0);
    const Geometry* og = obstacles.geometry(l);
    if (hand_.empty()) {
      if (sphere_bound(&probe_, tcp, og, to) > th_) continue;
      if (signed_distance(&probe_, tcp, og, to, a, b) < th_) return true;
      continue;
    }
    for (const auto& c : hand_) {
      const Eigen::Isometry3d tc = link * c.local;
      if (sphere_bound(c.shape.get(), tc, og, to) > th_) continue;
      if (signed_distance(c.shape.get(), tc, og, to, a, b) < th_) return true;
    }
  }
  return false;
}

bool GoalCheck::in_collision(const GoalPose& goal,
                             const HorizonObstacles& obstacles) const noexcept {
  Eigen::Isometry3d tcp = Eigen::Isometry3d::Identity();
  tcp.linear() = math::quaternion_from_wxyz(goal.orientation).toRotationMatrix();
  tcp.translation() = Eigen::Vector3d(goal.position[0], goal.position[1], goal.position[2]);
  if (hits(tcp, goal, true, obstacles)) return true;
  if (goal.approach_m > 0.0) {
    tcp.translation() = target_position(goal);
    if (hits(tcp, goal, false, obstacles)) return true;
  }
  return false;
}

}  // namespace sai::rt::nmpc
