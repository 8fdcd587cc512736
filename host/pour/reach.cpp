#include "host/pour/reach.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "shared/kinematics/chain.hpp"
#include "shared/math/quaternion.hpp"

namespace sai::host::pour {

bool solve_pose(const robot::ArmModel& arm, std::vector<double>& q, const Eigen::Isometry3d& goal,
                int max_iterations) {
  const int n = arm.chain.dof();
  if (static_cast<int>(q.size()) != n) return false;
  kinematics::ChainState fk;
  kinematics::Jacobian6 jac(6, n);
  const Eigen::Quaterniond q_goal(goal.linear());
  constexpr double kDamping = 0.01;
  for (int it = 0; it < max_iterations; ++it) {
    arm.chain.forward(q, fk);
    const Eigen::Vector3d ep = goal.translation() - fk.ee.translation();
    const Eigen::Vector3d eo = math::angular_error(q_goal, Eigen::Quaterniond(fk.ee.linear()));
    if (!ep.allFinite() || !eo.allFinite()) return false;
    if (ep.norm() < 5e-4 && eo.norm() < 5e-3) return true;
    arm.chain.ee_jacobian(fk, jac);
    Eigen::Matrix<double, 6, 1> e;
    e << ep, eo;
    const Eigen::Matrix<double, 6, 6> jjt =
        jac * jac.transpose() + kDamping * kDamping * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::VectorXd dq = jac.transpose() * jjt.ldlt().solve(e);
    const double step = std::min(1.0, 0.2 / std::max(dq.cwiseAbs().maxCoeff(), 1e-12));
    for (int j = 0; j < n; ++j) q[static_cast<std::size_t>(j)] += step * dq[j];
  }
  return false;
}

double min_singular_value(const robot::ArmModel& arm, std::span<const double> q) {
  kinematics::ChainState fk;
  kinematics::Jacobian6 jac(6, arm.chain.dof());
  arm.chain.forward(q, fk);
  arm.chain.ee_jacobian(fk, jac);
  const Eigen::MatrixXd j = jac;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(j);
  const auto& s = svd.singularValues();
  return s.size() > 0 ? s[s.size() - 1] : 0.0;
}

ReachLimit reachable_tilt(const robot::ArmModel& arm, std::span<const double> q0,
                          const std::function<Eigen::Isometry3d(double)>& goal_of, double max_tilt,
                          double min_sv, double step) {
  ReachLimit r;
  std::vector<double> q(q0.begin(), q0.end());
  r.singular_value = min_singular_value(arm, q);
  if (max_tilt <= 0.0 || step <= 0.0) return r;
  for (double tilt = step;; tilt += step) {
    const double t = std::min(tilt, max_tilt);
    if (!solve_pose(arm, q, goal_of(t))) {
      r.stopped_by = "unreachable";
      return r;
    }
    const double sv = min_singular_value(arm, q);
    if (sv < min_sv) {
      r.stopped_by = "singular";
      return r;
    }
    r.tilt_rad = t;
    r.singular_value = sv;
    if (t >= max_tilt) return r;
  }
}

}  // namespace sai::host::pour
