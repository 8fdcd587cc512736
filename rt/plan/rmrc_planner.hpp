// RmrcPlanner: resolved-rate motion control (eq. 2.19) — joint velocities
//   u = J^T (J J^T + lambda^2 I)^-1 [K_p e_p; K_o e_o]
// from the geometric Jacobian, with e_p the position error and e_o = 2 * sgn(w) * vec(q_d q^-1)
// the orientation error in the world frame, a damped least-squares pseudo-inverse, Cartesian
// speed caps and joint velocity limits. Acceleration: the step from the arm's velocity to u is
// scaled by one factor for every joint, so that no joint needs more than its acc_max over the
// planning period; the servo's limiter clamps each joint on its own, and a joint-by-joint clamp
// bends the Cartesian path when the motion reverses (a cup tilted about a pivot ahead of the hand
// lifted and slid ~15 mm when the tilt turned back: docs/pouring.md), while a common factor
// blends the old twist into the new one. No obstacle or position-limit constraints (the servo
// limiter still keeps joints in range): the no-planner baseline, and the goal tracker used when
// sai-rt runs without NMPC.
#pragma once

#include "rt/plan/planner.hpp"
#include "shared/kinematics/chain.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt {

struct RmrcOptions {
  double k_pos = 2.0;         // 1/s
  double k_ori = 2.0;         // 1/s
  double max_linear = 0.25;   // m/s
  double max_angular = 1.0;   // rad/s
  double damping = 0.02;      // lambda of the damped pseudo-inverse
  double reached_pos = 1e-3;  // m
  double reached_ori = 1e-2;  // rad
  double plan_dt = 0.05;      // s; the plan holds one velocity
  // Fraction of each joint's acc_max one planning period may use (<= 0: no acceleration
  // scaling, the servo's joint-by-joint limiter alone).
  double accel_fraction = 1.0;
};

class RmrcPlanner : public Planner {
 public:
  RmrcPlanner(const robot::ArmModel& arm, RmrcOptions options = {});
  PlanStatus plan(const PlannerInput& in, Plan& out) noexcept override;
  const char* name() const noexcept override { return "rmrc"; }

  // One resolved-rate step at joint positions q toward goal (for tests and baselines).
  // Returns the position and orientation error norms.
  void velocity(std::span<const double> q, const GoalPose& goal, hal::JointArray& u,
                double& pos_err, double& ori_err) noexcept;

 private:
  const robot::ArmModel& arm_;
  RmrcOptions options_;
  kinematics::ChainState fk_;
  kinematics::Jacobian6 jac_;
  std::int64_t last_plan_ns_ = 0;
  hal::JointArray last_u_{};  // the last plan's velocity
  hal::JointArray last_a_{};  // and its step / period
};

}  // namespace sai::rt
