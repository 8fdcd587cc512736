#include "rt/plan/rmrc_planner.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "shared/math/quaternion.hpp"

namespace sai::rt {

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::kOk:
      return "ok";
    case PlanStatus::kNoGoal:
      return "no-goal";
    case PlanStatus::kReached:
      return "reached";
    case PlanStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

RmrcPlanner::RmrcPlanner(const robot::ArmModel& arm, RmrcOptions options)
    : arm_(arm), options_(options) {
  jac_.resize(6, arm.chain.dof());
}

void RmrcPlanner::velocity(std::span<const double> q, const GoalPose& goal, hal::JointArray& u,
                           double& pos_err, double& ori_err) noexcept {
  const int n = arm_.chain.dof();
  arm_.chain.forward(q, fk_);
  arm_.chain.ee_jacobian(fk_, jac_);
  const Eigen::Vector3d p_goal(goal.position[0], goal.position[1], goal.position[2]);
  const Eigen::Quaterniond q_goal = math::quaternion_from_wxyz(goal.orientation);
  const Eigen::Vector3d ep = p_goal - fk_.ee.translation();
  const Eigen::Vector3d eo = math::angular_error(q_goal, Eigen::Quaterniond(fk_.ee.linear()));
  pos_err = ep.norm();
  ori_err = eo.norm();

  Eigen::Vector3d v = options_.k_pos * ep;
  if (v.norm() > options_.max_linear) v *= options_.max_linear / v.norm();
  Eigen::Vector3d w = options_.k_ori * eo;
  if (w.norm() > options_.max_angular) w *= options_.max_angular / w.norm();
  Eigen::Matrix<double, 6, 1> twist;
  twist << v, w;
  const Eigen::Matrix<double, 6, 6> jjt =
      jac_ * jac_.transpose() +
      options_.damping * options_.damping * Eigen::Matrix<double, 6, 6>::Identity();
  const Eigen::Matrix<double, 6, 1> y = jjt.ldlt().solve(twist);
  const kinematics::JointVector qd = jac_.transpose() * y;
  // Scale uniformly so every joint stays within its velocity limit (keeps the direction).
  double scale = 1.0;
  for (int j = 0; j < n; ++j) {
    const double lim = arm_.limits[static_cast<std::size_t>(j)].vel_max;
    if (std::abs(qd[j]) > lim) scale = std::min(scale, lim / std::abs(qd[j]));
  }
  u.fill(0.0);
  for (int j = 0; j < n; ++j)
    u[static_cast<std::size_t>(j)] = std::isfinite(qd[j]) ? qd[j] * scale : 0.0;
}

PlanStatus RmrcPlanner::plan(const PlannerInput& in, Plan& out) noexcept {
  if (in.goal == nullptr || in.state == nullptr) return PlanStatus::kNoGoal;
  const auto& st = *in.state;
  double pe = 0.0;
  double oe = 0.0;
  out.steps = 1;
  out.dt = options_.plan_dt;
  velocity(std::span<const double>(st.position.data(), static_cast<std::size_t>(arm_.chain.dof())),
           *in.goal, out.velocity[0], pe, oe);
  out.stamp_ns = in.now_ns;
  if (pe < options_.reached_pos && oe < options_.reached_ori) {
    out.velocity[0].fill(0.0);
    return PlanStatus::kReached;
  }
  return PlanStatus::kOk;
}

}  // namespace sai::rt
