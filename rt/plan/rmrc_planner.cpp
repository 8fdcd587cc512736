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
  if (in.goal == nullptr || in.state == nullptr) {
    last_plan_ns_ = 0;  // the next plan starts from the measured velocity
    return PlanStatus::kNoGoal;
  }
  const auto& st = *in.state;
  double pe = 0.0;
  double oe = 0.0;
  out.steps = 1;
  out.dt = options_.plan_dt;
  const int n = arm_.chain.dof();
  velocity(std::span<const double>(st.position.data(), static_cast<std::size_t>(n)), *in.goal,
           out.velocity[0], pe, oe);
  // One factor for every joint's velocity step (see the header): the joints stay coordinated.
  // The step starts from the last plan's velocity while plans follow each other (the servo
  // reaches each within the period), else from the arm's measured velocity.
  bool chained = last_plan_ns_ != 0 && in.now_ns > last_plan_ns_ &&
                 static_cast<double>(in.now_ns - last_plan_ns_) * 1e-9 <= 2.0 * options_.plan_dt;
  for (int j = 0; j < n && chained; ++j) {  // the arm did not follow (held, stopped): restart
    const auto k = static_cast<std::size_t>(j);
    chained =
        std::abs(st.velocity[k] - last_u_[k]) <= 4.0 * arm_.limits[k].acc_max * options_.plan_dt;
  }
  const double period =
      chained ? static_cast<double>(in.now_ns - last_plan_ns_) * 1e-9 : options_.plan_dt;
  last_plan_ns_ = in.now_ns;
  if (options_.accel_fraction > 0.0) {
    // The step d_j = s * (u_j - from_j) must keep joint j's acceleration d_j / period within
    // +-accel_fraction * acc_max and its change from the last step's within jerk_max * period
    // (the servo's limits): the largest common s in [0, 1] that every joint allows. Where no s
    // satisfies every joint's lower bound too (a joint must go on accelerating while another must
    // not), the servo's limiter does the rest.
    double s_hi = 1.0;
    for (int j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(j);
      const auto& lim = arm_.limits[k];
      const double from = chained ? last_u_[k] : st.velocity[k];
      last_u_[k] = std::isfinite(from) ? from : 0.0;
      if (!chained) last_a_[k] = 0.0;
      const double a_max = options_.accel_fraction * lim.acc_max;
      const double da = options_.accel_fraction * lim.jerk_max * period;
      const double lo = period * std::max(-a_max, last_a_[k] - da);
      const double hi = period * std::min(a_max, last_a_[k] + da);
      const double delta = out.velocity[0][k] - last_u_[k];
      if (std::abs(delta) < 1e-12) continue;
      s_hi = std::min(s_hi, std::max(lo / delta, hi / delta));
    }
    const double scale = std::clamp(s_hi, 0.0, 1.0);
    for (int j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(j);
      const double d = scale * (out.velocity[0][k] - last_u_[k]);
      last_a_[k] = d / period;
      out.velocity[0][k] = last_u_[k] + d;
      last_u_[k] = out.velocity[0][k];
    }
  }
  out.stamp_ns = in.now_ns;
  if (pe < options_.reached_pos && oe < options_.reached_ori) {
    out.velocity[0].fill(0.0);
    last_u_.fill(0.0);
    last_a_.fill(0.0);
    return PlanStatus::kReached;
  }
  return PlanStatus::kOk;
}

}  // namespace sai::rt
