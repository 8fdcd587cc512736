// PlanCheck: the independent check every NMPC-MP plan passes before it is returned (DESIGN.md
// §4: SLSQP may report success with violated constraints; a violating plan is never executed).
// It shares only the model (arm, capsules, obstacle poses over the horizon) with the optimiser,
// none of its screening, aggregation or margins. For the inputs U from the state q0 it checks:
//  * the trajectory the plan commands (q advanced by u_k at check_substeps samples per model
//    step, u_{ch-1} held to ph), at every sample after q0:
//  * every joint position finite; a joint with position limits outside
//    [q_min + limit_margin / 2, q_max - limit_margin / 2] fails unless it is not moving further
//    out than q0 (so an arm that starts near a limit can still leave it);
//  * every (capsule, obstacle) pair (no screening): the minimum signed distance of the sample
//    must be >= min(TH, sd(q0)) - check_tol, i.e. closer than TH only if the state already is
//    and no closer than now (the arm can still move away from an obstacle that came to it);
//  * every self-collision pair (rt/nmpc/self_collision.hpp): >= min(margin_m, now) - check_tol.
// The bounding-sphere bound replaces FCL where it already exceeds TH + 5 cm.
// Allocation: only in the constructor.
#pragma once

#include <span>
#include <vector>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/horizon_obstacles.hpp"
#include "rt/nmpc/nmpc_params.hpp"
#include "rt/nmpc/self_collision.hpp"

namespace sai::rt::nmpc {

class PlanCheck {
 public:
  PlanCheck(const robot::ArmModel& arm, const NmpcParams& params,
            std::span<const CapsuleGeom> capsules, std::span<const SelfPair> self_pairs,
            const HorizonObstacles& obstacles);

  // True if the plan U (ch x dof inputs, finite) from q0 passes; min_sd is the minimum signed
  // distance to obstacles over the samples after q0 (+inf if U is not finite).
  bool check(const hal::JointArray& q0, const double* u, double& min_sd) noexcept;
  // The minimum self-collision distance of the last check()'s samples after q0 (+inf: none).
  double last_min_self_sd() const noexcept { return min_self_sd_; }

 private:
  // Min signed distance of the arm at q (sample s of the obstacles) over all pairs.
  double min_distance(const hal::JointArray& q, int s) noexcept;
  bool limits_ok(const hal::JointArray& q0, const hal::JointArray& q) const noexcept;

  const robot::ArmModel& arm_;
  const NmpcParams& params_;
  std::span<const CapsuleGeom> capsules_;
  std::span<const SelfPair> self_pairs_;
  const HorizonObstacles& obstacles_;
  double min_self_sd_ = 0.0;
  int n_;
  int samples_;
  std::vector<hal::JointArray> q_;  // [samples]
  kinematics::ChainState fk_;
};

}  // namespace sai::rt::nmpc
