#include "rt/nmpc/motion_bound.hpp"

#include <algorithm>
#include <cmath>

namespace sai::rt::nmpc {

CapsuleLevers::CapsuleLevers(const robot::ArmModel& arm, std::span<const CapsuleGeom> capsules)
    : dof_(arm.chain.dof()) {
  const auto& chain = arm.chain;
  const int n = dof_;
  // offset[i]: |o_{i+1} - o_i| for i < n - 1 (joint-axis points in consecutive frames).
  std::array<double, kinematics::kMaxDof> offset{};
  for (int i = 0; i + 1 < n; ++i) {
    const Eigen::Isometry3d t = chain.joint(i).post * chain.joint(i + 1).pre;
    double len = t.translation().norm();
    if (chain.joint(i).type == kinematics::JointType::kPrismatic) {
      const auto& lim = arm.limits[static_cast<std::size_t>(i)];
      len += std::max(std::abs(lim.pos_min), std::abs(lim.pos_max));
    }
    offset[static_cast<std::size_t>(i)] = len;
  }
  lever_.resize(capsules.size());
  for (std::size_t c = 0; c < capsules.size(); ++c) {
    auto& lv = lever_[c];
    lv.fill(0.0);
    const auto& cap = capsules[c];
    const int link = cap.link;  // frame after joint link - 1
    if (link <= 0) continue;    // on the base: never moves
    // Farthest surface point of the capsule from joint (link - 1)'s axis point: the segment
    // end points in that joint's post frame, plus the radius.
    const Eigen::Isometry3d in_joint = chain.joint(link - 1).post * cap.local;
    const double half = cap.shape->prim.half_length;
    const Eigen::Vector3d e0 = in_joint * Eigen::Vector3d(0, 0, -half);
    const Eigen::Vector3d e1 = in_joint * Eigen::Vector3d(0, 0, half);
    double reach = std::max(e0.norm(), e1.norm()) + cap.shape->prim.radius;
    if (chain.joint(link - 1).type == kinematics::JointType::kPrismatic) {
      const auto& lim = arm.limits[static_cast<std::size_t>(link - 1)];
      reach += std::max(std::abs(lim.pos_min), std::abs(lim.pos_max));
    }
    for (int j = link - 1; j >= 0; --j) {
      lv[static_cast<std::size_t>(j)] =
          chain.joint(j).type == kinematics::JointType::kPrismatic ? 1.0 : reach;
      if (j > 0) reach += offset[static_cast<std::size_t>(j - 1)];
    }
  }
}

double CapsuleLevers::motion(int c, const double* dq_abs) const noexcept {
  const auto& lv = lever_[static_cast<std::size_t>(c)];
  double m = 0.0;
  for (int j = 0; j < dof_; ++j) m += lv[static_cast<std::size_t>(j)] * dq_abs[j];
  return m;
}

double CapsuleLevers::max_motion(const double* dq_abs) const noexcept {
  double m = 0.0;
  for (int c = 0; c < capsules(); ++c) m = std::max(m, motion(c, dq_abs));
  return m;
}

}  // namespace sai::rt::nmpc
