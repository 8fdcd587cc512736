// Motion bounds for the continuous clearance check (issue 20 §2): how far any point of a robot
// capsule can move when the joints move by |dq_j|.
//
// Bound (revolute joints): a point p on capsule c (rigidly on link L) moves with velocity
// sum_{j < L} qdot_j * axis_j x (p - o_j), so |pdot| <= sum_j |qdot_j| * |p - o_j|. The distance
// |p - o_j| from a point on joint j's axis to p does not depend on q: it is at most the sum of
// the fixed offsets between consecutive joint-axis points from j to L (each is a rigid
// transform rotated about an axis through its own origin, so its length is constant) plus the
// capsule's farthest surface point from joint L's axis point. lever(c, j) is that sum. A
// prismatic joint moves every downstream point by |dq_j| (lever 1) and adds
// max(|q_min|, |q_max|) to the offsets of the joints before it.
// Along a straight joint-space segment q(t) = q_a + t (q_b - q_a), t in [0, 1], every point of
// capsule c therefore moves at uniform speed at most  m_c = sum_j lever(c, j) |q_b,j - q_a,j|,
// and the signed distance between c and any obstacle (1-Lipschitz in every point's motion) obeys
//   sd(t) >= max(sd(0) - t (m_c + m_o), sd(1) - (1 - t)(m_c + m_o))
//         >= (sd(0) + sd(1) - m_c - m_o) / 2,
// where m_o bounds the obstacle's own motion over the segment. PlanCheck uses this bound and
// bisects the segment where it is not enough.
// Allocation: only in the constructor.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "rt/nmpc/collision_world.hpp"
#include "shared/kinematics/chain.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {

class CapsuleLevers {
 public:
  CapsuleLevers() = default;
  CapsuleLevers(const robot::ArmModel& arm, std::span<const CapsuleGeom> capsules);

  int capsules() const noexcept { return static_cast<int>(lever_.size()); }
  // lever(c, j): m/rad (revolute) or 1 (prismatic); 0 for joints after the capsule's link.
  double lever(int c, int j) const noexcept {
    return lever_[static_cast<std::size_t>(c)][static_cast<std::size_t>(j)];
  }
  // Bound on the path length of any point of capsule c for joint motion |dq| (size >= dof).
  double motion(int c, const double* dq_abs) const noexcept;
  // max over capsules of motion(c, dq_abs).
  double max_motion(const double* dq_abs) const noexcept;

 private:
  int dof_ = 0;
  std::vector<std::array<double, kinematics::kMaxDof>> lever_;
};

}  // namespace sai::rt::nmpc
