// RmrcPlanner: resolved-rate motion control (eq. 2.19) — joint velocities
//   u = J^T (J J^T + lambda^2 I)^-1 [K_p e_p; K_o e_o]
// from the geometric Jacobian, with e_p the position error and e_o = 2 * sgn(w) * vec(q_d q^-1)
// the orientation error in the world frame, a damped least-squares pseudo-inverse, Cartesian
// speed caps and joint velocity limits. No obstacle or position-limit constraints (the servo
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
};

}  // namespace sai::rt
